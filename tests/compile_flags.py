"""How the suite compiles its programs.

Most of the suite's time is XLA compiling small programs, not running them (about 60 % in
XLA's backend, 20 % tracing and lowering: ``jax.monitoring`` over ``make test``). The suite
compiles with ``jax_disable_most_optimizations`` (LLVM at -O0, no expensive LLVM passes;
XLA's own HLO optimisations, fusion and layout, unchanged): a third less compile time.

The floats of such a program may differ from those of users' runs in their last bits (LLVM
contracts multiply-adds at its default level; a study's evaluations were the same). So a test
that asserts that two *different* programs give the same floats (padded shapes, chunk
lengths, one program against its parts) is marked ``full_compile`` and
compiles at XLA's default level, as users' runs do. So is a test that trains long enough
for the quicker program to win back its longer compile, or to come even (plain DQN's 60,000
steps: 21-25 s either way; the docs' worked example, 23 s; alone, on 2 cores, 2026-12-24; the
GECO learning test now trains quicker at the quick level, 22 s against 28). Every process the
suite starts inherits the setting through ``$JAX_DISABLE_MOST_OPTIMIZATIONS``.

Quick programs also compile their fusions with XLA's older CPU emitters
(``--xla_cpu_use_fusion_emitters=false``, in ``$XLA_FLAGS`` so that the suite's subprocesses
and Ray workers compile alike): the backend's share of the suite fell from 589 to 413 s
(``jax.monitoring`` over ``make test``, 2026-12-24), a GECO chunk program from about 6 s to
4 s. Their floats differ in the last bits from the newer emitters', so the ``full_compile``
tests switch the newer ones back on, program by program (:func:`full_compile`): they compile
exactly as users' runs do. The switch wraps a JAX internal (``jax._src.compiler``), pinned by
``constraints.txt``; ``tests/test_compile_flags.py`` checks that the option reaches the
compile options.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Iterator
from typing import Any

import jax
from jax._src import compiler, xla_bridge

QUICK_COMPILE_ENV = "JAX_DISABLE_MOST_OPTIMIZATIONS"
EMITTERS = "xla_cpu_use_fusion_emitters"
"""The XLA option that picks the CPU backend's fusion emitters (newer: true, XLA's default)."""


def use_quick_compile() -> None:
    """Compile quickly in this process and in every process it starts. numba's functions
    (umap's, the one user) run as Python, uncompiled: umap's cross-check fits 60 points,
    which took 8 s so, against 28 s to compile and run them at LLVM -O0 (2026-12-24, alone)."""
    if xla_bridge.backends_are_initialized():  # $XLA_FLAGS is read once, at that point
        raise RuntimeError("use_quick_compile: call it before JAX starts its backends")
    flags = os.environ.get("XLA_FLAGS", "")
    if EMITTERS not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --{EMITTERS}=false".strip()
    os.environ[QUICK_COMPILE_ENV] = "1"
    os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # read when numba is first imported
    jax.config.update("jax_disable_most_optimizations", True)
    if not hasattr(compiler.get_compile_options, "__wrapped__"):
        compiler.get_compile_options = _default_emitters_at_full_level(compiler.get_compile_options)


def _default_emitters_at_full_level(get_compile_options: Any) -> Any:
    """``get_compile_options`` that asks for XLA's own fusion emitters when the program
    compiles at XLA's default level (:func:`full_compile`); ``$XLA_FLAGS`` holds otherwise."""

    @functools.wraps(get_compile_options)
    def options(*args: Any, env_options_overrides: Any = None, **kwargs: Any) -> Any:
        if not jax.config.read("jax_disable_most_optimizations"):
            env_options_overrides = {EMITTERS: True, **dict(env_options_overrides or {})}
        return get_compile_options(*args, env_options_overrides=env_options_overrides, **kwargs)

    return options


def two_device_xla_flags() -> str:
    """This process's ``$XLA_FLAGS`` with two host devices: for a process a test starts that
    must split seeds over two devices, and compile as the suite does."""
    device_count = "--xla_force_host_platform_device_count"
    kept = [f for f in os.environ.get("XLA_FLAGS", "").split() if not f.startswith(device_count)]
    return " ".join([f"{device_count}=2", *kept])


@contextlib.contextmanager
def full_compile() -> Iterator[None]:
    """Compile at XLA's default level within the block (programs compiled afresh in it)."""
    previous = jax.config.read("jax_disable_most_optimizations")
    jax.config.update("jax_disable_most_optimizations", False)
    try:
        yield
    finally:
        jax.config.update("jax_disable_most_optimizations", previous)
