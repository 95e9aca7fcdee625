"""The reward_machines semantics of overlapping edges (``overlap="first-match"``): the first
edge in file order whose formula holds wins; the default stays strict determinism."""

import itertools
from pathlib import Path

import pytest

from rmgeco.rm.formula import evaluate, parse
from rmgeco.rm.io import Overlap, RewardMachineFormatError, load, read_text, write_text

# Out of state 0, 'a' and 'b' overlap on {a, b} and lead to different states.
OVERLAPPING = """0  # initial state
[1, 2]
(0,1,'a',ConstantRewardFunction(1))
(0,2,'b',ConstantRewardFunction(2))
(0,0,'!a&!b',ConstantRewardFunction(0))
"""


def _first_match_by_hand(label: set[str]) -> tuple[int, float]:
    """What reward_machines' loop over the edges in file order does in state 0."""
    edges = [("a", 1, 1.0), ("b", 2, 2.0), ("!a&!b", 0, 0.0)]
    for formula, target, reward in edges:
        if all(
            (lit[1:] not in label) if lit.startswith("!") else lit in label
            for lit in formula.split("&")
        ):
            return target, reward
    raise AssertionError("no edge")


def test_first_match_takes_the_first_edge_in_file_order():
    machine = read_text(OVERLAPPING, overlap="first-match")
    for bits in itertools.product([False, True], repeat=2):
        label = {p for p, bit in zip("ab", bits, strict=True) if bit}
        assert machine.step(0, label) == _first_match_by_hand(label)
    assert machine.step(0, {"a", "b"}) == (1, 1.0)  # both match: the first edge's target
    # The second edge's formula is conjoined with the negation of the first.
    assert [str(e.formula) for e in machine.edges] == ["a", "b & !a", "!a & !b"]


def test_strict_is_the_default_and_names_the_overlap():
    for kwargs in [{}, {"overlap": "strict"}, {"overlap": Overlap.STRICT}]:
        with pytest.raises(RewardMachineFormatError) as caught:
            read_text(OVERLAPPING, source="t5.txt", **kwargs)
        message = str(caught.value)
        assert message.startswith(
            "t5.txt: non-deterministic: edges (0, 1, 'a', 1) and (0, 2, 'b', 2) can both hold"
        )
        assert "overlap='first-match'" in message


def test_bad_overlap_values_are_refused(tmp_path: Path):
    for value in ["first", "FIRST-MATCH", None, 1]:
        with pytest.raises(ValueError, match="allowed: 'strict', 'first-match'"):
            read_text(OVERLAPPING, overlap=value)  # type: ignore[arg-type]
    path = tmp_path / "t5.txt"
    path.write_text(OVERLAPPING)
    assert load(path, overlap="first-match").step(0, {"a", "b"}) == (1, 1.0)
    with pytest.raises(ValueError, match="allowed: 'strict', 'first-match'"):
        load(path, overlap="last-match")
    json_path = tmp_path / "t5.json"
    json_path.write_text("{}")
    with pytest.raises(ValueError, match=r"is for \.txt files; JSON files are strict"):
        load(json_path, overlap="first-match")


def test_first_match_leaves_deterministic_files_alone():
    text = "0\n[2]\n(0,0,'!e&!n',0)\n(0,1,'e&!g&!n',0)\n(0,2,'e&g&!n',1)\n(1,1,'!g&!n',0)\n(1,2,'g&!n',1)\n"
    assert read_text(text, overlap="first-match") == read_text(text)


def test_overlaps_with_one_outcome_are_kept_as_written():
    text = "0\n[1]\n(0,0,'!a',0)\n(0,0,'!b',0)\n(0,1,'a&b',1)\n(0,1,'True',0)\n"
    machine = read_text(text, overlap="first-match")
    # 'True' loses to every earlier edge it overlaps with a different outcome.
    assert [str(e.formula) for e in machine.edges] == ["!a", "!b", "a & b", "a & b & !(a & b)"]
    for label in [set(), {"a"}, {"b"}, {"a", "b"}]:
        expected = (0, 0.0) if label != {"a", "b"} else (1, 1.0)
        assert machine.step(0, label) == expected


def test_first_match_agrees_with_the_file_order_on_every_label():
    text = """0
[3]
(0,1,'a|c',1)
(0,2,'b&!c',2)
(0,3,'c&d',3)
(0,0,'True',0)
(1,3,'d',5)
(1,1,'True',0)
(2,3,'True',1)
"""
    machine = read_text(text, overlap="first-match")
    edges = [(0, 1, "a|c", 1), (0, 2, "b&!c", 2), (0, 3, "c&d", 3), (0, 0, "True", 0)]
    edges += [(1, 3, "d", 5), (1, 1, "True", 0), (2, 3, "True", 1)]
    for state in (0, 1, 2):
        for bits in itertools.product([False, True], repeat=4):
            label = {p for p, bit in zip("abcd", bits, strict=True) if bit}
            first = next(e for e in edges if e[0] == state and evaluate(parse(e[2]), label))
            assert machine.step(state, label) == (first[1], float(first[3]))
    # The machine, written out, reads back equal in strict mode.
    assert read_text(write_text(machine)) == machine


def test_first_match_errors_name_the_line():
    big = " & ".join(f"(a{i} | b{i})" for i in range(14))
    text = f"0\n[1, 2]\n(0,1,'c',1)\n(0,2,'{big}',0)\n"
    with pytest.raises(RewardMachineFormatError, match="needs more than MAX_DNF_TERMS") as caught:
        read_text(text, source="t.txt", overlap="first-match")
    assert caught.value.line == 4
