"""Reading a context-set file with every field checked
(:func:`rmgeco.core.context_sets.context_set_from_json`).

The JSON tree is read with its numbers (no NaN, no Infinity, none beyond float64), repeated
keys and depth checked, then the top-level fields by type; errors are
:class:`ContextSetError`, naming the file, the field as a JSON path (``source[2].domain_map``)
and what is allowed.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import reprlib
from typing import Any

FORMAT = "rmgeco.contexts/1"
KEYS = ("format", "space", "setting", "resolution", "seed", "options", "env_options", "source",
        "target")  # fmt: skip
"""The keys of a context-set file, each required."""
CHECKSUM = "checksum"
"""The optional key of a saved set's digest of its other fields: a file edited by hand (its
setting, its space, a context) no longer matches it. Hand-written files have none."""
OLD_KEYS = {"sector_size": "resolution"}
"""Keys files written before 2026-12-21 used, read as their new names."""
MAX_DEPTH = 32
"""Deepest nesting of arrays and objects a context-set file may have (a saved set has ~6)."""
MAX_TEXT_CHARS = 64 * 2**20
"""Longest context-set text read, in characters (1000 saved contexts are about 1 MB)."""


class ContextSetError(ValueError):
    """A context-set file or text that does not load; the message names the file, the field
    (a JSON path such as ``source[2].domain_map``) and what is allowed."""


def file_error(name: str, field: str, problem: str) -> ContextSetError:
    """The error at ``field``, on one line: a key the file gave that is empty, padded or holds
    a line break or another unprintable character is shown quoted (``'\\n'``)."""
    plain = field.isprintable() and field.strip() == field != ""
    return ContextSetError(f"{name}: {field if plain else repr(field)}: {problem}")


_LABEL = re.compile(r"([A-Za-z_]\w*)((?:\[[^\]]*\])*): ")


def located(name: str, field: str, given: dict[str, Any], error: ValueError) -> ContextSetError:
    """A task's error under its JSON path: ``env_options.max_steps: ...`` when the message
    starts with a key of the object (as the env's option checks do), else ``field: ...``."""
    problem = str(error)
    match = _LABEL.match(problem)
    if match and match.group(1) in given:
        return file_error(
            name, field + "." + match.group(1) + match.group(2), problem[match.end() :]
        )
    return file_error(name, field, problem)


class _Refused:
    """A JSON value the format refuses (NaN, Infinity, a float beyond float64, an object
    with a repeated key), kept in the tree so that the walk can name its place."""

    def __init__(self, problem: str) -> None:
        self.problem = problem


def _finite(text: str) -> float | _Refused:
    value = float(text)
    return value if math.isfinite(value) else _Refused(f"{text} is beyond float64")


def _constant(text: str) -> _Refused:
    return _Refused(f'{text} is not allowed (write "inf" or "-inf" for infinities)')


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any] | _Refused:
    seen: set[str] = set()
    for key, _ in pairs:  # json.loads would keep the last value silently
        if key in seen:
            return _Refused(f"key {key!r} appears twice; give each key once")
        seen.add(key)
    return dict(pairs)


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    if key.isidentifier():
        return f"{path}.{key}" if path else key
    return f"{path}[{json.dumps(key)}]"


