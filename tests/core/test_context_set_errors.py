"""Reading a context-set file: every class of bad file raises ContextSetError whose message
names the file, the field (a JSON path) and the bad value or what is allowed; a missing
file is an OSError naming it."""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from rmgeco.core import context_file
from rmgeco.core import context_sets as contexts_module
from rmgeco.core.context_file import KEYS, MAX_DEPTH, ContextSetError
from rmgeco.core.context_sets import context_set_from_json, load_context_set
from rmgeco.core.registry import get_context_space


@functools.cache
def _valid(space: str, setting: str) -> str:
    return get_context_space(space, setting).sample(setting, 1, 1, seed=0).to_json()


def _tree(space: str = "fixed-entities", setting: str = "pd") -> dict[str, Any]:
    return json.loads(_valid(space, setting))


def _message(text: str, name: str = "sets/x.json") -> str:
    with pytest.raises(ContextSetError) as info:
        context_set_from_json(text, name=name)
    message = str(info.value)
    assert message.startswith(f"{name}: "), message
    assert "\n" not in message  # one line for the CLI
    return message


def _changed(change: Callable[[dict[str, Any]], Any], **where: str) -> str:
    data = _tree(**where)
    change(data)
    return json.dumps(data)


def test_valid_sets_load_and_round_trip() -> None:
    for space, setting in [("fixed-entities", "pd"), ("obstacles", "gn"), ("tasks", "office")]:
        text = _valid(space, setting)
        assert context_set_from_json(text).to_json() == text
        assert context_set_from_json(text.encode()).to_json() == text


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("{", ["line 1 column 2: not JSON", "property name"]),
        ("", ["line 1 column 1: not JSON"]),
        ("[1, 2]", ["(top): a JSON array", "a context set is a JSON object", "format"]),
        ('"x"', ["(top): a JSON string"]),
        ("[" * 100_000, [f"nested deeper than {MAX_DEPTH} levels"]),  # a RecursionError once
        ("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), [f"deeper than {MAX_DEPTH}"]),
        ("1" * 5000, ["(file): not readable JSON", "digits"]),
        ('{"format": 1, "format": 2}', ["(top): key 'format' appears twice"]),
    ],
)
def test_text_that_is_not_a_json_object_is_refused(text: str, fragments: list[str]) -> None:
    message = _message(text)
    for fragment in fragments:
        assert fragment in message, (fragment, message)


@pytest.mark.parametrize(
    ("literal", "fragment"),
    [
        ("NaN", "env_options.max_steps: NaN is not allowed"),
        ("Infinity", "env_options.max_steps: Infinity is not allowed"),
        ("-Infinity", "env_options.max_steps: -Infinity is not allowed"),
        ("1e999", "env_options.max_steps: 1e999 is beyond float64"),
    ],
)
def test_non_finite_numbers_are_refused_at_their_place(literal: str, fragment: str) -> None:
    text = _valid("fixed-entities", "pd").replace('"max_steps": 150', f'"max_steps": {literal}')
    assert fragment in _message(text)


def test_the_strings_inf_are_the_formats_infinity() -> None:
    text = _valid("fixed-entities", "pd").replace('"max_steps": 150', '"max_steps": "inf"')
    loaded = context_set_from_json(text)
    assert loaded.env_options["max_steps"] == float("inf") and loaded.to_json() == text


def test_a_missing_key_is_named() -> None:
    # Once a bare KeyError: the CLI printed "error: setting".
    message = _message(_changed(lambda d: d.pop("setting")))
    assert "sets/x.json: setting: missing" in message and ", ".join(KEYS) in message


def test_an_unknown_key_and_a_wrong_format_are_named() -> None:
    message = _message(_changed(lambda d: d.update(colour="red")))
    assert "colour: unknown key; allowed: format, space" in message
    # A key of the file's own, unprintable or empty, is quoted: the message stays one line.
    assert "'\\n': unknown key; allowed:" in _message(_changed(lambda d: d.update({"\n": None})))
    assert "'': unknown key; allowed:" in _message(_changed(lambda d: d.update({"": 1})))
    message = _message(_changed(lambda d: d.update(format="rmgeco.contexts/0")))
    assert "format: 'rmgeco.contexts/0': not a context set; need 'rmgeco.contexts/1'" in message


@pytest.mark.parametrize(
    ("key", "value", "allowed"),
    [
        ("space", 3, "the context space's name, a non-empty string"),
        ("space", "", "the context space's name"),
        ("setting", ["pd"], "a registered task: gn, ap, pd, pdfc, office"),
        ("setting", "taxi", "a registered task"),
        ("resolution", 0, "null, a string or a positive int, as the task reads it"),
        ("resolution", True, "null, a string or a positive int"),
        ("resolution", 1.0, "null, a string or a positive int"),
        ("seed", -1, "an int >= 0"),
        ("seed", "0", "an int >= 0"),
        ("seed", False, "an int >= 0"),
        ("options", [], "an object"),
        ("env_options", "pd", "an object"),
        ("source", {"a": 1}, "an array of context descriptions"),
        ("target", None, "an array"),
    ],
)
def test_a_field_of_the_wrong_type_is_named_with_its_value(key: str, value: Any, allowed: str):
    message = _message(_changed(lambda d: d.update({key: value})))
    assert f"sets/x.json: {key}: {value!r}; allowed: {allowed}" in message, message


