"""The transfer protocol, presets and CLI: plans, validation, an end-to-end smoke study, and
an experiment killed mid-run that resumes to the same results."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rmgeco.algorithms.pqn import PQNConfig
from rmgeco.cli import main
from rmgeco.experiments.presets import FIG7_ABLATION, PRESETS, get_preset, quick
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore, StoreError
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import plan
from rmgeco.latent.points import q_points
from rmgeco.latent.trained import load_trained
from rmgeco.training.tensorboard import read_scalars
from rmgeco.training.train_config import TrainConfig
from tests.compile_flags import two_device_xla_flags
from tests.test_latent import mean_lengths
from tests.tiny_study import TINY, TINY_FLAGS

SMOKE = PRESETS["smoke"]


def test_plan_runs_each_transfer_after_its_source() -> None:
    units = plan(SMOKE)
    names = [u.name for u in units]
    assert len(units) == 2 * (1 + 2 * 2)  # variants x (scratch + sizes x (source, transfer))
    assert names[:3] == ["scratch/AS+RS/whole/n=0", "source/AS+RS/whole/n=1",
                         "transfer/AS+RS/whole/n=1"]  # fmt: skip
    for i, unit in enumerate(units):
        if unit.phase == "transfer":
            assert units[i - 1] == unit.source()


def test_config_errors_name_the_bad_value() -> None:
    with pytest.raises(ValueError, match="unknown modifications \\['XYZ'\\]"):
        ExperimentConfig(variants=("AS+XYZ",))
    with pytest.raises(ValueError, match="a readout or GNN option needs GECO"):
        ExperimentConfig(variants=("AS+RS@mean",))
    with pytest.raises(ValueError, match="target_steps=1000 must be a multiple"):
        ExperimentConfig(target_steps=1000, train=TrainConfig(eval_interval=300, total_steps=900))
    with pytest.raises(
        ValueError, match="CRM needs an off-policy learner of counterfactual experience: pqn"
    ):
        ExperimentConfig(variants=("AS+CRM",), train=TrainConfig(algo=PQNConfig()))
    with pytest.raises(ValueError, match="unknown context space 'walls'"):
        ExperimentConfig(context_space="walls")
    with pytest.raises(ValueError, match="unknown preset 'fig4'; allowed: fig3"):
        get_preset("fig4")


def test_presets_match_the_paper_figures() -> None:
    fig3 = PRESETS["fig3"]
    assert (fig3.resolution_names, fig3.source_sizes, fig3.train.num_seeds) == (
        ("whole", "2", "1"),
        (1, 5, 10),
        15,
    )
    assert fig3.all_variants() == ("AS+RS", "AS+RS+GECO")
    fig6 = PRESETS["fig6"]
    assert (fig6.context_space, fig6.train.num_seeds) == ("changing-entities", 5)
    assert (fig6.resolution_names, fig6.source_sizes) == (("whole", "2", "1"), (1, 2, 5, 10))
    assert fig6.all_variants() == ("plain", "GECO")
    assert PRESETS["fig8"].all_variants() == ("AS+RS+GECO", "AS+RS+GECO@mean")
    ablation = PRESETS["fig7-ablation"]
    assert ablation.all_variants() == FIG7_ABLATION  # written canonical
    assert (ablation.context_space, ablation.resolution_names, ablation.source_sizes) == (
        "fixed-entities", ("1",), (10,))  # fmt: skip
    layers = {v: ablation.train_config(v, "source") for v in FIG7_ABLATION}
    assert layers["AS+RS+GECO,layer=gine"].gnn_layer == "gine"
    assert layers["AS+RS+GECO,depth=6"].gnn_depth == 6 and layers["AS+RS+GECO"].gnn_depth == 3
    assert not layers["AS+GECO"].reward_shaping and layers["AS+GECO"].geco
    assert fig3.train.is_eval_step(250) and not fig3.train.is_eval_step(5_250)
    small = quick(fig3)
    assert small.train.num_seeds == 4 and small.source_sizes == (1, 10)
    assert small.resolution_names == ("whole", "1") and small.train.total_steps <= 20_000
    transfer = dataclasses.replace(fig3, restart_epsilon=False).train_config("AS+RS", "transfer")
    assert transfer.algo.epsilon_start == transfer.algo.epsilon_end


def test_a_folder_of_another_study_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    ResultsStore.open(tmp_path / "x", {"something": "else"})
    assert main(["reproduce", "smoke", "--out", str(tmp_path / "x"), "--resume"]) == 2
    assert "rmgeco reproduce: error:" in capsys.readouterr().err
    with pytest.raises(StoreError):
        ResultsStore.open(tmp_path / "x", SMOKE.to_dict(), resume=True)


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_study")
def test_smoke_study_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture, tiny_run: tuple[Path, Programs],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    from rmgeco.experiments import transfer_protocol
    from rmgeco.experiments.executors import LocalExecutor

    # The command's local executor starts from (a copy of) the programs of tiny_run, whose
    # runs are this study's AS+RS+GECO ones: only the AS+RS programs are built here.
    built = tiny_run[1]
    programs = Programs({k: list(v) for k, v in built.trainers.items()},
                        {k: list(v) for k, v in built.evaluators.items()})  # fmt: skip
    monkeypatch.setattr(transfer_protocol, "LocalExecutor", lambda: LocalExecutor(programs))
    out = tmp_path / "smoke"
    args = ["reproduce", "smoke", "--out", str(out), "--source-sizes", "1", "--gnn-depth", "1",
            "--log", "tensorboard"]  # fmt: skip
    assert main(args) == 0
    assert sum(map(len, programs.trainers.values())) == 2  # tiny_run's and AS+RS's
    printed = capsys.readouterr().out
    assert "| whole | AS+RS+GECO | 1 |" in printed and "rmgeco plot" in printed
    store = ResultsStore.load(out)
    rows = store.read_evals()
    phases = {(r["phase"], r["context_set"]) for r in rows}
    assert phases == {
        (p, s) for p in ("source", "transfer", "scratch") for s in ("source", "target")
    }
    # 2 variants x (source + transfer + scratch), 2 seeds, steps 0..1000 / 0..500 every 500
    assert (
        len([r for r in rows if r["phase"] == "source" and r["context_set"] == "target"])
        == 2 * 2 * 3
    )
    metrics = store.read_metrics()
    geco = [r for r in metrics if r["variant"] == "AS+RS+GECO" and r["metric"] == "jumpstart"]
    assert {r["statistic"] for r in geco} >= {"mean", "iqm", "ci_low", "ci_high", "n",
                                              "p_improvement_vs_AS+RS"}  # fmt: skip
    source = {r["statistic"] for r in metrics if r["metric"] == "source_time_to_threshold"}
    assert {"mean", "censored", "p_improvement_vs_AS+RS"} <= source
    summary = (out / "summary.md").read_text()
    assert summary.startswith("# smoke: transfer metrics") and "## Source training" in summary
    # the whole map, one source context: C1 (one source), C2 (whole map), C4 (the source)
    claims = summary.partition("## The paper's claims")[2]
    names = [line.split(" | ")[0] for line in claims.splitlines() if line.startswith("| C")]
    assert names == ["| C1", "| C2", "| C4"]
    assert main(["plot", str(out)]) == 0
    assert (out / "plots" / "curves.png").stat().st_size > 10_000
    # rmgeco latent reads a source run: its visited states are the episodes of the
    # evaluation whose weights the transfer started from (the best mean source return).
    unit = "source/AS+RS+GECO/whole/n=1"
    assert main(["latent", str(out), "--unit", unit, "--seed", "1"]) == 0
    run = load_trained(out, 1, unit)
    source = [
        r for r in rows if (r["phase"], r["variant"], r["seed"]) == ("source", "AS+RS+GECO", 1)
    ]
    means = {s: np.mean([r["return"] for r in source if r["step"] == s and
                         r["context_set"] == "source"]) for s in sorted({r["step"] for r in source})}  # fmt: skip
    assert run.best_step == max(means, key=lambda s: (means[s], -s))
    best = {(r["context_set"], r["context"]): pytest.approx(r["length"])
            for r in source if r["step"] == run.best_step}  # fmt: skip
    assert mean_lengths(q_points(run, max_points=None)) == best
    latent = out / "latent" / "source__AS+RS+GECO__whole__n=1"
    assert {"gnn-pca.png", "q-pca.pdf", "q.csv"} <= {p.name for p in latent.iterdir()}
    assert main(["latent", str(out), "--unit", "transfer/AS+RS+GECO/whole/n=1"]) == 2
    assert "not a source run" in capsys.readouterr().err
    # TensorBoard: every run, every seed; a transfer's target is the store's target
    units = {p.name for p in (out / "tensorboard").iterdir()}
    assert len(units) == 2 * 3 and "transfer__AS+RS+GECO__whole__n=1" in units
    scalars = read_scalars(out / "tensorboard" / "transfer__AS+RS+GECO__whole__n=1" / "seed_1")
    target = [r for r in rows if (r["phase"], r["variant"], r["context_set"], r["seed"])
              == ("transfer", "AS+RS+GECO", "target", 1)]  # fmt: skip
    assert [v for _, v in scalars["eval/target_return"]] == pytest.approx(
        [r["return"] for r in sorted(target, key=lambda r: r["step"])])  # fmt: skip


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_study")  # on the worker that has computed tiny_store
def test_a_killed_study_resumes_to_the_same_results(
    tmp_path: Path, tiny_run: tuple[Path, Programs]
) -> None:
    from rmgeco.commands.experiment_cmd import run_study
    from rmgeco.experiments.executors import LocalExecutor

    tiny_store, programs = tiny_run
    env = {**os.environ, "XLA_FLAGS": two_device_xla_flags()}
    killed = tmp_path / "killed"
    command = [sys.executable, "-m", "rmgeco.cli", "reproduce", "smoke", *TINY_FLAGS, "--out",
               str(killed)]  # fmt: skip
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 300
    while len(list((killed / "units").glob("*.done"))) < 2 and time.monotonic() < deadline:
        assert process.poll() is None, "the study ended before it could be killed"
        time.sleep(0.2)
    process.send_signal(signal.SIGKILL)
    process.wait()
    done = len(list((killed / "units").glob("*.done")))
    assert 2 <= done < len(plan(TINY))
    assert not (killed / "metrics.csv").exists()
    # Resumed here, on the programs the reference's runs compiled (what `--resume` runs).
    lines: list[str] = []
    run_study(TINY, killed, resume=True, report=lines.append, executor=LocalExecutor(programs))
    assert lines[0] == f"resuming: {done} of {len(plan(TINY))} runs already done"
    for name in ("evals.csv", "metrics.csv"):
        assert (killed / name).read_bytes() == (tiny_store / name).read_bytes()


@pytest.mark.parametrize("name", ["settings-ap", "settings-pd", "settings-pdfc"])
def test_the_other_settings_presets_set_up(name: str) -> None:
    from rmgeco.experiments.units import context_set
    from rmgeco.training.setup import make_setup

    config = PRESETS[name]
    contexts = context_set(config, config.resolution_names[0], config.source_sizes[0])
    assert contexts.setting == name.split("-")[1] and len(contexts.source) == 5
    _, source, sets = make_setup(config.train_config("AS+RS+GECO", "source"), contexts)
    assert source.graphs is not None and set(sets) == {"source", "target"}


@pytest.mark.parametrize("space", ["tasks", "maps"])
def test_the_craft_transfer_presets_hold_out_a_context_and_embed_the_machines(space) -> None:
    from rmgeco.experiments.units import context_set
    from rmgeco.training.setup import make_setup

    config = PRESETS[f"craft-{space}"]
    largest = max(config.source_sizes)
    contexts = context_set(config, config.resolution_names[0], largest)
    assert contexts.setting == "craft" and len(contexts.source) == largest
    described = [c.description for c in (*contexts.source, *contexts.target)]
    key = {"tasks": "task", "maps": "map"}[space]
    assert len({d[key] for d in described}) == largest + 1  # the target's is unseen
    _, source, sets = make_setup(config.train_config("AS+RS+GECO", "source"), contexts)
    assert source.graphs is not None and set(sets) == {"source", "target"}


def test_a_study_stored_in_the_flat_form_keeps_its_identity(tmp_path: Path) -> None:
    from rmgeco.experiments.legacy import flat_form, study_identity
    from rmgeco.experiments.store import config_hash

    # The hash `rmgeco reproduce smoke` stored before `abstract_state_kind` existed (and
    # before the training config was nested).
    before = "212a2ed10a6874295cb4c8e683696cc19350951772777ec6cfa2e4d9c972510c"
    flat = flat_form(SMOKE)
    assert flat is not None and config_hash(flat) == before
    old = tmp_path / "old"
    ResultsStore.open(old, flat)
    assert study_identity(SMOKE, old) == flat  # same options: it resumes
    fewer = dataclasses.replace(SMOKE, train=dataclasses.replace(SMOKE.train, num_seeds=3))
    with pytest.raises(StoreError, match="differ from it in seeds"):
        study_identity(fewer, old)
    gine = dataclasses.replace(SMOKE, train=dataclasses.replace(SMOKE.train, gnn_layer="gine"))
    with pytest.raises(StoreError, match="cannot be written in its form"):
        study_identity(gine, old)

    assert study_identity(gine, tmp_path / "new") == gine.to_dict()
    office = get_preset("office-tasks")
    assert flat_form(office)["abstract_state_kind"] == "rm_state"  # type: ignore[index]
    assert office.train_config("AS+RS", "source").abstract_state_kind == "rm_state"


def test_a_study_made_before_a_field_was_added_still_resumes(tmp_path: Path) -> None:
    from rmgeco.experiments.legacy import study_identity
    from rmgeco.experiments.store import canonical_json

    stored = json.loads(canonical_json(SMOKE.to_dict()))
    for added in ("dense_eval_steps", "late_eval_interval"):  # fields newer than the study
        del stored["train"][added]
    folder = tmp_path / "study"
    ResultsStore.open(folder, stored)
    identity = study_identity(SMOKE, folder)
    assert canonical_json(identity) == canonical_json(stored)
    ResultsStore.open(folder, identity, resume=True)  # resumes: the defaults are the old runs
    later = dataclasses.replace(SMOKE, train=dataclasses.replace(SMOKE.train,
                                                                 late_eval_interval=1_000))  # fmt: skip
    with pytest.raises(StoreError, match=r"differ: train\.late_eval_interval"):
        ResultsStore.open(folder, study_identity(later, folder), resume=True)


def test_the_manifest_records_the_algorithm_and_its_config() -> None:
    train = TrainConfig(
        algo=PQNConfig(lambda_=0.3, num_envs=25), total_steps=1000, eval_interval=500
    )
    data = dataclasses.replace(SMOKE, train=train).to_dict()
    assert data["train"]["algo"]["name"] == "pqn" and data["train"]["algo"]["lambda_"] == 0.3
    assert "seeds" not in data and data["train"]["num_seeds"] == 1


def test_the_craft_transfer_presets_read_the_cell_as_one_hots() -> None:
    from rmgeco.core.context_sets import make_set
    from rmgeco.nn.networks import OneHotEncoder
    from rmgeco.training.setup import make_setup

    for name in ("craft-tasks", "craft-maps"):
        config = get_preset(name)
        assert isinstance(config, ExperimentConfig) and config.train.algo.encoder == "onehot"
    assert get_preset("office-tasks").train.algo.encoder == "mlp"  # its measured results stand
    config = get_preset("craft-maps")
    train = config.train_config("AS+RS", "source")
    contexts = make_set("tasks", "craft", 1, 0, {}, {}, [{"task": "t1"}], [])
    setup, _, _ = make_setup(train, contexts, ("source",))
    encoder = setup.network.encoder
    assert isinstance(encoder, OneHotEncoder) and encoder.sizes == (41, 41)  # rows, columns
