"""Session-wide test settings."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from tests.compile_flags import full_compile, use_quick_compile
from tests.coverage_pause import pause_coverage_while_compiling

# Here, not in pytest_configure: pytest imports this file before the conftest files below
# it, some of which start JAX's backends (jax.random.key at import), and $XLA_FLAGS is read
# when they start.
use_quick_compile()

if TYPE_CHECKING:
    from rmgeco.experiments.programs import Programs
    from rmgeco.training.results import Results


def pytest_configure(config: pytest.Config) -> None:
    """With ``$RMGECO_XLA_CACHE`` set (``make test`` points it into ``.pytest_cache``), every
    test process, xdist workers and the commands' subprocesses alike, shares one persistent
    XLA cache: a program that several tests build (the same trainer, the same study's units)
    compiles once per run of the suite. Without it, nothing is cached, as before. Programs
    compile quickly (set when this file is imported, below), but for the tests marked
    ``full_compile`` (:mod:`tests.compile_flags`), and line coverage pauses while JAX lowers and compiles (:mod:`tests.coverage_pause`)."""
    config.addinivalue_line(
        "markers", "full_compile: compile at XLA's default level (tests/compile_flags.py)"
    )
    config.addinivalue_line(
        "markers", "minutes: a learning run of minutes, left out of make test (make test-minutes)"
    )
    pause_coverage_while_compiling()
    if os.environ.get("RMGECO_XLA_CACHE", "off").lower() != "off":
        from rmgeco.compile_cache import enable_compile_cache

        enable_compile_cache()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests marked ``slow`` first, each group keeping its order. xdist hands tests out
    in collection order as workers free up, so the long ones start early and the short ones
    fill both workers' ends (longest first: the workers finish together, not one of them a
    minute after the other)."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(autouse=True)
def _compile_level(request: pytest.FixtureRequest) -> Iterator[None]:
    if request.node.get_closest_marker("full_compile") is None:
        yield
    else:
        with full_compile():
            yield


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_the_session_folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """SB3 makes a log folder per model in the system's temp folder (empty, for the stdout
    logs our runs keep) unless ``$SB3_LOGDIR`` names one: here, the session's own."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3")))
        yield


@pytest.fixture(scope="session")
def geco_reference() -> Results:
    """:func:`tests.geco_reference.run`, at XLA's default level, once per test process (its
    users share the xdist group ``geco_reference``, so the suite makes it once)."""
    from tests import geco_reference

    with full_compile():
        return geco_reference.run()


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Programs]:
    """The folder of :data:`tests.tiny_study.TINY` run straight through by the local executor,
    in this process, and the compiled programs its runs shared."""
    from rmgeco.commands.experiment_cmd import run_study
    from rmgeco.experiments.executors import LocalExecutor
    from rmgeco.experiments.programs import Programs
    from tests.tiny_study import TINY

    folder = tmp_path_factory.mktemp("tiny") / "study"
    programs = Programs()
    run_study(TINY, folder, report=lambda _: None, executor=LocalExecutor(programs))
    return folder, programs


@pytest.fixture(scope="session")
def tiny_store(tiny_run: tuple[Path, Programs]) -> Path:
    """The folder of :func:`tiny_run`: the reference that killed, resumed and Ray-run studies
    must equal."""
    return tiny_run[0]
