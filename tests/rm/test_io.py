"""Reward machine files: the reward_machines text format, JSON, atomic saves."""

import json
import os
import warnings
from pathlib import Path

import pytest

from rmgeco.rm import io
from rmgeco.rm.io import (
    RewardMachineFormatError,
    from_json,
    load,
    read_text,
    save,
    to_json,
    write_text,
)
from rmgeco.rm.machine import NoMatch, RewardMachine

SAMPLE = "0 # initial state\n[2]\n(0,0,'!a',0)\n(0,1,'a',0)\n(1,1,'!b',0)\n(1,2,'b',1)\n"

# As in the reward_machines project's files: aligned comments, ConstantRewardFunction.
OFFICE = """0      # initial state
[2]    # terminal state
(0,0,'!e&!n',ConstantRewardFunction(0))
(0,1,'e&!g&!n',ConstantRewardFunction(0))
(0,2,'e&g&!n',ConstantRewardFunction(1))
(1,1,'!g&!n',ConstantRewardFunction(0))
(1,2,'g&!n',ConstantRewardFunction(1))
"""


def sample_machine() -> RewardMachine:
    return RewardMachine.build(
        [(0, 0, "!a", 0), (0, 1, "a", 0), (1, 1, "!b", 0), (1, 2, "b", 1)], terminals=[2]
    )


