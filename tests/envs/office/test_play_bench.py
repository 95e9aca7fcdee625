"""``rmgeco play --env office`` and ``rmgeco bench env --env office``."""

from __future__ import annotations

import io
import json

import jax
import jax.numpy as jnp

from rmgeco.bench.env_bench import ResetOnDone
from rmgeco.cli import main
from rmgeco.commands.play import GRID_KEY_ACTIONS, PlayConfig, action_for, play, play_grid
from rmgeco.envs.office import make_office

KEYS = {0: "w", 1: "d", 2: "s", 3: "a"}
# From the start to the coffee at (3, 6), then the office at (4, 4).
TO_COFFEE = "wawdwwawdwds"
TO_OFFICE = "dss"


def test_office_keys_map_to_actions():
    names = ["up", "right", "down", "left"]
    assert [action_for(k, names, GRID_KEY_ACTIONS) for k in "wdsa"] == [0, 1, 2, 3]
    assert action_for("\x1b[D", names, GRID_KEY_ACTIONS) == 3
    assert action_for("p", names, GRID_KEY_ACTIONS) is None
    assert PlayConfig().env == "taxi"  # Multi-Taxi stays the default


def test_play_office_reports_the_labels_seen():
    lines: list[str] = []
    config = PlayConfig(env="office", max_steps=100)
    seen = play_grid(config, [*TO_COFFEE, *TO_OFFICE, "x", "q", "w"], show=lines.append)
    assert seen == ["f", "g"]
    assert lines[0].splitlines()[15] == "|. a A . n . . n . . d .|"
    assert "agent (3, 6), time 12, labels f" in lines[12]
    assert lines[12].endswith("down: seen f")
    assert lines[15].splitlines()[-2:] == ["agent (4, 4), time 15, labels g", "down: seen f g"]
    assert lines[16].startswith("key 'x' does nothing here")
    assert len(lines) == 17  # q ends the session before the last w


def test_play_office_truncates_and_restarts():
    lines: list[str] = []
    total = play(PlayConfig(env="office", max_steps=2), ["d", "a", "d", "n", "w"], lines.append)
    assert total == 0.0
    assert lines[3] == "episode over (truncated); n for a new one, q to quit"
    assert lines[4] == lines[3]  # no move once the episode is over
    assert lines[5].startswith("new episode\n")
    assert "agent (2, 2), time 1, labels -" in lines[6]


def test_cli_play_office_reads_keys_from_stdin(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO("w\nq\n"))
    assert main(["play", "--env", "office"]) == 0
    out = capsys.readouterr().out
    assert "agent (2, 1), time 0, labels -" in out and "up: seen -" in out
    # Multi-Taxi's options would be ignored by the Office world: refused, naming them.
    assert main(["play", "--env", "office", "--map", "xyz", "--num-passengers", "3"]) == 2
    assert capsys.readouterr().err == (
        "rmgeco play: error: --map, --num-passengers: not read by the Office world (--env "
        "office), which reads --max-steps and --seed\n")  # fmt: skip


def test_reset_on_done_restarts_at_the_limit():
    env, params = make_office(max_steps=2)
    auto = ResetOnDone(env)
    _, state = auto.reset(jax.random.key(0), params)
    cells = []
    for _ in range(3):
        _, state, _, _, truncated, _ = auto.step(jax.random.key(0), state, jnp.int32(1), params)
        cells.append((state.position.tolist(), int(state.time), bool(truncated)))
    assert cells == [([3, 1], 1, False), ([2, 1], 0, True), ([3, 1], 1, False)]


def test_bench_env_office_prints_one_json_object(capsys):
    sizes = ["--batch-size", "8", "--batched-steps", "5", "--single-steps", "5"]
    sizes += ["--gymnasium-steps", "5", "--repeats", "1"]
    assert main(["bench", "env", "--env", "office", "--json", *sizes]) == 0
    result = json.loads(capsys.readouterr().out)
    for name in ("batched_steps_per_s", "single_steps_per_s", "gymnasium_steps_per_s"):
        assert isinstance(result[name], int) and result[name] > 0
    assert result["config"]["env"] == "office" and result["options"] == {"max_steps": 1000}
    assert result["original_quoted"] is None
