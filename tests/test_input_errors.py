"""Bad input at the command line: one line on stderr, exit code 2, nothing written; a run
folder's identity on --resume; configuration fields checked for type, range, finiteness."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rmgeco.algorithms.dqn import DQNConfig
from rmgeco.algorithms.pqn import PQNConfig
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.atomic import check_can_write
from rmgeco.cli import main
from rmgeco.commands.train_cmd import TrainCommand
from rmgeco.experiments.run_folder import start_folder
from rmgeco.training.train_config import TrainConfig

TINY = ["--num-source", "1", "--num-target", "0", "--num-seeds", "1", "--eval-interval", "500",
        "--total-steps", "500", "--eval-episodes", "1", "--no-progress"]  # fmt: skip


def started(out: Path) -> None:
    """``out`` as ``rmgeco train *TINY --out out`` leaves it before it trains (its run.json and
    contexts.json: what a resume is checked against; training first would only cost time)."""
    command = TrainCommand(num_source=1, num_target=0, out=out, progress=False,
                           train=TrainConfig(num_seeds=1, total_steps=500, eval_interval=500,
                                             eval_episodes=1))  # fmt: skip
    start_folder(out, command.train_config(), command.context_set())


def refused(capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    """Run the CLI, assert exit code 2 and one line on stderr without a traceback; return it.
    (A bad ``--algo.FIELD`` is reported by tyro, which parses the algorithm's config: its
    framed message and exit code 2, no traceback either.)"""
    try:
        code = main(args)
    except SystemExit as exit_:
        code = exit_.code
        err = capsys.readouterr().err
        assert code == 2 and "Traceback" not in err and "Error parsing" in err, err
        return " ".join(err.split())
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--total-steps", "0"], "total_steps=0: a whole number, at least 1"),
        (["--total-steps", "-500"], "total_steps=-500"),
        (["--early-stopping-patience", "-1"], "early_stopping_patience=-1"),
        (["--eval-episodes", "0"], "eval_episodes=0"),
        (["--shaping-gamma", "nan"], "shaping_gamma=nan: a number in [0, 1]"),
        (["--algo.gamma", "1.5"], "dqn gamma=1.5"),
        (["--algo", "pqn", "--algo.learning-rate", "inf"], "pqn learning_rate=inf"),
        (["--contexts", "/nonexistent/contexts.json"], "No such file or directory"),
        (["--algo", "qlearning", "--setting", "office", "--context-space", "tasks",
          "--mods", "GECO"], "GECO needs a network"),
        (["--setting", "office", "--num-source", "1", "--algo.encoder", "cnn"], "--algo.encoder cnn reads a uint8 "
         "image [H, W, C], and this task's observation is int32[2]; encoders that read it: mlp, "
         "onehot"),
        (["--algo.encoder", "onehot"], "encoder 'onehot' reads discrete observations, and this "
         "task's environment declares none (no `observation_sizes`)"),
        (["--algo", "pqn", "--task-option", "observation_type=image"], "pqn's encoder (an MLP: "
         "mlp) reads a vector [D], and this task's observation is uint8[32, 32, 3]"),
    ],
)  # fmt: skip
def test_bad_train_options_get_one_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str], named: str
) -> None:
    out = tmp_path / "run"
    err = refused(capsys, ["train", *flags, "--out", str(out)])
    assert err.startswith(("rmgeco train: error: ", "Value error")) and named in err
    assert not out.exists()  # checked before the first file


def test_train_never_writes_into_a_study_folder_or_a_folder_of_other_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study = tmp_path / "study"
    study.mkdir()
    (study / "manifest.json").write_text("{}")
    assert "is a study folder" in refused(capsys, ["train", *TINY, "--out", str(study)])
    assert "is a study folder" in refused(capsys, ["train", *TINY, "--resume", "--out", str(study)])
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert "is not empty (notes.txt)" in refused(capsys, ["train", *TINY, "--out", str(other)])
    assert "holds no rmgeco train run" in refused(
        capsys, ["train", *TINY, "--resume", "--out", str(other)]
    )
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    afile = tmp_path / "afile"
    afile.write_text("")
    assert "is a file" in refused(capsys, ["train", *TINY, "--out", str(afile)])


def test_resume_refuses_another_configuration_naming_the_keys(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    started(out)
    stored = json.loads((out / "run.json").read_text())
    assert stored["command"] == "rmgeco train" and stored["config"]["num_seeds"] == 1
    assert "total_steps" not in stored["config"]  # a resume may go further
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    err = refused(capsys, ["train", *TINY, "--seed", "3", "--mods", "AS", "--resume",
                           "--out", str(out)])  # fmt: skip
    assert "these differ: abstract_state, seed" in err
    err = refused(capsys, ["train", *TINY, "--num-source", "2", "--resume", "--out", str(out)])
    assert "holds other contexts" in err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before  # untouched


def test_a_run_refuses_outputs_it_cannot_write_before_it_trains(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A resume checks every output before it trains or moves the checkpoint on.
    out = tmp_path / "run"
    started(out)
    resume = ["train", *TINY, "--out", str(out), "--resume"]
    (out / "tensorboard").write_text("")
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    err = refused(capsys, [*resume, "--log", "tensorboard"])
    assert err == (f"rmgeco train: error: {out / 'tensorboard'} is a file, not a folder, where "
                   "the TensorBoard event files (--log tensorboard) go; remove it or give "
                   "another --out")  # fmt: skip
    (out / "tensorboard").unlink()
    (out / "eval.csv").mkdir()
    err = refused(capsys, resume)
    assert f"{out / 'eval.csv'} is a folder, where one of the run's files goes" in err
    (out / "eval.csv").rmdir()
    (out / "checkpoint").write_text("")
    assert "checkpoint is a file, not a folder, where the run's checkpoints go" in refused(
        capsys, resume)  # fmt: skip
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != "eval.csv"} == {
        **{k: v for k, v in before.items() if k != "tensorboard"},
        "checkpoint": (out / "checkpoint").stat().st_mtime_ns}  # fmt: skip
    # A study's TensorBoard folder is checked before its manifest is written.
    study = tmp_path / "study"
    study.mkdir()
    (study / "tensorboard").write_text("")
    err = refused(capsys, ["reproduce", "smoke", "--out", str(study), "--log", "tensorboard"])
    assert "tensorboard is a file, not a folder, where the TensorBoard event files" in err
    assert [p.name for p in study.iterdir()] == ["tensorboard"]
    with pytest.raises(ValueError, match=r"^cannot write the files into /sys: Permission denied"):
        check_can_write(Path("/sys/rmgeco"), "the files")  # root may not write there either


def test_draw_options_beside_a_contexts_file_must_agree_with_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    saved = tmp_path / "office.json"
    assert main(["contexts", "sample", "--setting", "office", "--num-source", "2",
                 "--task-option", "max_steps=500", "--out", str(saved)]) == 0  # fmt: skip
    capsys.readouterr()
    out = tmp_path / "run"
    train = ["train", "--contexts", str(saved), "--out", str(out)]
    tail = f"the contexts of --contexts {saved}"
    wrong = {  # flags: the start of the message
        ("--setting", "gn"): f"--setting gn: {tail} are of task office; drop --setting, or "
        "drop --contexts to draw contexts",
        ("--context-space", "objects"): f"--context-space objects: {tail} were drawn by space "
        "tasks",
        ("--num-source", "5"): f"--num-source 5: {tail} hold 2 source contexts",
        ("--num-target", "0"): f"--num-target 0: {tail} hold 1 target contexts",
        ("--context-seed", "3"): f"--context-seed 3: {tail} were drawn with seed 0",
        ("--resolution", "2"): f"--resolution 2: {tail} have resolution ",
        ("--task-option", "max_steps=10"): f"--task-option max_steps=10: {tail} were drawn "
        "with max_steps=500; drop --task-option",
        ("--task-option", "objects=null"): "--task-option objects=None: ",
    }
    for flags, message in wrong.items():
        assert refused(capsys, [*train, *flags]).startswith(f"rmgeco train: error: {message}")
    assert not out.exists()
    # Options that say what the file holds are taken.
    agreeing = TrainCommand(setting="office", context_space="tasks", num_source=2,
                            num_target=1, context_seed=0, resolution="1",
                            task_options=("max_steps=500",), contexts=saved)  # fmt: skip
    assert agreeing.context_set().to_json() == TrainCommand(contexts=saved).context_set().to_json()


def test_a_study_whose_encoder_does_not_fit_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "study"
    err = refused(capsys, ["transfer", "--setting", "office", "--source-sizes", "1",
                           "--algo.encoder", "mixed", "--out", str(out)])  # fmt: skip
    assert err == ("rmgeco transfer: error: --algo.encoder mixed reads {'symbolic': a vector "
                   "[D], 'image': a uint8 image [H, W, C]}, and this task's observation is "
                   "int32[2]; encoders that read it: mlp, onehot")  # fmt: skip
    assert not out.exists()  # refused before the manifest, not in the first unit


def test_fields_that_cannot_work_together_are_refused_what_was_asked_first(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(ValueError, match=r"^dqn batch_size=64 above buffer_size=32: a batch is "
                                         "drawn from the buffer"):  # fmt: skip
        DQNConfig(batch_size=64, buffer_size=32)
    for config in (DQNConfig, PQNConfig):
        with pytest.raises(ValueError, match=r" epsilon_end=0.9 above epsilon_start=0.1: "
                                             "epsilon decays from start to end"):  # fmt: skip
            config(epsilon_start=0.1, epsilon_end=0.9)
    # A modification the algorithm cannot do is named before the sizes of the defaults: 5,000
    # steps between evaluations (the default) are no whole number of 7 x 50-step rollouts.
    pqn = ["train", "--algo", "pqn", "--algo.rollout-length", "7"]
    assert "CRM needs an off-policy learner" in refused(capsys, [*pqn, "--mods", "CRM"])
    assert refused(capsys, pqn).endswith(
        "eval_interval=5000 must be a multiple of pqn's 350 env steps per update: give "
        "--eval-interval 5250 (and --total-steps a multiple of it), or another update size")  # fmt: skip


def test_config_fields_are_checked_for_type_range_and_finiteness() -> None:
    with pytest.raises(ValueError, match=r"dqn batch_size=True: a whole number, at least 1"):
        DQNConfig(batch_size=True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"dqn learning_rate=nan: a finite number above 0"):
        DQNConfig(learning_rate=float("nan"))
    with pytest.raises(ValueError, match=r"dqn reward_scale=inf: a finite number"):
        DQNConfig(reward_scale=float("inf"))
    with pytest.raises(ValueError, match=r"dqn q_hidden=\(64, 0\): a tuple of layer widths"):
        DQNConfig(q_hidden=(64, 0))
    with pytest.raises(ValueError, match=r"qlearning epsilon=-0.1: a number in \[0, 1\]"):
        QLearningConfig(epsilon=-0.1)
    with pytest.raises(ValueError, match=r"pqn lambda_=2.0: a number in \[0, 1\]"):
        PQNConfig(lambda_=2.0)
    with pytest.raises(ValueError, match=r"train gnn_dropout=1.0: a number in \[0, 1\)"):
        TrainConfig(gnn_dropout=1.0)
    with pytest.raises(ValueError, match=r"train num_seeds='4': a whole number"):
        TrainConfig(num_seeds="4")  # type: ignore[arg-type]
    assert DQNConfig(q_hidden=()).q_hidden == ()  # a linear head is allowed
