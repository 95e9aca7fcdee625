"""The suite's compile levels (tests/compile_flags.py): quick everywhere, XLA's default level
for the tests marked ``full_compile``; coverage paused while JAX compiles
(tests/coverage_pause.py)."""

from __future__ import annotations

import os
import sys

import jax
import jax.numpy as jnp
import pytest
from jax._src import compiler

from tests.compile_flags import EMITTERS, QUICK_COMPILE_ENV, two_device_xla_flags


def llvm_level() -> int:
    """The LLVM level a program compiled now gets."""
    options = compiler.get_compile_options(num_replicas=1, num_partitions=1)
    return options.executable_build_options.debug_options.xla_backend_optimization_level


def emitter_overrides() -> list:
    """The fusion-emitter options a program compiled now gets on top of ``$XLA_FLAGS``."""
    options = compiler.get_compile_options(num_replicas=1, num_partitions=1)
    return [value for name, value in options.env_option_overrides if name == EMITTERS]


def test_the_suite_and_the_processes_it_starts_compile_quickly() -> None:
    assert jax.config.read("jax_disable_most_optimizations")
    assert os.environ[QUICK_COMPILE_ENV] == "1"
    assert llvm_level() == 0
    # The older fusion emitters, for this process and every process it starts.
    assert f"--{EMITTERS}=false" in os.environ["XLA_FLAGS"].split()
    assert emitter_overrides() == []
    assert os.environ["NUMBA_DISABLE_JIT"] == "1"  # umap's numba functions run as Python
    flags = two_device_xla_flags().split()
    assert flags[0] == "--xla_force_host_platform_device_count=2"
    assert f"--{EMITTERS}=false" in flags and len(flags) == len(set(flags))


@pytest.mark.full_compile
def test_a_full_compile_test_compiles_at_the_default_level() -> None:
    assert not jax.config.read("jax_disable_most_optimizations")
    assert llvm_level() == 3
    assert emitter_overrides() == [True]  # XLA's own emitters, as users' runs compile


def test_coverage_pauses_while_jax_lowers_and_resumes_with_its_own_tracer() -> None:
    tracer = sys.gettrace()
    if type(tracer).__name__ != "CTracer":
        pytest.skip("not measured by coverage here (make test measures it)")
    during: list[object] = []

    def lowered(event: str, duration: float, **_: object) -> None:
        if event == "/jax/core/compile/jaxpr_to_mlir_module_duration":
            during.append(sys.gettrace())  # inside the lowering step: paused

    jax.monitoring.register_event_duration_secs_listener(lowered)
    try:
        jax.jit(lambda x: x * 3.0 + 1.0)(jnp.arange(13.0))  # a shape no other test compiles
    finally:
        jax.monitoring.unregister_event_duration_listener(lowered)
    assert during and all(t is None for t in during) and sys.gettrace() is tracer
