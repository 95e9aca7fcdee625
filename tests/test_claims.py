"""The claims table: words from hand-made CIs, the difference CI, and which comparisons a
study's variants, sectors and sizes allow."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.experiments import metrics as m
from rmgeco.experiments.claims import Scope, claim_rows, claims_markdown, difference_ci, word

PAPER = Scope(("whole", "2x2", "1x1"), {"whole": 3, "2x2": 6, "1x1": 18})
"""fig3's resolutions and Grid Navigation's machine sizes on the 4x4 map."""


@pytest.mark.parametrize(
    ("low", "high", "direction", "expected"),
    [
        (0.1, 0.3, "higher", "holds"),
        (0.1, 0.3, "lower", "contradicted"),
        (-0.3, -0.1, "lower", "holds"),
        (-0.3, -0.1, "higher", "contradicted"),
        (-0.1, 0.3, "higher", "not shown"),
        (0.0, 0.3, "higher", "not shown"),  # touching 0 does not exclude it
        (-0.05, 0.08, "par", "holds"),  # within the +-0.1 margin
        (-0.2, 0.15, "par", "not shown"),  # too wide to tell
        (0.12, 0.3, "par", "contradicted"),  # excludes 0
    ],
)
def test_the_word_comes_from_the_ci(low: float, high: float, direction, expected: str) -> None:
    assert word(low, high, direction) == expected


def test_the_difference_ci_brackets_the_difference_of_means() -> None:
    diff, low, high = difference_ci(np.array([1.0, 1.2, 0.8, 1.0]), np.array([0.0, 0.1, -0.1]))
    assert diff == pytest.approx(1.0)
    assert 0.7 < low < diff < high < 1.3
    assert difference_ci(np.ones(3), np.ones(3)) == (0.0, 0.0, 0.0)


def _tt(steps: list[float], horizon: float = 100.0) -> m.TimeToThreshold:
    array = np.asarray(steps, np.float64)
    return m.TimeToThreshold(array, ~np.isfinite(array), horizon)


def test_claim_rows_compare_each_geco_variant_with_its_baseline_where_the_scope_holds() -> None:
    high, low = np.full(5, 0.9), np.full(5, 0.2)
    per_seed = {
        ("1x1", "AS+RS+GECO", 10): {"jumpstart": high, "source_final": high,
                                    "time_to_threshold": _tt([10.0] * 5),
                                    "source_time_to_threshold": _tt([90.0] * 5)},
        ("1x1", "AS+RS", 10): {"jumpstart": low, "source_final": low,
                               "time_to_threshold": _tt([np.inf] * 5),
                               "source_time_to_threshold": _tt([30.0] * 5)},
        ("whole", "GECO", 1): {"jumpstart": low},  # no plain baseline in the study: no row
    }  # fmt: skip
    rows = claim_rows(per_seed, PAPER)
    found = {(r["claim"], r["metric"]): r for r in rows}
    assert set(found) == {("C3", "source_final"), ("C3", "jumpstart"),
                          ("C3", "time_to_threshold"), ("C4", "source_time_to_threshold")}  # fmt: skip
    assert found[("C3", "jumpstart")]["difference"] == pytest.approx(0.7)
    assert found[("C3", "jumpstart")]["word"] == "holds"
    tt = found[("C3", "time_to_threshold")]  # censored baseline counts as the horizon, 100
    assert tt["difference"] == pytest.approx(-90.0) and tt["word"] == "holds"
    assert tt["p_improvement"] == 1.0
    c4 = found[("C4", "source_time_to_threshold")]  # GECO slower on the source: the claim holds
    assert c4["difference"] == pytest.approx(60.0) and c4["word"] == "holds"
    assert c4["p_improvement"] == 0.0  # GECO is never the faster one
    text = claims_markdown(rows)
    assert "## The paper's claims" in text
    assert "| C3 | several sources, 18-state RM: GECO transfers better (JS) | 1x1 | 10 |" in text
    assert claims_markdown([]) == ""


def test_the_readout_and_fig6_claims_pick_their_own_baselines() -> None:
    fast, slow = (
        m.TimeToThreshold(np.full(4, 20.0), np.zeros(4, bool), 100.0),
        m.TimeToThreshold(np.full(4, 80.0), np.zeros(4, bool), 100.0),
    )
    per_seed = {
        ("1x1", "AS+RS+GECO@current", 5): {"source_time_to_threshold": fast},
        ("1x1", "AS+RS+GECO@mean", 5): {"source_time_to_threshold": slow},
        ("2x2", "GECO", 5): {"jumpstart": np.full(4, 0.6)},
        ("2x2", "plain", 5): {"jumpstart": np.full(4, 0.5)},
    }
    rows = {
        (r["claim"], r["variant"], r["baseline"]): r["word"] for r in claim_rows(per_seed, PAPER)
    }
    assert rows == {("C5", "AS+RS+GECO@current", "AS+RS+GECO@mean"): "holds",
                    ("F6", "GECO", "plain"): "holds"}  # fmt: skip


def test_claims_leave_variants_with_their_own_gnn_out() -> None:
    high, low = np.full(5, 0.9), np.full(5, 0.2)
    per_seed = {
        ("1x1", "AS+RS+GECO,layer=gine", 10): {"jumpstart": high},
        ("1x1", "AS+RS+GECO@both", 10): {"jumpstart": high},
        ("1x1", "AS+RS", 10): {"jumpstart": low},
    }
    assert claim_rows(per_seed, PAPER) == []
    per_seed[("1x1", "AS+RS+GECO", 10)] = {"jumpstart": high}
    assert [(r["claim"], r["variant"]) for r in claim_rows(per_seed, PAPER)] == [
        ("C3", "AS+RS+GECO")
    ]


def test_statements_name_the_study_s_own_machines_and_its_finest_resolution() -> None:
    high, low = np.full(8, 0.9), np.full(8, 0.1)
    per_seed = {("1x1", "AS+RS+GECO", 4): {"jumpstart": high},
                ("1x1", "AS+RS", 4): {"jumpstart": low}}  # fmt: skip
    office = Scope(("1x1",), {"1x1": 5})
    rows = claim_rows(per_seed, office)
    assert [r["statement"] for r in rows] == [
        "several sources, 5-state RM: GECO transfers better (JS)"
    ]
    coarse = Scope(("1x1", "2x2"), {"1x1": 18, "2x2": 6})  # 2x2 is the finest here: no C3 at 1x1
    assert claim_rows(per_seed, coarse) == []
