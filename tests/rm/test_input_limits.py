"""Inputs the readers refuse at the door: non-finite rewards, wrong JSON types and ranges,
deep nesting, DNF blow-ups, huge state ids, bytes that are not UTF-8; each with the
documented error class and a message naming the file, the place and what is allowed."""

import json
import time
from pathlib import Path
from typing import Any

import pytest

from rmgeco.rm.formula import MAX_DNF_TERMS, MAX_FORMULA_DEPTH, FormulaError, parse, to_dnf
from rmgeco.rm.io import (
    MAX_FILE_CHARS,
    MAX_STATES,
    RewardMachineFormatError,
    from_json,
    load,
    read_json,
    read_text,
)
from rmgeco.rm.machine import MAX_EDGES_PER_STATE, RewardMachine, RewardMachineError

EDGE = {"source": 0, "target": 1, "formula": "a", "reward": 1}
GOOD: dict[str, Any] = {"initial": 0, "terminals": [1], "edges": [EDGE]}


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------- rewards


@pytest.mark.parametrize("reward", ["1e999", "-1e999", "ConstantRewardFunction(1e400)"])
def test_text_refuses_non_finite_rewards(tmp_path: Path, reward: str):
    path = _write(tmp_path, "task.txt", f"0\n[1]\n(0,1,'a',{reward})\n")
    with pytest.raises(RewardMachineFormatError, match="is not a finite number") as caught:
        load(path)
    assert str(caught.value).startswith(f"{path}, line 3, column ")
    assert "e999" in str(caught.value) or "e400" in str(caught.value)


@pytest.mark.parametrize("reward", ["1e999", "-1e999", "NaN", "Infinity", "1" + "0" * 400])
def test_json_refuses_non_finite_rewards(tmp_path: Path, reward: str):
    text = json.dumps(GOOD).replace('"reward": 1', f'"reward": {reward}')
    path = _write(tmp_path, "task.json", text)
    with pytest.raises(
        RewardMachineFormatError, match=r"edges\[0\]\.reward: expected a finite number"
    ) as caught:
        load(path)
    assert str(caught.value).startswith(f"{path}: ")


def test_non_constant_reward_functions_are_refused():
    # The reward_machines MuJoCo tasks' reward: it depends on the env's state.
    text = "0   # initial state\n[]  # terminal state\n(0,0,'!c',RewardControl())\n"
    with pytest.raises(RewardMachineFormatError) as caught:
        read_text(text, source="t1.txt")
    assert str(caught.value) == (
        "t1.txt, line 3, column 11: expected the reward (a number or "
        "ConstantRewardFunction(number)), found 'RewardControl'; only constant rewards are supported"
    )


