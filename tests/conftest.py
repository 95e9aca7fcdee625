"""Session-wide test settings."""

from __future__ import annotations

import os

import pytest


def pytest_configure(config: pytest.Config) -> None:
    """With ``$RMGECO_XLA_CACHE`` set (``make test`` points it into ``.pytest_cache``), every
    test process, xdist workers and the commands' subprocesses alike, shares one persistent
    XLA cache: a program that several tests build (the same trainer, the same study's units)
    compiles once per run of the suite. Without it, nothing is cached, as before."""
    del config
    if os.environ.get("RMGECO_XLA_CACHE", "off").lower() != "off":
        from rmgeco.compile_cache import enable_compile_cache

        enable_compile_cache()
