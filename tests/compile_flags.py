"""How the suite compiles its programs.

Most of the suite's time is XLA compiling small programs, not running them (about 60 % in
XLA's backend, 20 % tracing and lowering: ``jax.monitoring`` over ``make test``). The suite
compiles with ``jax_disable_most_optimizations`` (LLVM at -O0, no expensive LLVM passes;
XLA's own HLO optimisations, fusion and layout, unchanged): a third less compile time.

The floats of such a program may differ from those of users' runs in their last bits (LLVM
contracts multiply-adds at its default level; a study's evaluations were the same). So a test
that asserts that two *different* programs give the same floats (padded shapes, chunk
lengths, one program against its parts) is marked ``full_compile`` and
compiles at XLA's default level, as users' runs do. So is a test that trains for tens of
thousands of steps: there the quicker program wins back its longer compile (the GECO
learning test took 33 s instead of 40, plain DQN's 25 instead of 30, one after the other on
2 cores). Every process the suite starts inherits the setting through
``$JAX_DISABLE_MOST_OPTIMIZATIONS``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import jax

QUICK_COMPILE_ENV = "JAX_DISABLE_MOST_OPTIMIZATIONS"


def use_quick_compile() -> None:
    """Compile quickly in this process and in every process it starts; numba too (umap's
    functions at LLVM -O0: the umap cross-check took 27 s instead of 32, cold, alone)."""
    os.environ[QUICK_COMPILE_ENV] = "1"
    os.environ.setdefault("NUMBA_OPT", "0")  # read when numba is first imported
    jax.config.update("jax_disable_most_optimizations", True)


@contextlib.contextmanager
def full_compile() -> Iterator[None]:
    """Compile at XLA's default level within the block (programs compiled afresh in it)."""
    previous = jax.config.read("jax_disable_most_optimizations")
    jax.config.update("jax_disable_most_optimizations", False)
    try:
        yield
    finally:
        jax.config.update("jax_disable_most_optimizations", previous)