# ---------------------------------------------------------------- JSON types and ranges


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"propositions": "ab"}, "propositions: expected a list, found a string 'ab'"),
        ({"propositions": 5}, "propositions: expected a list, found a number 5"),
        ({"propositions": ["a", 1]}, r"propositions\[1\]: expected a string, found 1"),
        ({"state_names": "uv"}, "state_names: expected a list, found a string 'uv'"),
        ({"state_names": ["u", None]}, r"state_names\[1\]: expected a string, found None"),
        ({"num_states": 2.0}, "num_states: expected an integer from 1 to MAX_STATES = 10000"),
        ({"num_states": True}, "num_states: expected an integer"),
        ({"num_states": 0}, "num_states: expected an integer from 1 to"),
        ({"num_states": 10**8}, "num_states: .* found 100000000"),
        ({"initial": 0.0}, "initial: expected an integer, found 0.0"),
        ({"initial": False}, "initial: expected an integer, found False"),
        ({"initial": -1}, "initial: -1 is not a state id; state ids are 0 to MAX_STATES - 1"),
        ({"terminals": [10**8]}, r"terminals\[0\]: 100000000 is not a state id"),
        ({"terminals": {"1": 1}}, "terminals: expected a list, found an object"),
        ({"edges": {}}, "edges: expected a list, found an object"),
        ({"edges": [{**EDGE, "target": 10**8}]}, r"edges\[0\]\.target: 100000000 is not a state"),
        ({"edges": [{**EDGE, "source": 1.5}]}, r"edges\[0\]\.source: expected an integer"),
        ({"edges": [{**EDGE, "formula": ["a"]}]}, r"edges\[0\]\.formula: expected a string"),
        ({"edges": [{**EDGE, "reward": True}]}, r"edges\[0\]\.reward: expected a finite number"),
        ({"edges": [{**EDGE, "extra": 1}]}, r"edges\[0\]: .*unknown \['extra'\]"),
        ({"edges": [{"source": 0, "target": 1}]}, r"missing \['formula', 'reward'\]"),
        ({"no_match": 3}, "no_match: 3 is not a valid NoMatch; allowed: 'error', 'self_loop'"),
        ({"no_match": ["error"]}, "no_match: \\['error'\\] is not a valid NoMatch"),
        ({"state_formulas": "a"}, "state_formulas: expected a list, found a string"),
        ({"state_formulas": [1, None]}, r"state_formulas\[0\]: expected a string or null"),
        ({"state_formulas": ["a |", None]}, r"state_formulas\[0\]: formula ends where"),
        ({"version": True}, "version True; expected 'rmgeco.reward_machine' version 1"),
        ({"version": 1.0}, "version 1.0; expected"),
        ({"format": 1}, "format 1 version 1; expected"),
    ],
)
def test_json_fields_are_checked_for_type_and_range(change: dict[str, Any], message: str):
    with pytest.raises(RewardMachineFormatError, match=message):
        from_json({**GOOD, **change}, source="task.json")


def test_json_errors_name_the_file(tmp_path: Path):
    path = _write(tmp_path, "task.json", json.dumps({**GOOD, "propositions": "ab"}))
    with pytest.raises(RewardMachineFormatError) as caught:
        load(path)
    assert str(caught.value) == f"{path}: propositions: expected a list, found a string 'ab'"
    assert caught.value.source == str(path)


def test_text_meta_line_fields_are_checked():
    with pytest.raises(RewardMachineFormatError) as caught:
        read_text('0\n# rmgeco: {"propositions": "ab"}\n[1]\n', source="task.txt")
    assert (
        str(caught.value) == "task.txt, line 2: propositions: expected a list, found a string 'ab'"
    )
    with pytest.raises(RewardMachineFormatError, match="line 1: num_states: expected an integer"):
        read_text('# rmgeco: {"num_states": 100000000}\n0\n[1]\n')
    with pytest.raises(RewardMachineFormatError, match="line 1: bad JSON after '# rmgeco:'"):
        read_text("# rmgeco: {" + '"a": [' * 100_000 + "\n0\n[1]\n")


# ---------------------------------------------------------------- JSON syntax and nesting


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[" * 100_000 + "]" * 100_000, "bad JSON: nested too deeply"),
        ('{"initial": ' + "9" * 5000 + "}", "bad JSON: Exceeds the limit"),
        ('{"initial": 0,\n "terminals": [1], "edges": [}', "line 2, column 30: bad JSON"),
        ("", "line 1, column 1: bad JSON: Expecting value"),
        ("\ufeff{}", "bad JSON: Unexpected UTF-8 BOM"),
    ],
)
def test_json_syntax_errors_and_deep_nesting(tmp_path: Path, text: str, message: str):
    path = _write(tmp_path, "task.json", text)
    with pytest.raises(RewardMachineFormatError, match=message) as caught:
        load(path)
    assert str(caught.value).startswith(str(path))
    with pytest.raises(RewardMachineFormatError, match=message):
        read_json(text, source="task.json")


