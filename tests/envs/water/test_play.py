"""``rmgeco play --env water``: the keys push the agent, the colours touched are reported."""

from __future__ import annotations

import io

import jax
import numpy as np

from rmgeco.cli import main
from rmgeco.commands.play import PlayConfig, play_grid
from rmgeco.envs.water import make_water

NONE, UP, RIGHT, DOWN, LEFT = range(5)


def test_play_water_reports_the_contacts_the_jax_env_makes() -> None:
    keys = [*"dddww", *" " * 40, *"ss", *" " * 60]
    lines: list[str] = []
    seen = play_grid(PlayConfig(env="water", water_map=1, max_steps=600), [*keys, "q"],
                     show=lines.append)  # fmt: skip
    env, params = make_water(1, 600)
    _, state = env.reset(jax.random.key(0), params)
    expected = []
    actions = {"d": RIGHT, "w": UP, "s": DOWN, " ": NONE}
    for key in keys:
        _, state, *_ = env.step(jax.random.key(0), state, actions[key], params)
        expected += [c for c, on in zip("abcdef", np.asarray(state.label), strict=True) if on]
    assert seen == expected and seen  # this tour touches balls
    assert lines[-1].endswith(f"none: seen {' '.join(expected)}")
    assert "space none" in lines[0] and lines[0].count("@") == 1


def test_cli_play_water_reads_its_start_state_and_refuses_other_options(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO("d\nq\n"))
    assert main(["play", "--env", "water", "--water-map", "4"]) == 0
    assert "right: seen -" in capsys.readouterr().out
    assert main(["play", "--env", "water", "--craft-map", "2"]) == 2
    assert capsys.readouterr().err == (
        "rmgeco play: error: --craft-map: not read by the Water world (--env water), which "
        "reads --max-steps, --seed and --water-map\n")  # fmt: skip
    assert main(["play", "--env", "water", "--water-map", "11"]) == 2
    assert "Water map 11; allowed: 0-10" in capsys.readouterr().err
