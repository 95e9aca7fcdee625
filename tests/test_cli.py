"""The command line: demo, play, bench, and the shortest paths the demo drives along."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys

import jax
import numpy as np
import pytest

from rmgeco.cli import main
from rmgeco.commands.demo import scripted_episode
from rmgeco.commands.play import KEY_ACTIONS, PlayConfig, action_for, play
from rmgeco.envs.taxi import make_env
from rmgeco.envs.taxi.navigation import move_table, shortest_path
from tests.scripts import ROOT

SOUTH, NORTH, EAST, WEST = range(4)


def test_shortest_path_goes_around_a_wall():
    _, params = make_env(domain_map="SMALL_4X4_RMGECO")
    table = move_table(params)
    # (0, 1) | (0, 2) are walled apart: the way round is down, east, up.
    path = shortest_path(table, (0, 0), (0, 2))
    assert len(path) == 4 and path[-1] == NORTH
    cell = (0, 0)
    for move in path:
        cell = tuple(table[cell][move].tolist())
    assert cell == (0, 2)
    assert tuple(table[0, 1, EAST]) == (0, 1)  # the wall bounces the taxi back
    assert tuple(table[0, 1, SOUTH]) == (1, 1)  # vertical moves are never walled


def test_shortest_path_on_an_open_map_is_manhattan():
    _, params = make_env(domain_map="SMALL_NO_OBS_MAP")
    path = shortest_path(move_table(params), (0, 0), (4, 4))
    assert len(path) == 8 and path.count(SOUTH) == 4 and path.count(EAST) == 4


def test_shortest_path_reports_an_unreachable_goal():
    rows = ["+---+", "| |X|", "+---+"]
    _, params = make_env(domain_map=rows, pickup_only=True)
    with pytest.raises(ValueError, match="no path"):
        shortest_path(move_table(params), (0, 0), (0, 1))


def test_demo_episode_delivers_the_passenger():
    lines: list[str] = []
    total = scripted_episode(seed=3, show=lines.append)
    steps = [line for line in lines if line.startswith("step ")]
    # -1 a step, +100 for the final dropoff: the return counts the steps taken.
    assert total == 100 - len(steps)
    assert "final_dropoff" in steps[-1]
    assert lines[-1] == f"return: {total:g} (terminated)"


def test_play_keys_map_to_actions():
    names = ["south", "north", "east", "west", "pickup", "dropoff", "standby"]
    assert action_for("\x1b[A", names) == NORTH
    assert action_for("d", names) == EAST
    assert action_for("r", names) is None  # refuel only exists with finite fuel
    assert set(KEY_ACTIONS.values()) >= set(names)


def test_play_session_picks_the_passenger_up():
    config = PlayConfig(pickup_only=True, seed=5)
    env, params = make_env(
        domain_map=config.map, pickup_only=True, max_steps=100, has_standby_action=True
    )
    _, reset_key = jax.random.split(jax.random.key(config.seed))
    _, state = env.reset(reset_key, params)
    start, passenger = (
        tuple(np.asarray(c).tolist()) for c in (state.taxi_cell[0], state.passenger_cell[0])
    )
    keys = [
        {SOUTH: "s", NORTH: "w", EAST: "d", WEST: "a"}[m]
        for m in shortest_path(move_table(params), start, passenger)
    ]
    lines: list[str] = []
    total = play(config, [*keys, "p", "q"], show=lines.append)
    assert total == 100 - (len(keys) + 1)
    assert any("episode over (terminated)" in line for line in lines)


def test_play_rejects_an_unknown_map():
    with pytest.raises(ValueError, match="known maps"):
        play(PlayConfig(map="NOPE"), [])


def test_cli_unknown_command(capsys):
    assert main(["fly"]) == 2
    assert "unknown command 'fly'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "error"),
    [
        (["rm", "shwo"], "rmgeco rm: error: unknown subcommand 'shwo'; allowed: show\nusage:"),
        (["rm"], "rmgeco rm: error: a subcommand is needed: show\nusage: rmgeco rm show"),
        (
            ["contexts", "draw"],
            "rmgeco contexts: error: unknown subcommand 'draw'; allowed: sample",
        ),
        (["bench", "gpu"], "rmgeco bench: error: unknown subcommand 'gpu'; allowed: env, train"),
    ],
)
def test_an_unknown_or_missing_subcommand_is_named(capsys, args, error):
    assert main(args) == 2
    assert capsys.readouterr().err.startswith(error)
    assert main([args[0], "--help"]) == 0
    assert capsys.readouterr().out.startswith(f"usage: rmgeco {args[0]} ")


def test_bench_env_prints_one_json_object(capsys):
    sizes = [
        "--batch-size",
        "8",
        "--batched-steps",
        "5",
        "--single-steps",
        "5",
        "--gymnasium-steps",
        "5",
        "--repeats",
        "1",
    ]
    assert main(["bench", "env", "--json", *sizes]) == 0
    result = json.loads(capsys.readouterr().out)
    for name in ("batched_steps_per_s", "single_steps_per_s", "gymnasium_steps_per_s"):
        assert isinstance(result[name], int) and result[name] > 0
    assert result["config"]["batch_size"] == 8
    # Same-run ratios from this run's figures; the original's figure is a quote, marked so.
    assert result["batched_over_single"] == round(
        result["batched_steps_per_s"] / result["single_steps_per_s"], 1)  # fmt: skip
    assert result["original_quoted"]["measured_in_this_run"] is False
    assert main(["bench", "env", *sizes]) == 0
    text = capsys.readouterr().out
    assert "Same run: batched " in text and "Quoted, not measured in this run: the original" in text
    assert (
        text.startswith("Multi-Taxi, Grid Navigation")
        and "| measurement | steps/s | what |" in text
    )


def test_a_closed_pipe_ends_quietly_with_sigpipes_status():
    # `rmgeco rm show ... | head`: the reader is gone before anything is written.
    process = subprocess.Popen(
        [sys.executable, "-m", "rmgeco.cli", "rm", "show", "--setting", "gn"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
    )  # fmt: skip
    process.stdout.close()  # type: ignore[union-attr]
    stderr = process.stderr.read()  # type: ignore[union-attr]
    assert process.wait(timeout=120) == 128 + signal.SIGPIPE and stderr == b""


def quoted_commands() -> list[list[str]]:
    """Every command (with its subcommand or preset) that the README and the docs quote."""
    from rmgeco.cli import BENCH, COMMANDS, CONTEXTS, RM
    from rmgeco.experiments.presets import PRESETS

    second = {"bench": BENCH, "rm": RM, "contexts": CONTEXTS, "reproduce": PRESETS}
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    found = set()
    for page in pages:
        for command, word in re.findall(r"rmgeco ([a-z]+)(?: ([a-z0-9-]+))?", page.read_text()):
            if command in COMMANDS:
                found.add((command, word) if word in second.get(command, ()) else (command,))
    return sorted(list(words) for words in found)


def test_every_command_the_docs_quote_answers_help_with_a_description(capsys):
    commands = quoted_commands()
    assert ["reproduce", "fig3"] in commands and ["rm", "show"] in commands and ["demo"] in commands
    for words in commands:
        try:
            status = main([*words, "--help"])
        except SystemExit as exit_:  # tyro's --help
            status = exit_.code
        out = capsys.readouterr().out
        assert status == 0, words
        assert out.startswith(f"usage: rmgeco {words[0]}"), (words, out[:200])
        described = [line for line in out.splitlines()[1:] if line.strip()]
        assert len(described) >= 2, (words, out)  # more than the usage line


def test_reproduce_help_says_what_every_preset_runs_and_how_long(capsys):
    from rmgeco.experiments.presets import ABOUT, PRESETS

    assert set(ABOUT) == set(PRESETS)  # a new preset needs its line
    assert main(["reproduce", "--help"]) == 0
    out = capsys.readouterr().out
    pad = " " * (len("zero-shot-observed") - len("fig3") + 2)  # the longest name, then two
    assert f"  fig3{pad}42 runs x 15 seeds; the paper's Fig. 3" in out
    assert "  office-crm          4 runs x 60 seeds; " in out and "(0.5 min)" in out
    assert "  zero-shot-observed  6 runs x 15 seeds; " in out  # never runs into its name
    assert "measured 2026-12-17 where no other date is given" in out
    assert main(["reproduce"]) == 2  # no preset: an error, and the list
    assert capsys.readouterr().err.startswith("rmgeco reproduce: error: a preset is needed: fig3")
