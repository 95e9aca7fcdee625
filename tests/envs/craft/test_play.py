"""``rmgeco play --env craft``: the keys move the agent, the letters reached are reported."""

from __future__ import annotations

import io

from rmgeco.cli import main
from rmgeco.commands.play import PlayConfig, play_grid


def test_play_craft_reports_the_letters_reached():
    lines: list[str] = []
    # Map 1's nearest letter, wood (a), is two steps up and five left of the start.
    seen = play_grid(PlayConfig(env="craft"), ["w", "w", *"aaaaa", "q"], show=lines.append)
    assert seen == ["a"] and lines[-1].endswith("left: seen a")
    assert lines[0].splitlines()[20][20] == "@"  # the start, row 20, column 20


def test_cli_play_craft_reads_its_map_and_refuses_taxi_options(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO("s\nq\n"))
    assert main(["play", "--env", "craft", "--craft-map", "4"]) == 0
    assert "down: seen -" in capsys.readouterr().out
    assert main(["play", "--env", "craft", "--pickup-only"]) == 2
    assert capsys.readouterr().err == (
        "rmgeco play: error: --pickup-only: not read by the Craft world (--env craft), which "
        "reads --max-steps, --seed and --craft-map\n")  # fmt: skip
    assert main(["play", "--craft-map", "2"]) == 2
    assert capsys.readouterr().err == (
        "rmgeco play: error: --craft-map: not read by Multi-Taxi (--env taxi), which reads the "
        "taxi options\n")  # fmt: skip
    assert main(["play", "--env", "craft", "--craft-map", "11"]) == 2
    assert "Craft map 11; allowed: 0-10" in capsys.readouterr().err
