"""The suite's compile levels (tests/compile_flags.py): quick everywhere, XLA's default level
for the tests marked ``full_compile``."""

from __future__ import annotations

import os

import jax
import pytest
from jax._src import compiler

from tests.compile_flags import QUICK_COMPILE_ENV


def llvm_level() -> int:
    """The LLVM level a program compiled now gets."""
    options = compiler.get_compile_options(num_replicas=1, num_partitions=1)
    return options.executable_build_options.debug_options.xla_backend_optimization_level


def test_the_suite_and_the_processes_it_starts_compile_quickly() -> None:
    assert jax.config.read("jax_disable_most_optimizations")
    assert os.environ[QUICK_COMPILE_ENV] == "1"
    assert llvm_level() == 0


@pytest.mark.full_compile
def test_a_full_compile_test_compiles_at_the_default_level() -> None:
    assert not jax.config.read("jax_disable_most_optimizations")
    assert llvm_level() == 3