def test_deeply_nested_values_are_shown_short():
    deep: Any = 0
    for _ in range(10_000):
        deep = [deep]
    with pytest.raises(
        RewardMachineFormatError, match=r"initial: expected an integer, found \[\["
    ) as caught:
        from_json({**GOOD, "initial": deep})
    assert len(str(caught.value)) < 100


@pytest.mark.parametrize("suffix", [".txt", ".json"])
def test_bytes_that_are_not_utf8(tmp_path: Path, suffix: str):
    path = tmp_path / f"task{suffix}"
    path.write_bytes(b"0\n[1]\n(0,1,'\xff',1)\n")
    with pytest.raises(RewardMachineFormatError, match="not UTF-8 text") as caught:
        load(path)
    assert str(caught.value).startswith(f"{path}: ")


# ---------------------------------------------------------------- formulas: depth and DNF size


def test_formula_depth_is_limited_before_recursing():
    deep = MAX_FORMULA_DEPTH
    assert parse("(" * deep + "a" + ")" * deep) == parse("a")
    assert parse("!" * deep + "a") == parse("!" * deep + "a")
    for text in ["(" * (deep + 1) + "a" + ")" * (deep + 1), "!" * 5000 + "a", "(!" * 400 + "a"]:
        with pytest.raises(FormulaError, match="nest deeper than MAX_FORMULA_DEPTH = 50") as caught:
            parse(text)
        assert caught.value.position is not None and caught.value.position <= deep * 2
        assert len(str(caught.value)) < 300  # long formulas are shown cut


def test_deep_formula_in_a_file(tmp_path: Path):
    text = "(" * 300 + "a" + ")" * 300
    path = _write(tmp_path, "task.txt", f"0\n[1]\n(0,1,'{text}',1)\n")
    with pytest.raises(
        RewardMachineFormatError, match="nest deeper than MAX_FORMULA_DEPTH"
    ) as caught:
        load(path)
    assert str(caught.value).startswith(f"{path}, line 3, column 57: formula '((((")
    data = {**GOOD, "edges": [{**EDGE, "formula": text}]}
    with pytest.raises(RewardMachineFormatError, match=r"edges\[0\]\.formula: .*MAX_FORMULA_DEPTH"):
        read_json(json.dumps(data), source="task.json")


def test_dnf_size_is_limited():
    fourteen = parse(" & ".join(f"(a{i} | b{i})" for i in range(14)))
    start = time.perf_counter()
    with pytest.raises(FormulaError, match=f"needs more than MAX_DNF_TERMS = {MAX_DNF_TERMS}"):
        to_dnf(fourteen, MAX_DNF_TERMS)
    assert time.perf_counter() - start < 0.5
    eight = parse(" & ".join(f"(a{i} | b{i})" for i in range(8)))
    assert len(to_dnf(eight, MAX_DNF_TERMS)) == 2**8 == MAX_DNF_TERMS  # at the limit: fine
    assert len(to_dnf(parse(" & ".join(f"(a{i} | b{i})" for i in range(10))))) == 2**10  # no limit


def test_determinism_check_refuses_huge_dnfs_quickly():
    formula = " & ".join(f"(a{i} | b{i})" for i in range(14))
    text = f"0\n[1, 2]\n(0,1,'{formula}',1)\n(0,2,'c',0)\n"
    start = time.perf_counter()
    with pytest.raises(RewardMachineFormatError, match="needs more than MAX_DNF_TERMS") as caught:
        read_text(text, source="task.txt")
    assert time.perf_counter() - start < 0.5
    assert str(caught.value).startswith("task.txt: edge (0, 1, '(a0 | b0) & ")
    with pytest.raises(RewardMachineError, match="needs more than MAX_DNF_TERMS"):
        RewardMachine.build([(0, 1, formula, 1), (0, 2, "c", 0)], terminals=[1, 2])
    # One outcome out of the state: nothing to check, so the formula is fine.
    assert RewardMachine.build([(0, 1, formula, 1), (0, 1, "c", 1)], terminals=[1])


