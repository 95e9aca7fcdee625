"""docs/examples/new_environment.py, the worked example of docs/new-environment.md, runs and
learns: a user's own JAX environment and reward machine files, AS+RS+GECO, public API only."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

from rmgeco.core import registry

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "new_environment.py"


@pytest.mark.slow
@pytest.mark.full_compile  # run-bound: the default level is quicker overall
def test_the_worked_example_learns_its_source_context(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTERED", {})  # the example's registration stays here
    results = runpy.run_path(str(EXAMPLE))["main"]()
    rows = results.eval_rows
    final = max(row["step"] for row in rows)
    assert final == 8_000 and {row["set"] for row in rows} == {"source", "target"}
    start = [row for row in rows if row["step"] == 0 and row["set"] == "source"]
    assert [row["success"] for row in start] == [0.0] * 4
    end = [row for row in rows if row["step"] == final and row["set"] == "source"]
    solved = [row for row in end if row["success"] == 1.0]
    # a then b from the middle cell: 2 steps left, then 4 right; 3 of the 4 seeds find it
    assert len(solved) >= 3 and all(row["length"] == 6.0 for row in solved)
    assert registry.get_domain("corridor").tasks.keys() == {"landmarks"}
