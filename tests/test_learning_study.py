"""Learning studies (the office-crm preset): scores, percentiles, the table, a tiny run; and
the round-robin context order."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms import algo_preset as config_of
from rmgeco.algorithms.dhrm import DHRMConfig
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.cli import main
from rmgeco.experiments.learning import (
    LearningStudy,
    best_rates,
    optimal_rates,
    percentile_rows,
    run_learning_study,
    score_curves,
    summary_markdown,
)
from rmgeco.experiments.learning_plot import (
    is_learning_metrics,
    learning_figure,
    percentile_curves,
)
from rmgeco.experiments.learning_scores import best_training_rates, training_curves
from rmgeco.experiments.presets import get_preset
from rmgeco.experiments.store import ResultsStore
from rmgeco.training.episodes import new_episode, start_episodes
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig


def _row(variant: str, seed: int, step: int, context: int, ret: float, length: int) -> dict:
    return {"variant": variant, "seed": seed, "step": step, "context": context,
            "context_set": "source", "return": ret, "success": ret > 0, "length": length}  # fmt: skip


def test_scores_percentiles_and_the_first_step_of_the_median() -> None:
    rates = np.array([1 / 10, 1 / 20])  # optimal steps 10 and 20
    rows = [
        # seed 0: at step 0 nothing; at 100 context 0 optimal, context 1 twice too long
        _row("CRM", 0, 0, 0, 0.0, 1000), _row("CRM", 0, 0, 1, 0.0, 1000),
        _row("CRM", 0, 100, 0, 1.0, 10), _row("CRM", 0, 100, 1, 1.0, 40),
        # seed 1: optimal on both at step 100
        _row("CRM", 1, 0, 0, 0.0, 1000), _row("CRM", 1, 0, 1, 0.0, 1000),
        _row("CRM", 1, 100, 0, 1.0, 10), _row("CRM", 1, 100, 1, 1.0, 20),
        {**_row("CRM", 1, 100, 1, 1.0, 20), "context_set": "target"},  # ignored
    ]  # fmt: skip
    steps, scores = score_curves(rows, rates)["CRM"]
    assert steps.tolist() == [0, 100]
    assert scores.tolist() == [[0.0, 0.75], [0.0, 1.0]]  # seed 0: (1 + 0.5) / 2
    table = percentile_rows({"CRM": (steps, scores)}, threshold=0.8)
    value = {(r["statistic"], r["step"]): r["value"] for r in table if r["metric"] == "score"}
    assert value[("p50", 100)] == pytest.approx(0.875)
    assert value[("p25", 100)] == pytest.approx(0.8125) and value[("p75", 0)] == 0.0
    first = [r for r in table if r["metric"] == "steps_to_median"]
    assert first == [{"variant": "CRM", "metric": "steps_to_median", "statistic": "value",
                      "value": 100, "step": None}]  # fmt: skip
    never = percentile_rows({"plain": (steps, scores * 0.5)}, threshold=0.9)
    assert [r["value"] for r in never if r["metric"] == "steps_to_median"] == [None]
    text = summary_markdown(LearningStudy(), table + never)
    assert "| plain | never |" in text and "| CRM | 100 |" in text
    assert text.index("| plain |") < text.index("| CRM |")  # the study's order, not the rows'


def test_the_office_crm_preset_is_the_published_protocol() -> None:
    study = get_preset("office-crm")
    assert isinstance(study, LearningStudy)
    assert study.train.algo == QLearningConfig(learning_rate=0.5, gamma=0.9, epsilon=0.1,
                                               q_init=2.0)  # fmt: skip
    assert (study.train.num_seeds, study.train.total_steps) == (60, 100_000)
    assert study.train.context_order == "round_robin"
    assert [study.train_config(v).counterfactual for v in study.variants] == [
        False, False, True, True]  # fmt: skip
    (contexts,) = study.context_groups()
    tasks = sorted(c.description["task"] for c in contexts.source)
    assert tasks == ["t1", "t2", "t3", "t4"]
    rates = dict(zip([c.description["task"] for c in contexts.source],
                     optimal_rates(contexts), strict=True))  # fmt: skip
    assert rates["t1"] == pytest.approx(1 / 15)
    with pytest.raises(ValueError, match="each once"):
        LearningStudy(variants=("CRM", "crm"))


def test_round_robin_takes_the_contexts_in_turn() -> None:
    study = get_preset("office-crm")
    config = study.train_config("plain")
    setup, arrays, _ = make_setup(config, study.context_groups()[0], ("source",))
    key = jax.random.key(0)
    assert int(new_episode(setup, arrays, key)[2]) == 0
    assert [int(new_episode(setup, arrays, key, jnp.int32(c))[2]) for c in range(4)] == [
        1, 2, 3, 0]  # fmt: skip
    going = new_episode(setup, arrays, key, jnp.int32(1))
    kept = start_episodes(setup, arrays, going, jnp.bool_(False), key)
    assert int(kept[2]) == 2
    assert int(start_episodes(setup, arrays, going, jnp.bool_(True), key)[2]) == 3
    uniform = TrainConfig(algo=QLearningConfig())
    setup, arrays, _ = make_setup(uniform, study.context_groups()[0], ("source",))
    drawn = {int(new_episode(setup, arrays, jax.random.key(i), jnp.int32(0))[2])
             for i in range(40)}  # fmt: skip
    assert drawn == {0, 1, 2, 3}


@pytest.mark.slow
def test_office_crm_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "crm"
    args = ["reproduce", "office-crm", "--quick", "--num-seeds", "2", "--total-steps", "2000",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "# office-crm: learning curves" in capsys.readouterr().out
    metrics = ResultsStore.load(out).read_metrics()
    firsts = {r["variant"] for r in metrics if r["metric"] == "steps_to_median"}
    assert firsts == {"plain", "RS", "CRM", "RS+CRM"}
    steps = sorted({r["step"] for r in metrics if r["metric"] == "score"})
    assert steps == [0, 1000, 2000]
    assert main([*args, "--resume"]) == 0
    assert "resuming: 4 of 4 runs already done" in capsys.readouterr().out
    assert main(["plot", str(out)]) == 0
    drawn = sorted(p.name for p in (out / "plots").iterdir())
    assert drawn == ["learning.pdf", "learning.png"]  # no transfer layout for a learning study


def test_the_learning_figure_draws_median_lines_and_quartile_bands() -> None:
    steps = np.array([0, 100, 200])
    scores = np.array([[0.0, 0.5, 1.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    rows = percentile_rows({"CRM": (steps, scores), "plain": (steps, scores * 0)}, 0.9)
    assert is_learning_metrics(rows) and not is_learning_metrics(
        [{"metric": "jumpstart", "statistic": "mean", "value": 1.0}])  # fmt: skip
    curves = percentile_curves(rows)
    assert curves["CRM"]["p50"] == [(0, 0.0), (100, 0.75), (200, 1.0)]
    assert curves["CRM"]["p25"][1] == (100, 0.375)  # numpy's linear percentile of 0, .5, 1, 1
    ax = learning_figure(rows, threshold=0.9).axes[0]
    medians = {line.get_label(): list(line.get_ydata()) for line in ax.get_lines()}
    assert medians["CRM (median >= 0.9 at 200)"] == [0.0, 0.75, 1.0]
    assert medians["plain"] == [0.0, 0.0, 0.0]
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == 0.0 and band.max() == 1.0  # p25 at 0 ... p75 at 1
    with pytest.raises(ValueError, match="lacks the p75 rows"):
        percentile_curves([r for r in rows if r["statistic"] != "p75"])


def test_the_office_presets_are_the_published_protocols() -> None:
    crm, whole, single = (get_preset(n) for n in ("office-crm", "office", "office-single"))
    assert isinstance(whole, LearningStudy) and isinstance(single, LearningStudy)
    assert whole.train == dataclasses.replace(crm.train, recent_episodes=1000)  # as published
    assert [whole.train_config(v).algo.name for v in whole.variants] == [
        "qlearning"] * 4 + ["hrm"] * 2  # fmt: skip
    assert whole.train_config("HRM").algo.learning_rate == crm.train.algo.learning_rate
    (contexts,) = whole.context_groups()
    assert sorted(c.description["task"] for c in contexts.source) == ["t1", "t2", "t3", "t4"]
    (alone,) = single.context_groups()
    assert [c.description for c in alone.source] == [{"task": "t3"}]
    assert single.train.recent_episodes == 100
    with pytest.raises(ValueError, match=r"tasks: \['t9'\]; give a list of distinct task "
                       "names out of t1, t2, t3, t4"):  # fmt: skip
        dataclasses.replace(single, task_options=('tasks=["t9"]',)).context_groups()


def test_the_craft_presets_are_the_published_protocols() -> None:
    study = get_preset("craft")
    assert isinstance(study, LearningStudy)
    assert (study.train.num_seeds, study.train.total_steps) == (60, 2_000_000)
    assert study.groups == tuple(f"map={i}" for i in range(1, 11)) and study.seeds_per_group == 6
    assert [study.train_config(v).algo.name for v in study.variants] == [
        "qlearning"] * 4 + ["hrm"] * 2  # fmt: skip
    assert [study.train_config(v).reward_shaping for v in study.variants] == [
        False, True, False, True, False, True]  # fmt: skip
    groups = study.context_groups()
    assert [g.options["map"] for g in groups] == list(range(1, 11))
    assert sorted(c.description["task"] for c in groups[0].source) == sorted(
        f"t{i}" for i in range(1, 11))  # fmt: skip
    single = get_preset("craft-single")
    assert [[c.description for c in g.source] for g in single.context_groups()] == [
        [{"task": "t10"}]] * 10  # fmt: skip
    quick = get_preset("craft", quick_run=True)
    assert (quick.groups, quick.train.num_seeds, quick.train.total_steps) == (
        ("map=1", "map=2"), 8, 500_000)  # fmt: skip
    with pytest.raises(ValueError, match="num_seeds=7: a multiple of the 10 groups"):
        dataclasses.replace(study, train=dataclasses.replace(study.train, num_seeds=7))


def test_a_grouped_learning_study_scores_each_group_by_its_own_optima(tmp_path: Path) -> None:
    study = dataclasses.replace(
        get_preset("craft"), groups=("map=1", "map=2"), num_contexts=2, variants=("CRM",),
        train=dataclasses.replace(get_preset("craft").train, num_seeds=2, total_steps=2_000,
                                  eval_interval=1_000, progress=False))  # fmt: skip
    text = run_learning_study(study, tmp_path / "study", report=lambda _: None)
    rows = list(csv.DictReader((tmp_path / "study" / "evals.csv").open()))
    assert {(r["seed"], r["group"]) for r in rows} == {("0", "0"), ("1", "1")}
    rates = [optimal_rates(g) for g in study.context_groups()]
    assert not np.array_equal(rates[0], rates[1])  # two maps, two optima per task
    # The published metric beside the greedy one: the last 1,000 training episodes
    metrics = list(csv.DictReader((tmp_path / "study" / "metrics.csv").open()))
    published = [r for r in metrics if r["metric"] == "train_score"]
    assert {int(r["step"]) for r in published} == {1_000, 2_000}
    assert all(0.0 <= float(r["value"]) <= 1.0 for r in published)
    assert "The published metric: each of a seed's last 1,000 training episodes" in text


def test_the_published_metric_averages_the_last_episodes_not_the_contexts() -> None:
    row = lambda seed, context, episodes, rate, best=None: {  # noqa: E731
        "variant": "A", "seed": seed, "step": 10, "context": context, "episodes": episodes,
        "rate": rate, "best_rate": best, "group": 0}  # fmt: skip
    rows = [row(0, 0, 3, 0.1, 0.2), row(0, 1, 1, 0.4, 0.5), row(1, 0, 0, None), row(1, 1, 0, None)]
    steps, scores = training_curves(rows, np.asarray([0.2, 0.5]))["A"]
    # seed 0: (3 x 0.1 / 0.2 + 1 x 0.4 / 0.5) / 4 episodes; seed 1 has none yet: 0
    assert steps.tolist() == [10] and scores[:, 0] == pytest.approx([(1.5 + 0.8) / 4, 0.0])
    best = best_training_rates(rows, 1, 2)
    assert best.tolist() == [[0.2, 0.5]]  # the best training episode of each context
    assert np.isinf(best_training_rates([row(0, 0, 1, 0.0, 0.0)], 1, 2)).all()  # none rewarded


def test_without_an_exact_optimum_the_best_episode_of_the_study_normalises() -> None:
    rows = [{**_row("A", 0, 0, 0, 1.0, 50), "group": 0},  # 1/50: group 0's best on context 0
            {**_row("B", 1, 0, 0, 1.0, 80), "group": 0},
            {**_row("A", 2, 0, 0, 1.0, 100), "group": 1},
            {**_row("B", 2, 0, 1, 0.0, 600), "group": 1}]  # fmt: skip
    best = best_rates(rows, 2, 2)
    assert best[0, 0] == pytest.approx(1 / 50) and best[1, 0] == pytest.approx(1 / 100)
    assert np.isinf(best[0, 1]) and np.isinf(best[1, 1])  # never rewarded: scores 0
    curves = score_curves(rows, best)
    assert curves["B"][1][:, 0].tolist() == pytest.approx([50 / 80, 0.0])
    assert optimal_rates(get_preset("water").context_groups()[0]) is None


def test_the_water_presets_are_the_published_protocol_and_quick_fits_the_cpu() -> None:
    study = get_preset("water")
    assert (study.train.num_seeds, study.train.total_steps, study.groups) == (
        20, 2_000_000, tuple(f"map={i}" for i in range(1, 11)))  # fmt: skip
    assert study.train.algo == config_of("dqn-water") and study.train.algo.crm_scales_replay
    assert [study.train_config(v).counterfactual for v in study.variants] == [
        False, False, True, True, False, False, True, True, True, True]  # fmt: skip
    assert [study.train_config(v).abstract_state for v in study.variants] == [True] * 4 + [
        False] * 2 + [True] * 4  # fmt: skip
    # The reference's network variants (CRM on 3 x 512, 3 x 256, 6 x 64) and QRM (6 x 64 a
    # state): the published DQN otherwise, CRM's batch scaled as published.
    networks = [study.train_config(v) for v in study.variants[6:]]
    assert [c.algo.q_hidden for c in networks] == [(512,) * 3, (256,) * 3] + [(64,) * 6] * 2
    assert [c.state_networks for c in networks] == [False] * 3 + [True]
    assert networks[3].algo == dataclasses.replace(
        config_of("dqn-water"), dueling=False, dueling_hidden=(), q_hidden=(64,) * 6)  # fmt: skip
    hrm = study.train_config("RS+HRM")
    assert hrm.reward_shaping and hrm.algo == DHRMConfig()  # the published DHRM
    quick_hrm = get_preset("water", quick_run=True).train_config("HRM").algo
    assert (quick_hrm.q_hidden, quick_hrm.learning_rate, quick_hrm.scales_replay) == (
        (128, 128), 1e-4, False)  # fmt: skip
    assert quick_hrm.controller_hidden == (64, 64)
    assert "hrm_algo" not in study.to_dict()  # unset: older folders' hashes unchanged
    assert get_preset("water", quick_run=True).to_dict()["hrm_algo"]["name"] == "dhrm"
    assert study.train.abstract_state_kind == "machine_state"
    assert sorted(c.description["task"] for c in study.context_groups()[3].source) == sorted(
        f"t{i}" for i in range(1, 11))  # fmt: skip
    single = get_preset("water-single")
    assert [[c.description for c in g.source] for g in single.context_groups()] == [
        [{"task": "t10"}]] * 10  # fmt: skip
    quick = get_preset("water", quick_run=True)
    assert (quick.groups, quick.train.num_seeds, quick.train.total_steps) == (
        ("map=1", "map=2"), 4, 500_000)  # fmt: skip
    assert quick.train.algo.q_hidden == (128, 128) and quick.variants == study.variants[:6]
    assert not quick.train.algo.crm_scales_replay


def test_a_water_study_scores_by_its_best_episode(tmp_path: Path) -> None:
    tiny = dataclasses.replace(config_of("dqn-water"), q_hidden=(16,), dueling_hidden=(8,),
                               learning_starts=50, epsilon_decay_steps=200)  # fmt: skip
    study = dataclasses.replace(
        get_preset("water-single"), groups=("map=1", "map=2"), variants=("AS+CRM",),
        train=dataclasses.replace(get_preset("water").train, algo=tiny, num_seeds=2,
                                  total_steps=600, eval_interval=300, progress=False))  # fmt: skip
    text = run_learning_study(study, tmp_path / "study", report=lambda _: None)
    assert "the best rewarded greedy episode's of any variant and seed" in text
    rows = list(csv.DictReader((tmp_path / "study" / "evals.csv").open()))
    assert {(r["seed"], r["group"]) for r in rows} == {("0", "0"), ("1", "1")}
    metrics = list(csv.DictReader((tmp_path / "study" / "metrics.csv").open()))
    scores = [float(r["value"]) for r in metrics if r["metric"] == "score"]
    assert scores and all(0.0 <= v <= 1.0 for v in scores)  # 1: the study's best episode
