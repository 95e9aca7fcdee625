"""`rmgeco train` end to end on a tiny problem, and the modification names."""

from __future__ import annotations

import contextlib
import csv
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rmgeco.cli import main
from rmgeco.training.checkpoint import CHECKPOINT
from rmgeco.training.mods import mod_fields, parse_mods, variant_name
from rmgeco.training.tensorboard import read_scalars

TINY = ["--num-source", "1", "--num-target", "1", "--num-seeds", "2", "--eval-interval", "500",
        "--eval-episodes", "2", "--no-progress"]  # fmt: skip


def rows(folder: Path, name: str = "eval.csv") -> list[dict[str, str]]:
    with open(folder / name) as handle:
        return list(csv.DictReader(handle))


def timeless(folder: Path) -> dict:
    """What a run wrote, but for its timings: eval.csv's bytes, train.csv without its sps
    column, and each seed's TensorBoard scalars without charts/SPS."""
    train = [{k: v for k, v in row.items() if k != "sps"} for row in rows(folder, "train.csv")]
    events = {seed.name: {tag: values for tag, values in read_scalars(seed).items()
                          if tag != "charts/SPS"}
              for seed in sorted((folder / "tensorboard").iterdir())}  # fmt: skip
    return {"eval": (folder / "eval.csv").read_bytes(), "train": train, "events": events}


