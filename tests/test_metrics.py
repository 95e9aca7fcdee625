"""Transfer metrics and seed statistics on synthetic curves with hand-computed answers."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rmgeco.experiments.metrics import (
    TimeToThreshold,
    area_under_curve,
    bootstrap_ci,
    final_performance,
    iqm,
    jumpstart,
    mean,
    normalise,
    probability_of_improvement,
    summarise,
    time_to_threshold,
    transfer_ratio,
)

STEPS = np.array([0.0, 100.0, 200.0, 300.0])


# --- normalisation ----------------------------------------------------------------------------


def test_normalise_maps_worst_to_zero_optimal_to_one_and_clips():
    out = normalise([-20.0, -10.0, 0.0, 5.0, 10.0, 20.0], worst=-10.0, optimal=10.0)
    np.testing.assert_array_equal(out, [0.0, 0.0, 0.5, 0.75, 1.0, 1.0])


def test_normalise_broadcasts_per_context_bounds():
    out = normalise([[0.0, 5.0], [10.0, 20.0]], worst=[0.0, 0.0], optimal=[10.0, 20.0])
    np.testing.assert_array_equal(out, [[0.0, 0.25], [1.0, 1.0]])


def test_normalise_rejects_bad_bounds():
    with pytest.raises(ValueError, match="strictly greater than worst"):
        normalise([1.0], worst=1.0, optimal=1.0)
    with pytest.raises(ValueError, match="NaN"):
        normalise([np.nan], worst=0.0, optimal=1.0)


# --- jumpstart --------------------------------------------------------------------------------

TRANSFER = np.array([[0.5, 0.75, 1.0], [0.25, 0.5, 1.0]])
SCRATCH = np.array([[0.0, 0.25, 0.5], [0.5, 0.25, 0.5]])


def test_jumpstart_first_evaluation_against_mean_scratch_at_step_zero():
    # scratch at step 0: mean(0.0, 0.5) = 0.25
    np.testing.assert_array_equal(jumpstart(TRANSFER, SCRATCH), [0.25, 0.0])


def test_jumpstart_averaged_over_first_k_evaluations():
    # transfer heads (0.625, 0.375); scratch heads (0.125, 0.375), mean 0.25
    np.testing.assert_array_equal(jumpstart(TRANSFER, SCRATCH, k=2), [0.375, 0.125])


def test_jumpstart_paired():
    np.testing.assert_array_equal(jumpstart(TRANSFER, SCRATCH, paired=True), [0.5, -0.25])
    with pytest.raises(ValueError, match="equal seed counts"):
        jumpstart(TRANSFER, SCRATCH[:1], paired=True)


def test_jumpstart_rejects_bad_k():
    with pytest.raises(ValueError, match=r"k must be in \[1, 3\]"):
        jumpstart(TRANSFER, SCRATCH, k=4)
    with pytest.raises(ValueError, match="k must be"):
        jumpstart(TRANSFER, SCRATCH, k=0)


# --- time-to-threshold ------------------------------------------------------------------------


def test_time_to_threshold_first_step_and_censoring():
    scores = [[0.0, 0.5, 0.9, 1.0], [0.0, 0.95, 0.2, 1.0], [0.0, 0.1, 0.2, 0.3]]
    tt = time_to_threshold(STEPS, scores, 0.9)
    assert isinstance(tt, TimeToThreshold)
    np.testing.assert_array_equal(tt.steps, [200.0, 100.0, np.inf])  # 0.9 >= 0.9 counts
    np.testing.assert_array_equal(tt.censored, [False, False, True])
    assert tt.horizon == 300.0
    np.testing.assert_array_equal(tt.filled(), [200.0, 100.0, 300.0])
    assert tt.fraction_reached == pytest.approx(2 / 3)


def test_time_to_threshold_all_censored_keeps_every_run():
    tt = time_to_threshold(STEPS, np.zeros((5, 4)), 0.9)
    assert tt.steps.shape == (5,)
    assert tt.censored.all()
    assert np.isinf(tt.steps).all()
    assert tt.fraction_reached == 0.0


def test_time_to_threshold_per_seed_threshold_and_step_zero():
    scores = [[1.0, 1.0, 1.0, 1.0], [0.0, 2.0, 4.0, 8.0]]
    tt = time_to_threshold(STEPS, scores, [1.0, 3.0])
    np.testing.assert_array_equal(tt.steps, [0.0, 200.0])


def test_time_to_threshold_tolerates_float_round_off():
    # 0.9 of an optimum of 9 is 8.1; the normalised score of 8.1 is not exactly 0.9 in floats
    score = normalise(8.1, worst=0.0, optimal=9.0)
    tt = time_to_threshold([0.0, 1.0], [[0.0, float(score)]], 0.9)
    assert tt.steps[0] == 1.0


def test_time_to_threshold_shape_errors():
    with pytest.raises(ValueError, match=r"steps must have shape \[T\] = \(4,\); got shape \(3,\)"):
        time_to_threshold(STEPS[:3], np.zeros((2, 4)), 0.5)
    with pytest.raises(ValueError, match="strictly increasing"):
        time_to_threshold([0.0, 2.0, 1.0, 3.0], np.zeros((2, 4)), 0.5)
    with pytest.raises(ValueError, match=r"threshold must be a scalar or shape \[S\] = \(2,\)"):
        time_to_threshold(STEPS, np.zeros((2, 4)), [0.5, 0.5, 0.5])


# --- area under the curve, transfer ratio, final performance ---------------------------------


def test_area_under_curve_is_trapezoid_over_span():
    # 0.5 * 10 * (0 + 1) + 20 * 1 = 25 over a span of 30
    auc = area_under_curve([0.0, 10.0, 30.0], [[0.0, 1.0, 1.0], [0.5, 0.5, 0.5]])
    np.testing.assert_allclose(auc, [25 / 30, 0.5], rtol=0, atol=1e-15)


def test_area_under_curve_single_seed_and_single_evaluation():
    np.testing.assert_array_equal(area_under_curve([0.0, 2.0], [0.0, 1.0]), [0.5])
    np.testing.assert_array_equal(area_under_curve([5.0], [[0.25], [0.75]]), [0.25, 0.75])


def test_transfer_ratio_against_mean_scratch_and_paired():
    np.testing.assert_allclose(transfer_ratio([0.6, 0.8], [0.3, 0.5]), [0.5, 1.0])
    np.testing.assert_allclose(transfer_ratio([0.6, 0.8], [0.3, 0.5], paired=True), [1.0, 0.6])


def test_transfer_ratio_zero_scratch_rule():
    np.testing.assert_array_equal(transfer_ratio([0.0, 0.5], [0.0, 0.0]), [0.0, np.inf])


def test_transfer_ratio_on_normalised_scores_keeps_the_sign():
    # raw returns -2 (transfer) vs -4 (scratch): (-2 + 4) / -4 = -0.5 has the wrong sign
    tr_auc = area_under_curve([0.0, 1.0], normalise([[-2.0, -2.0]], worst=-10.0, optimal=0.0))
    sc_auc = area_under_curve([0.0, 1.0], normalise([[-4.0, -4.0]], worst=-10.0, optimal=0.0))
    np.testing.assert_allclose(transfer_ratio(tr_auc, sc_auc), [(0.8 - 0.6) / 0.6])
    with pytest.raises(ValueError, match=r"normalised scores, in \[0, 1\]"):
        transfer_ratio([-2.0], [-4.0])


def test_final_performance_mean_of_last_k():
    scores = [[0.0, 1.0, 2.0, 3.0], [4.0, 4.0, 4.0, 5.0]]
    np.testing.assert_array_equal(final_performance(scores), [3.0, 5.0])
    np.testing.assert_array_equal(final_performance(scores, k=2), [2.5, 4.5])
    with pytest.raises(ValueError, match=r"k must be in \[1, 4\]"):
        final_performance(scores, k=5)


@pytest.mark.parametrize(
    "fn", [lambda s: final_performance(s), lambda s: area_under_curve(np.arange(2.0), s)]
)
def test_curve_shape_errors_name_the_shape(fn):
    with pytest.raises(ValueError, match=r"shape \[S, T\].*got shape \(1, 2, 2\)"):
        fn(np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        fn([[0.0, np.nan]])


# --- statistics over seeds --------------------------------------------------------------------


def test_mean_and_iqm():
    values = [-100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 100.0]
    assert mean(values) == pytest.approx(21 / 8)
    assert iqm(values) == 3.5  # middle half: 2, 3, 4, 5
    assert iqm([[-100.0, 1.0], [2.0, 3.0], [4.0, 5.0], [6.0, 100.0]]) == 3.5  # flattens [S, K]


def test_bootstrap_ci_contains_mean_and_is_reproducible():
    values = np.array([0.1, 0.4, 0.35, 0.8, 0.6, 0.55, 0.2, 0.9])
    low, high = bootstrap_ci(values, seed=3)
    assert low < values.mean() < high
    assert bootstrap_ci(values, seed=3) == (low, high)
    assert bootstrap_ci(values, resamples=200, seed=4) != bootstrap_ci(
        values, resamples=200, seed=5
    )
    low_iqm, high_iqm = bootstrap_ci(values, iqm, seed=3)
    assert low_iqm <= iqm(values) <= high_iqm
    narrow = bootstrap_ci(values, confidence=0.5, seed=3)
    assert low < narrow[0] < narrow[1] < high


def test_bootstrap_ci_is_stratified_over_tasks():
    # each task (column) is constant across seeds: resampling seeds within a task changes
    # nothing, so the stratified CI collapses; pooled resampling would not
    values = np.array([[0.0, 10.0], [0.0, 10.0], [0.0, 10.0]])
    assert bootstrap_ci(values) == (5.0, 5.0)
    low, high = bootstrap_ci(values.ravel())
    assert low < 5.0 < high


def test_degenerate_all_seeds_equal_and_single_seed():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert summarise([0.7, 0.7, 0.7]) == {
            "mean": 0.7,
            "iqm": 0.7,
            "ci_low": 0.7,
            "ci_high": 0.7,
            "n": 3,
        }
        assert summarise([0.25]) == {
            "mean": 0.25,
            "iqm": 0.25,
            "ci_low": 0.25,
            "ci_high": 0.25,
            "n": 1,
        }
        assert bootstrap_ci([[0.5, 0.5]], iqm) == (0.5, 0.5)
        scores = np.tile([0.0, 0.5, 0.5, 1.0], (4, 1))
        # (25 + 50 + 75) / 300
        np.testing.assert_array_equal(area_under_curve(STEPS, scores), [0.5] * 4)
        np.testing.assert_array_equal(jumpstart(scores, scores), [0.0] * 4)
        np.testing.assert_array_equal(time_to_threshold(STEPS, scores, 0.9).steps, [300.0] * 4)
        assert probability_of_improvement(scores[:, 0], scores[:, 0]) == 0.5


def test_bootstrap_ci_input_errors():
    with pytest.raises(ValueError, match=r"shape \[S\] \(seeds\) or \[S, K\].*got shape \(0,\)"):
        bootstrap_ci([])
    with pytest.raises(ValueError, match="finite"):
        bootstrap_ci([100.0, np.inf])
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_ci([1.0, 2.0], confidence=95)


def test_summarise_fields():
    out = summarise([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], seed=1)
    assert set(out) == {"mean", "iqm", "ci_low", "ci_high", "n"}
    assert out["mean"] == 3.5 and out["n"] == 3
    assert out["ci_low"] <= out["mean"] <= out["ci_high"]


def test_probability_of_improvement_hand_cases():
    assert probability_of_improvement([1.0, 2.0, 3.0], [2.0, 2.0, 2.0]) == 0.5
    assert probability_of_improvement([3.0, 4.0], [1.0, 2.0]) == 1.0
    assert probability_of_improvement([1.0, 2.0], [2.0, 3.0]) == 0.125  # one tie in four pairs
    x, y = [0.3, 0.1, 0.7], [0.2, 0.7, 0.5, 0.0]
    assert probability_of_improvement(x, y) + probability_of_improvement(y, x) == 1.0


def test_probability_of_improvement_averages_over_tasks():
    x = [[1.0, 0.0], [2.0, 0.0]]
    y = [[0.0, 1.0], [0.0, 1.0]]
    assert probability_of_improvement(x, y) == 0.5  # 1 on task 0, 0 on task 1


def test_probability_of_improvement_on_censored_times():
    # lower is better: P(x faster than y) = probability_of_improvement(y, x)
    tt_x, tt_y = [100.0, np.inf], [200.0, np.inf]
    assert probability_of_improvement(tt_y, tt_x) == 0.625  # (1 + 0 + 1 + 0.5) / 4


def test_probability_of_improvement_shape_errors():
    with pytest.raises(ValueError, match="same K"):
        probability_of_improvement([[1.0, 2.0]], [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match="same K"):
        probability_of_improvement([1.0], [[1.0]])


def test_worked_example_in_docs():
    steps = [0, 1000, 2000, 3000, 4000]
    tr = normalise([[-4, 2, 6, 8, 8], [0, 4, 8, 8, 8]], worst=-8, optimal=8)
    sc = normalise([[-8, -4, 0, 4, 8], [-8, -8, -4, 0, 4]], worst=-8, optimal=8)
    np.testing.assert_array_equal(jumpstart(tr, sc), [0.25, 0.5])
    np.testing.assert_array_equal(time_to_threshold(steps, tr, 0.9).steps, [3000.0, 2000.0])
    tt = time_to_threshold(steps, sc, 0.9)
    np.testing.assert_array_equal(tt.steps, [4000.0, np.inf])
    np.testing.assert_array_equal(tt.censored, [False, True])
    auc_tr, auc_sc = area_under_curve(steps, tr), area_under_curve(steps, sc)
    np.testing.assert_array_equal(auc_tr, [0.78125, 0.875])
    np.testing.assert_array_equal(auc_sc, [0.5, 0.28125])
    np.testing.assert_allclose(transfer_ratio(auc_tr, auc_sc), [1.0, 1.24], rtol=1e-12)
    np.testing.assert_array_equal(final_performance(sc, k=2), [0.875, 0.625])
    assert probability_of_improvement(auc_tr, auc_sc) == 1.0
    out = summarise(jumpstart(tr, sc))
    assert (out["mean"], out["iqm"], out["ci_low"], out["ci_high"], out["n"]) == (
        0.375,
        0.375,
        0.25,
        0.5,
        2,
    )