def rich_machine() -> RewardMachine:
    """Every field away from its default, nested formulas, awkward rewards."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # state 3 is unreachable on purpose
        return RewardMachine.build(
            [
                (0, 1, "a | (b | c)", 0.1),
                (0, 2, "!a & !b & !c & (d & z)", -1.5e-7),
                (0, 2, "!a & !b & !c & !d", 1e20),
                (3, 1, "True", -2),
            ],
            initial=0,
            terminals=[2, 1],
            propositions=["d", "c", "b", "a", "z", "unused"],
            num_states=5,
            state_names=["start", "won", "lost", "orphan", "spare"],
            no_match="self_loop",
            state_formulas=["d", None, "True", "!z", None],
        )


def test_reads_a_reward_machines_file_literally():
    machine = read_text(SAMPLE)
    assert machine == sample_machine()
    assert (machine.initial, machine.terminals, machine.propositions) == (0, {2}, ("a", "b"))
    assert machine.run([set(), {"a"}, {"b"}]) == [(0, 0, 0.0), (0, 1, 0.0), (1, 2, 1.0)]


def test_reads_constant_reward_functions():
    machine = read_text(OFFICE)
    assert [(e.source, e.target, str(e.formula), e.reward) for e in machine.edges] == [
        (0, 0, "!e & !n", 0.0),
        (0, 1, "e & !g & !n", 0.0),
        (0, 2, "e & g & !n", 1.0),
        (1, 1, "!g & !n", 0.0),
        (1, 2, "g & !n", 1.0),
    ]
    assert (
        read_text("0\n[1]\n(0, 1, 'a', ConstantRewardFunction( -2.5 ))\n").edges[0].reward == -2.5
    )


def test_blank_lines_comments_and_double_quotes():
    text = '# a task\n\n0\n  # terminals next\n[1, 2]\n(0, 1, "a", 1)  # win\n\n(0,2,"!a",-1)\n'
    machine = read_text(text)
    assert machine.terminals == {1, 2}
    assert machine.step(0, set()) == (2, -1.0)


def test_writes_the_reward_machines_format():
    assert write_text(sample_machine()) == (
        "0  # initial state\n[2]  # terminal states\n"
        "(0,0,'!a',0)\n(0,1,'a',0)\n(1,1,'!b',0)\n(1,2,'b',1)\n"
    )
    wrapped = write_text(read_text(OFFICE), wrap_rewards=True)
    assert wrapped.splitlines()[4] == "(0,2,'e&g&!n',ConstantRewardFunction(1))"
    assert read_text(wrapped) == read_text(OFFICE)


@pytest.mark.parametrize("make", [sample_machine, rich_machine, lambda: read_text(OFFICE)])
def test_text_round_trip_is_exact(make):
    machine = make()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert read_text(write_text(machine)) == machine
        assert read_text(write_text(machine, wrap_rewards=True)) == machine


def test_text_keeps_extra_fields_on_one_meta_line():
    first = write_text(rich_machine()).splitlines()[0]
    assert first.startswith("# rmgeco: ")
    assert json.loads(first.removeprefix("# rmgeco: ")) == {
        "num_states": 5,
        "propositions": ["d", "c", "b", "a", "z", "unused"],
        "state_names": ["start", "won", "lost", "orphan", "spare"],
        "no_match": "self_loop",
        "state_formulas": ["d", None, "True", "!z", None],
    }
    assert "# rmgeco:" not in write_text(sample_machine())


@pytest.mark.parametrize("make", [sample_machine, rich_machine])
def test_json_round_trip_is_exact(make):
    machine = make()
    data = json.loads(json.dumps(to_json(machine)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert from_json(data) == machine


def test_json_holds_every_field():
    assert to_json(sample_machine()) == {
        "format": "rmgeco.reward_machine",
        "version": 1,
        "num_states": 3,
        "initial": 0,
        "terminals": [2],
        "propositions": ["a", "b"],
        "state_names": [],
        "no_match": "error",
        "state_formulas": [],
        "edges": [
            {"source": 0, "target": 0, "formula": "!a", "reward": 0.0},
            {"source": 0, "target": 1, "formula": "a", "reward": 0.0},
            {"source": 1, "target": 1, "formula": "!b", "reward": 0.0},
            {"source": 1, "target": 2, "formula": "b", "reward": 1.0},
        ],
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert from_json(to_json(rich_machine())).no_match == NoMatch.SELF_LOOP


@pytest.mark.parametrize(
    ("text", "line", "column", "problem"),
    [
        ("x\n[1]\n", 1, 1, "expected the initial state (an integer), found 'x'"),
        ("0\n3\n", 2, 1, "expected the list of terminal states such as [3], found '3'"),
        ("0\n(0,1,'a',1)\n", 2, 1, "expected the list of terminal states such as [3], found '('"),
        ("0\n[1 2]\n", 2, 4, "expected ',' or ']', found '2'"),
        ("0 1\n[1]\n", 1, 3, "expected the end of the line, found '1'"),
        (
            "0\n[1]\n(0,1,'a &',1)\n",
            3,
            10,
            "formula 'a &': formula ends where a proposition was expected",
        ),
        ("0\n[1]\n(0,1,'a',1\n", 3, 11, "expected ')' closing the edge, found the end of the line"),
        ("0\n[1]\n(0;1,'a',1)\n", 3, 3, "unexpected character ';'"),
        ("0\n[1]\n(0,1,a,1)\n", 3, 6, "expected the formula in quotes, found 'a'"),
        ("0\n[1]\n(0,1,'a,1)\n", 3, 6, "unclosed quote"),
        ("0\n[1]\n(0,-1,'a',1)\n", 3, 4, "expected the target state (an integer), found '-1'"),
        ("0\n[1]\n(0.5,1,'a',1)\n", 3, 2, "expected the source state (an integer), found '0.5'"),
        (
            "0\n[1]\n(0,1,'a',Reward(1))\n",
            3,
            10,
            "expected the reward (a number or ConstantRewardFunction(number)), found 'Reward'",
        ),
        (
            "0\n[1]\n(0,1,'a',ConstantRewardFunction(x))\n",
            3,
            33,
            "expected the constant reward (a number), found 'x'",
        ),
        ("0\n[1]\n(0,1,'a',1) (1,1,'b',0)\n", 3, 13, "expected the end of the line, found '('"),
        ("0\n[1]\n\n(0,1,'__import__(x)',1)\n", 4, 17, "formula '__import__(x)': unexpected '('"),
        ('# rmgeco: {"colour": 1}\n0\n[1]\n', 1, None, "unknown fields ['colour']"),
        ("# rmgeco: [1]\n0\n[1]\n", 1, None, "expected a JSON object after '# rmgeco:'"),
    ],
)
def test_text_errors_name_line_and_column(text: str, line: int, column: int | None, problem: str):
    with pytest.raises(RewardMachineFormatError) as caught:
        read_text(text, source="task.txt")
    error = caught.value
    assert (error.line, error.column) == (line, column)
    assert error.problem.startswith(problem)
    assert str(error).startswith(f"task.txt, line {line}")


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("", "the text ends before the initial state"),
        ("# only a comment\n0\n", "the text ends before the list of terminal states"),
        ("0\n[1]\n(0,1,'a',1)\n(0,0,'a',0)\n", "non-deterministic"),
        ('# rmgeco: {"num_states": 2}\n0\n[1]\n(0,1,"a",1)\n(0,3,"!a",0)\n', "unknown state 3"),
    ],
)
def test_text_errors_without_a_line(text: str, problem: str):
    with pytest.raises(RewardMachineFormatError, match=problem):
        read_text(text)


def test_edges_out_of_terminal_states():
    text = SAMPLE + "(2,2,'True',ConstantRewardFunction(0))\n"
    with pytest.raises(RewardMachineFormatError, match="leaves the terminal state 2") as caught:
        read_text(text)
    assert caught.value.line == 7
    # The reward_machines loader ignores such edges; so does this reader when asked.
    assert read_text(text, skip_terminal_edges=True) == sample_machine()


def test_json_errors():
    good = to_json(sample_machine())
    cases = [
        ({**good, "colour": 1}, "unknown fields \\['colour'\\]"),
        ({k: v for k, v in good.items() if k != "edges"}, "missing field 'edges'"),
        ({**good, "version": 2}, "expected 'rmgeco.reward_machine' version 1"),
        ({**good, "initial": "0"}, "initial: expected an integer, found '0'"),
        ({**good, "terminals": 2}, "terminals: expected a list"),
        ({**good, "edges": [[0, 1, "a", 1]]}, "edges\\[0\\]: expected an object"),
        ({**good, "edges": [{**good["edges"][0], "reward": "1"}]}, "edges\\[0\\].reward"),
        ({**good, "edges": [{**good["edges"][0], "target": True}]}, "edges\\[0\\].target"),
        ({**good, "edges": [{**good["edges"][0], "formula": "a |"}]}, "edges\\[0\\].formula"),
        ({**good, "no_match": "explode"}, "'explode' is not a valid NoMatch"),
        ({**good, "initial": 2}, "the initial state 2 is also terminal"),
    ]
    for data, problem in cases:
        with pytest.raises(RewardMachineFormatError, match=problem):
            from_json(data)
    with pytest.raises(RewardMachineFormatError, match="expected a JSON object"):
        from_json([])  # type: ignore[arg-type]


def test_non_finite_rewards_cannot_be_written():
    machine = RewardMachine.build([(0, 1, "a", float("inf"))], terminals=[1])
    with pytest.raises(RewardMachineFormatError, match="not finite"):
        write_text(machine)
    with pytest.raises(RewardMachineFormatError, match="not finite"):
        to_json(machine)


@pytest.mark.parametrize("suffix", [".txt", ".json"])
def test_save_and_load_dispatch_on_the_suffix(tmp_path: Path, suffix: str):
    path = tmp_path / f"task{suffix}"
    save(rich_machine(), path)
    content = path.read_text()
    if suffix == ".txt":
        assert content == write_text(rich_machine())
    else:
        assert json.loads(content) == to_json(rich_machine())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load(path) == rich_machine()
        assert load(str(path)) == rich_machine()
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_unknown_suffix_is_refused(tmp_path: Path):
    with pytest.raises(ValueError, match=r"unknown reward machine file type '\.yaml'"):
        save(sample_machine(), tmp_path / "task.yaml")
    with pytest.raises(ValueError, match=r"use \.txt or \.json"):
        load(tmp_path / "task")
    assert list(tmp_path.iterdir()) == []


def test_load_errors_name_the_file(tmp_path: Path):
    text_path, json_path = tmp_path / "bad.txt", tmp_path / "bad.json"
    text_path.write_text("0\n[2]\n(0,2,'a &',1)\n")
    json_path.write_text('{"initial": 0,\n "terminals": [1], "edges": [}')
    with pytest.raises(RewardMachineFormatError, match=f"^{text_path}, line 3, column 10: "):
        load(text_path)
    with pytest.raises(RewardMachineFormatError, match=f"^{json_path}, line 2, column"):
        load(json_path)
    json_path.write_text('{"initial": 0, "terminals": [1], "edges": [], "extra": 1}')
    with pytest.raises(RewardMachineFormatError, match=f"^{json_path}: unknown fields"):
        load(json_path)


def test_failed_save_keeps_the_old_file_and_leaves_nothing(tmp_path: Path):
    path = tmp_path / "task.json"
    save(sample_machine(), path)
    before = path.read_text()
    broken = RewardMachine.build([(0, 1, "a", float("nan"))], terminals=[1])
    with pytest.raises(RewardMachineFormatError):
        save(broken, path)  # fails while making the text, before touching the disk
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["task.json"]


def test_interrupted_write_leaves_no_partial_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    path = tmp_path / "task.txt"
    save(sample_machine(), path)
    before = path.read_text()

    def crash(source: str, target: str) -> None:
        assert Path(source).read_text() == write_text(rich_machine())  # fully written first
        raise OSError("disk gone")

    monkeypatch.setattr(io.os, "replace", crash)
    with pytest.raises(OSError, match="disk gone"):
        save(rich_machine(), path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["task.txt"]  # the temporary file is gone


def test_save_keeps_permissions(tmp_path: Path):
    path = tmp_path / "task.txt"
    path.write_text("old")
    os.chmod(path, 0o640)
    save(sample_machine(), path)
    assert path.stat().st_mode & 0o777 == 0o640
    fresh = tmp_path / "fresh.json"
    save(sample_machine(), fresh)
    assert fresh.stat().st_mode & 0o777 == 0o644