def read_tree(text: str | bytes, name: str) -> dict[str, Any]:
    """The JSON tree of a context-set text, its depth, numbers and keys checked."""
    if isinstance(text, bytes | bytearray):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as error:
            raise file_error(name, "(file)", f"not UTF-8 text ({error})") from None
    if not isinstance(text, str):
        raise file_error(name, "(text)", f"a {type(text).__name__}; give the JSON text (a str)")
    if len(text) > MAX_TEXT_CHARS:
        raise file_error(
            name, "(file)", f"{len(text)} characters; allowed: at most {MAX_TEXT_CHARS}"
        )
    try:
        data = json.loads(
            text, parse_constant=_constant, parse_float=_finite, object_pairs_hook=_object
        )
    except json.JSONDecodeError as error:
        raise file_error(name, f"line {error.lineno} column {error.colno}",
                     f"not JSON: {error.msg}") from None  # fmt: skip
    except RecursionError:
        raise file_error(name, "(file)", f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as error:  # e.g. an integer of more digits than Python converts
        raise file_error(name, "(file)", f"not readable JSON: {error}") from None
    stack: list[tuple[Any, str, int]] = [(data, "", 1)]
    while stack:
        value, path, depth = stack.pop()
        if isinstance(value, _Refused):
            raise file_error(name, path or "(top)", value.problem)
        if isinstance(value, dict | list):
            if depth > MAX_DEPTH:
                raise file_error(name, path, f"nested deeper than {MAX_DEPTH} levels")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack += [(v, _join(path, k), depth + 1) for k, v in reversed(list(items))]
    if not isinstance(data, dict):
        raise file_error(name, "(top)", f"a JSON {_kind(data)}; a context set is a JSON object "
                     f"with the keys {', '.join(KEYS)}")  # fmt: skip
    return data


def _kind(value: Any) -> str:
    kinds = {dict: "object", list: "array", str: "string", bool: "boolean", type(None): "null"}
    return kinds.get(type(value), "number")


def content_checksum(tree: dict[str, Any]) -> str:
    """The digest of a JSON tree as read back (keys sorted, so order-free): 16 hex digits."""
    canonical = json.dumps(tree, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:16]


def _check_checksum(data: dict[str, Any], name: str) -> None:
    recorded = data[CHECKSUM]
    if recorded != content_checksum({k: v for k, v in data.items() if k != CHECKSUM}):
        raise file_error(name, CHECKSUM, f"{reprlib.repr(recorded)} does not match the file: a "
                         "field was changed after rmgeco wrote it (its setting, its space, a "
                         "context); draw the set again (rmgeco contexts sample), or delete the "
                         f"{CHECKSUM!r} key to keep the edit")  # fmt: skip


def resolution_of(data: dict[str, Any]) -> Any:
    """The file's RM resolution, under its new key or the one older files used."""
    return data["resolution"] if "resolution" in data else data["sector_size"]


def check_fields(data: dict[str, Any], name: str, tasks: list[str]) -> None:
    """Each top-level field present and of its type (the task checks the options,
    descriptions and resolution); ``tasks``: the registered task names."""
    if data.get("format") != FORMAT:
        raise file_error(
            name, "format", f"{data.get('format')!r}: not a context set; need {FORMAT!r}"
        )
    if CHECKSUM in data:
        _check_checksum(data, name)
    data = {OLD_KEYS.get(k, k): v for k, v in data.items() if k != CHECKSUM}
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise file_error(name, unknown[0], f"unknown key; allowed: {', '.join(KEYS)}")
    for key in KEYS:
        if key not in data:
            raise file_error(name, key, f"missing; a context set has the keys {', '.join(KEYS)}")
    checks: dict[str, tuple[bool, str]] = {
        "space": (isinstance(data["space"], str) and bool(data["space"]),
                  "the context space's name, a non-empty string"),
        "setting": (data["setting"] in tasks if isinstance(data["setting"], str) else False,
                    f"a registered task: {', '.join(tasks)}"),
        "resolution": (data["resolution"] is None or isinstance(data["resolution"], str)
                       or _count(data["resolution"], 1),
                       "null, a string or a positive int, as the task reads it"),
        "seed": (_count(data["seed"], 0), "an int >= 0"),
        "options": (isinstance(data["options"], dict), "an object of the sampling options"),
        "env_options": (isinstance(data["env_options"], dict), "an object of the task's options"),
        "source": (isinstance(data["source"], list), "an array of context descriptions"),
        "target": (isinstance(data["target"], list), "an array of context descriptions"),
    }  # fmt: skip
    for key, (ok, allowed) in checks.items():
        if not ok:
            raise file_error(name, key, f"{reprlib.repr(data[key])}; allowed: {allowed}")
    for which in ("source", "target"):
        for i, description in enumerate(data[which]):
            if not isinstance(description, dict):
                raise file_error(name, f"{which}[{i}]", f"{reprlib.repr(description)}; allowed: an "
                             "object (one context's description)")  # fmt: skip


def _count(value: Any, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low
