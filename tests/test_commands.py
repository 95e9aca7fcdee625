"""``rmgeco rm show`` and ``rmgeco contexts sample``."""

from __future__ import annotations

from rmgeco.cli import main
from rmgeco.core.context_sets import load_context_set


def test_rm_show_prints_the_grid_navigation_machine(capsys, tmp_path):
    picture = tmp_path / "rm.png"
    args = ["rm", "show", "--setting", "gn", "--context-space", "obstacles", "--seed", "0"]
    assert main([*args, "--resolution", "2", "--index", "1", "--out", str(picture)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("6 states")  # 4 sectors, on_passenger, picked_up
    assert "on_passenger -> picked_up  [picked_up]  reward 1  shaped +0.000" in out
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main([*args, "--resolution", "whole"]) == 0
    assert capsys.readouterr().out.startswith("3 states")


def test_rm_show_rejects_a_bad_resolution(capsys):
    assert main(["rm", "show", "--resolution", "x"]) == 2
    assert "resolution 'x'" in capsys.readouterr().err


def test_contexts_sample_writes_a_set_that_loads_back(capsys, tmp_path):
    out = tmp_path / "sets" / "contexts.json"
    args = ["contexts", "sample", "--space", "fixed-entities", "--num-source", "3"]
    assert main([*args, "--seed", "4", "--out", str(out)]) == 0
    assert "3 source and 1 target contexts" in capsys.readouterr().out
    loaded = load_context_set(out)
    assert len(loaded.source) == 3 and len(loaded.target) == 1
    described = [c.description for c in (*loaded.source, *loaded.target)]
    assert len({str(d) for d in described}) == 4  # all distinct, target disjoint


def test_contexts_sample_refuses_an_impossible_request(capsys, tmp_path):
    # Grid Navigation on the 4x4 map has 16 passenger cells: 20 distinct contexts do not exist.
    args = ["contexts", "sample", "--space", "fixed-entities", "--num-source", "20"]
    assert main([*args, "--out", str(tmp_path / "c.json")]) == 2
    assert "16" in capsys.readouterr().err


def test_rm_show_prints_an_office_task_with_its_failure_terminal_and_optimum(capsys):
    assert main(["rm", "show", "--env", "office", "--task-option", "task=t3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("6 states, 13 edges; initial u0; terminal u4, fail")
    assert "u3 -> u4  [g & !n]  reward 1" in out and "u0 -> fail  [n]  reward 0" in out
    assert out.rstrip().endswith("t3: optimal 29 steps (return 1, discounted at 0.9: 0.0523)")
    assert main(["rm", "show", "--env", "office", "--context-space", "tasks", "--index", "2"]) == 0
    assert "optimal" in capsys.readouterr().out


def test_rm_show_names_bad_environments_and_tasks(capsys):
    assert main(["rm", "show", "--env", "gridworld"]) == 2
    assert "unknown environment 'gridworld'; allowed: taxi, office" in capsys.readouterr().err
    assert main(["rm", "show", "--env", "office", "--setting", "gn"]) == 2
    assert "office has no task 'gn'; allowed: office" in capsys.readouterr().err
    assert main(["rm", "show", "--task-option", "task=t1"]) == 2  # a Multi-Taxi setting has none
    assert "gn: unknown option(s) 'task'" in capsys.readouterr().err


def test_rm_show_refuses_draw_options_without_a_context_space(capsys):
    # Without --context-space the task's own options make the context: a seed or an index
    # would pick nothing, so they are refused rather than ignored.
    assert main(["rm", "show", "--env", "office", "--seed", "5"]) == 2
    err = capsys.readouterr().err
    assert "--seed 5: pick a context drawn by --context-space; give one, or drop them" in err
    assert main(["rm", "show", "--seed", "1", "--index", "2"]) == 2
    assert "--seed 1, --index 2: pick a context drawn by --context-space" in capsys.readouterr().err
    assert main(["rm", "show", "--context-space", "obstacles", "--index", "-1"]) == 2
    assert "--index -1: give 0 or more" in capsys.readouterr().err