def killed_at_random_and_resumed(args: list[str], out: Path, seed: int) -> str:
    """Run ``rmgeco *args`` (``train ...``) in a process of its own, SIGKILL it at a moment drawn
    from ``seed`` (after 0 to 3 of its checkpoints, then up to a second more: while it
    compiles, between chunks, while it writes its tables or event files, or after it
    ended), and resume it here; returns the moment, for the assertion messages."""
    draw = random.Random(seed)
    checkpoints, delay = draw.randrange(4), draw.uniform(0.0, 1.0)
    process = subprocess.Popen([sys.executable, "-m", "rmgeco.cli", *args, "--out",
                                str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    seen: set[int] = set()  # the checkpoint's inodes: each save replaces the file

    def reached() -> bool:
        if not (out / "run.json").exists():
            return False
        with contextlib.suppress(FileNotFoundError):
            seen.add(os.stat(out / "checkpoint" / CHECKPOINT).st_ino)
        return len(seen) >= checkpoints

    deadline = time.monotonic() + 300
    while process.poll() is None and not reached() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(delay)
    process.kill()
    _, err = process.communicate()
    moment = (f"seed {seed}: killed {delay:.2f} s after checkpoint {len(seen)} "
              f"(exit status {process.returncode})")  # fmt: skip
    assert process.returncode in (0, -9), f"{moment}\n{err.decode()}"
    assert main([*args, "--resume", "--out", str(out)]) == 0, moment
    return moment


def test_mods_parse_in_canonical_order_and_refuse_unknown_names() -> None:
    assert parse_mods(["rs", "AS"]) == ("AS", "RS") and parse_mods("plain") == ()
    assert variant_name("GECO+AS+RS") == "AS+RS+GECO" and variant_name([]) == "plain"
    assert mod_fields("AS+GECOUPT") == {"abstract_state": True, "geco": True, "geco_frozen": True}
    with pytest.raises(ValueError, match="unknown modifications \\['XX'\\]; allowed: AS, RS"):
        parse_mods(["AS", "XX"])
    with pytest.raises(ValueError, match="exclude"):
        parse_mods("GECO+GECOUPT")


@pytest.mark.slow
def test_train_writes_evaluations_refuses_to_overwrite_and_resumes_even_killed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    flags = ["train", *TINY, "--mods", "AS", "RS", "--log", "tensorboard"]
    args = [*flags, "--out", str(out)]
    assert main([*args, "--total-steps", "1000"]) == 0
    assert "AS+RS on gn / obstacles: 2 seeds, 1,000 steps" in capsys.readouterr().out
    first = rows(out)
    # steps 0, 500, 1000 x 2 seeds x (1 source + 1 target context)
    assert len(first) == 3 * 2 * 2 and {r["set"] for r in first} == {"source", "target"}
    assert {"contexts.json", "eval.csv", "train.csv", "summary.json"} <= {
        p.name for p in out.iterdir()
    }
    assert main([*args, "--total-steps", "1000"]) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert main([*args, "--total-steps", "1000", "--resume"]) == 0  # a run that had ended
    assert capsys.readouterr().out.endswith(
        "\n  nothing left to train: the checkpoint was at step 1,000\n")  # fmt: skip
    assert rows(out) == first
    assert main([*args, "--total-steps", "1500", "--resume"]) == 0
    resumed = rows(out)
    assert resumed[: len(first)] == first  # the history is kept, not recomputed
    assert sorted({int(r["step"]) for r in resumed}) == [0, 500, 1000, 1500]
    assert len(resumed) == 4 * 2 * 2
    # TensorBoard: one event file per seed, rewritten whole after the resume
    for seed in (0, 1):
        folder = out / "tensorboard" / f"seed_{seed}"
        assert len(list(folder.glob("events.out.tfevents.*"))) == 1
        scalars = read_scalars(folder)
        assert {"charts/episodic_return", "charts/SPS", "losses/td_loss", "losses/q_values",
                "charts/epsilon", "eval/source_return", "eval/target_success"} <= set(scalars)  # fmt: skip
        assert [step for step, _ in scalars["eval/source_return"]] == [0, 500, 1000, 1500]
        train = [r for r in csv.DictReader((out / "train.csv").open()) if r["seed"] == str(seed)]
        assert [v for _, v in scalars["charts/epsilon"]] == pytest.approx(
            [float(r["epsilon"]) for r in train])  # fmt: skip
        assert all(float(r["sps"]) > 0 for r in train)
    # The same run to 1,500 steps, killed at a random moment and resumed, writes what the
    # run above wrote (a run to 1,000 steps resumed to 1,500 is the run to 1,500), timings
    # aside. The moment is drawn afresh each time and named when it fails.
    killed = tmp_path / "killed"
    moment = killed_at_random_and_resumed([*flags, "--total-steps", "1500"], killed,
                                          random.randrange(2**32))  # fmt: skip
    assert timeless(killed) == timeless(out), moment


def test_train_runs_tabular_q_learning_with_crm_on_office(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "office"
    args = ["train", "--algo", "qlearning", "--setting", "office", "--context-space", "tasks",
            "--num-source", "2", "--num-target", "0", "--num-seeds", "2", "--total-steps", "2000",
            "--eval-interval", "1000", "--eval-episodes", "1", "--mods", "CRM", "--no-progress",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "CRM on office / tasks: 2 seeds, 2,000 steps" in capsys.readouterr().out
    written = rows(out)
    assert len(written) == 3 * 2 * 2 and {r["set"] for r in written} == {"source"}
    summary = (out / "summary.json").read_text()
    assert '"learning_rate": 0.5' in summary and '"counterfactual": true' in summary
    assert '"name": "qlearning"' in summary


def test_every_hyperparameter_is_a_flag_of_train_and_the_studies(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from rmgeco.algorithms.pqn import PQNConfig
    from rmgeco.commands.algo_flag import parse_command
    from rmgeco.commands.experiment_cmd import StudyCommand
    from rmgeco.commands.train_cmd import TrainCommand
    from rmgeco.experiments.presets import get_preset

    args = ["--algo", "pqn", "--algo.learning-rate", "3e-4", "--algo.num-envs", "50",
            "--num-seeds", "3", "--gnn-layer", "gine", "--mods", "AS", "RS"]  # fmt: skip
    command = parse_command(TrainCommand, TrainCommand.defaults, args, prog="t", description="")
    config = command.train_config()
    assert config.algo == PQNConfig(learning_rate=3e-4, num_envs=50)
    assert (config.num_seeds, config.gnn_layer, config.abstract_state) == (3, "gine", True)
    assert config.checkpoint_dir == "runs/train/checkpoint"
    preset = get_preset("fig3", quick_run=True)
    study = parse_command(
        StudyCommand, lambda algo: StudyCommand(preset, quick=True).with_algo(algo),
        ["--quick", "--algo", "dqn-paper", "--algo.gamma", "0.9", "--num-seeds", "2"],
        prog="s", description="",
    ).study  # fmt: skip
    assert (study.train.algo.gamma, study.train.algo.learning_rate) == (0.9, 1e-4)
    assert study.train.num_seeds == 2 and study.source_sizes == preset.source_sizes
    with pytest.raises(SystemExit):
        main(["reproduce", "fig3", "--help"])
    shown = capsys.readouterr().out
    for flag in ("--quick", "--resume", "--out", "--algo ", "--algo.learning-rate",
                 "--num-seeds", "--total-steps", "--target-steps", "--gnn-layer"):  # fmt: skip
        assert flag in shown, flag
    for hidden in ("--geco ", "--checkpoint-dir", "--seeds", "--source-steps", "--preset"):
        assert hidden not in shown, hidden
    assert main(["train", "--algo", "sarsa"]) == 2
    assert "--algo 'sarsa'; allowed: dqn, dqn-paper" in capsys.readouterr().err


def test_algo_swap_takes_the_command_lines_variants() -> None:
    # office-single's own variants include HRM, which a one-hot DQN cannot take: the variants
    # given with --algo replace them before the study is checked.
    from rmgeco.algorithms.dqn import GRID
    from rmgeco.commands.algo_flag import parse_command, selector
    from rmgeco.commands.experiment_cmd import StudyCommand
    from rmgeco.experiments.presets import get_preset

    preset = get_preset("office-single")
    args = ["--algo", "dqn-grid", "--variants", "AS", "AS+CRM"]
    variants = selector(args, "--variants", many=True)
    assert variants == ["AS", "AS+CRM"]
    study = parse_command(
        StudyCommand, lambda algo: StudyCommand(preset).with_algo(algo, variants), args,
        prog="s", description="",
    ).study  # fmt: skip
    assert study.variants == ("AS", "AS+CRM") and study.train.algo == GRID
    with pytest.raises(ValueError, match="deep HRM's option network is a dueling MLP"):
        StudyCommand(preset).with_algo("dqn-grid")  # the preset's HRM variants stay: refused