def test_a_description_that_is_not_an_object_is_named() -> None:
    message = _message(_changed(lambda d: d["source"].append([1])))
    assert "source[1]: [1]; allowed: an object (one context's description)" in message


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        (lambda d: d["env_options"].update(max_steps=True),
         "env_options.max_steps: True is not allowed"),
        (lambda d: d["env_options"].update(reward_table={"step": "x"}),
         "env_options.reward_table['step']: 'x' is not allowed; give a finite number"),
        (lambda d: d["env_options"].update(walls=3), "env_options: pd: unknown option(s) 'walls'"),
        (lambda d: d["source"][0].update(passenger_start_cells=[[0.5, 1]]),
         "source[0].passenger_start_cells[0]: [0.5, 1] is not a cell"),
        (lambda d: d["target"][0].update(domain_map=7),
         "target[0].domain_map: a map is a string or a list of row strings; got int 7"),
        (lambda d: d["source"][0].update(domain_map=["+---+", "|?: |", "+---+"]),
         "source[0].domain_map: map row 1, column 1: unknown cell character '?'"),
        (lambda d: d["source"][0].update(colour=1),
         "source[0]: pd context: unknown key(s) 'colour'"),
        (lambda d: d["source"][0].update(has_standby_action=True),
         "source[0]: context {'passenger_start_cells'"),
        (lambda d: d.update(resolution=10**6), "resolution: 1000000; allowed: 1 to 100 cells"),
        (lambda d: d.update(resolution="big"), "resolution: 'big'; give a sector side in cells"),
    ],
)  # fmt: skip
def test_options_and_descriptions_the_task_refuses_are_named(change, fragment: str) -> None:
    message = _message(_changed(change))
    assert fragment in message, message


def test_office_sets_are_checked_too() -> None:
    where = {"space": "tasks", "setting": "office"}
    message = _message(_changed(lambda d: d["source"][0].update(task=["t1"]), **where))
    assert "source[0].task: " not in message and "unknown Office task ['t1']" in message
    message = _message(_changed(lambda d: d["env_options"].update(max_steps=0.5), **where))
    assert "env_options.max_steps: 0.5; give a positive number of steps" in message
    message = _message(_changed(lambda d: d.update(resolution=2), **where))
    assert "resolution: 2; allowed: 1 (office's machines have one resolution)" in message


def test_load_names_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "none.json"
    with pytest.raises(OSError, match=re.escape(str(missing))):
        load_context_set(missing)
    with pytest.raises(OSError, match=re.escape(str(tmp_path))):
        load_context_set(tmp_path)  # a folder
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\xff\xfe{")
    with pytest.raises(ContextSetError, match=re.escape(f"{bad}: (file): not UTF-8 text")):
        load_context_set(bad)
    bad.write_text(_changed(lambda d: d.pop("seed")))
    with pytest.raises(ContextSetError, match="^" + re.escape(f"{bad}: seed: missing")):
        load_context_set(bad)


def test_texts_beyond_the_size_limit_are_refused(tmp_path: Path, monkeypatch) -> None:
    text = _valid("fixed-entities", "pd")
    monkeypatch.setattr(context_file, "MAX_TEXT_CHARS", len(text) - 1)
    assert f"{len(text)} characters; allowed: at most {len(text) - 1}" in _message(text)
    path = tmp_path / "big.json"
    path.write_text(text)
    monkeypatch.setattr(contexts_module, "MAX_TEXT_CHARS", 10)
    with pytest.raises(ContextSetError, match=re.escape(f"{path}: (file): ") + ".* at most 10 "):
        load_context_set(path)


def test_the_error_is_a_value_error_and_from_json_refuses_non_text() -> None:
    assert issubclass(ContextSetError, ValueError)
    assert "(text): a int; give the JSON text" in _message(3)  # type: ignore[arg-type]


def test_a_file_written_with_the_old_resolution_key_loads_as_the_same_set() -> None:
    text = _valid("fixed-entities", "pd")
    data = json.loads(text)
    data["sector_size"] = data.pop("resolution")
    old = context_set_from_json(json.dumps(data))
    assert old.resolution == data["sector_size"] and old.to_json() == text


@pytest.mark.parametrize(
    ("key", "value"), [("setting", "ap"), ("space", "no-such-space"), ("seed", 7)]
)
def test_a_saved_file_edited_by_hand_is_refused(tmp_path: Path, key: str, value: Any) -> None:
    path = tmp_path / "x.json"
    get_context_space("fixed-entities", "pd").sample("pd", 1, 1, seed=0).save(path)
    assert load_context_set(path).setting == "pd"  # as written, it loads
    data = json.loads(path.read_text())
    data[key] = value
    path.write_text(json.dumps(data))
    with pytest.raises(ContextSetError, match=f"^{re.escape(str(path))}: checksum: '[0-9a-f]{{16}}' "
                                              "does not match the file: a field was changed"):  # fmt: skip
        load_context_set(path)
    del data["checksum"]  # the user keeps the edit
    path.write_text(json.dumps(data))
    assert getattr(load_context_set(path), key) == value