# ---------------------------------------------------------------- states


def test_text_state_ids_are_capped(tmp_path: Path):
    assert MAX_STATES == 10_000
    path = _write(tmp_path, "task.txt", "0\n[1]\n(0,100000000,'a',1)\n")
    with pytest.raises(RewardMachineFormatError) as caught:
        load(path)
    assert str(caught.value) == (
        f"{path}, line 3, column 4: state 100000000: state ids are 0 to MAX_STATES - 1 = 9999"
    )
    for text in ["10000\n[1]\n", "0\n[1]\n(0," + "9" * 5000 + ",'a',1)\n", "0\n[0010000]\n"]:
        with pytest.raises(RewardMachineFormatError, match="state ids are 0 to MAX_STATES - 1"):
            read_text(text)
    leading_zeros = "0\n[1]\n(0," + "0" * 5000 + "1,'a',1)\n"  # longer than int() reads
    assert read_text(leading_zeros) == read_text("0\n[1]\n(0,1,'a',1)\n")
    with pytest.warns(UserWarning, match="cannot be reached"):  # states 1..9998
        machine = read_text("0\n[9999]\n(0,9999,'a',1)\n(0,0,'!a',0)\n")
    assert machine.num_states == MAX_STATES


@pytest.mark.parametrize(
    "text", ["0\n[1]\n(٣,1,'a',1)\n", "0\n[1]\n(0,1,'a',١)\n", "0\u00a0\n[1]\n"]
)
def test_text_is_ascii(text: str):
    with pytest.raises(RewardMachineFormatError, match="unexpected character"):
        read_text(text)


# ---------------------------------------------------------------- issue 25: repeats, sizes


def test_a_terminal_state_listed_twice_is_refused_in_both_formats() -> None:
    with pytest.raises(
        RewardMachineFormatError, match="terminal state 1 is listed twice"
    ) as caught:
        read_text("0\n[1, 1]\n(0, 1, 'a', 1)\n", source="task.txt")
    assert (caught.value.line, caught.value.column) == (2, 5)
    data = {**GOOD, "terminals": [1, 1]}
    with pytest.raises(RewardMachineFormatError, match=r"^task.json: terminals: \[1\] listed more"):
        read_json(json.dumps(data), source="task.json")


def test_a_file_past_the_size_cap_is_refused_before_parsing(tmp_path) -> None:
    edges = "(0, 0, '!a', 0)\n" * (MAX_FILE_CHARS // 16 + 1)
    start = time.perf_counter()
    with pytest.raises(
        RewardMachineFormatError, match=f"at most MAX_FILE_CHARS = {MAX_FILE_CHARS:,}"
    ):
        read_text("0\n[1]\n(0, 1, 'a', 1)\n" + edges, source="task.txt")
    with pytest.raises(RewardMachineFormatError, match=r"^task\.json: 1,000,0"):
        read_json(" " * MAX_FILE_CHARS + "{}", source="task.json")
    path = tmp_path / "huge.txt"
    path.write_text("0\n[1]\n" + " " * (4 * MAX_FILE_CHARS))
    with pytest.raises(RewardMachineFormatError, match=f"^{path}: 4,000,00"):
        load(path)
    assert time.perf_counter() - start < 1.0


def test_edges_out_of_one_state_are_capped_and_repeats_are_checked_quickly() -> None:
    many = [(0, 0, "!a", 0.0)] * (MAX_EDGES_PER_STATE + 1) + [(0, 1, "a", 1.0)]
    with pytest.raises(RewardMachineError, match=f"{MAX_EDGES_PER_STATE + 2} edges leave state 0"):
        RewardMachine.build(many, terminals=[1])
    # At the cap, edges of one outcome are compared as one set of terms, not pair by pair.
    start = time.perf_counter()
    RewardMachine.build(many[2:], terminals=[1])
    assert time.perf_counter() - start < 1.0
