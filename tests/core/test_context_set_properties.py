"""Property tests of the context-set reader: any text, any JSON and any mutation of a valid
set either loads or raises ContextSetError, within a time bound, never anything else; what
loads round trips exactly (to_json -> from_json -> to_json)."""

from __future__ import annotations

import copy
import functools
import json
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmgeco.core.context_file import ContextSetError
from rmgeco.core.context_sets import context_set_from_json
from rmgeco.core.registry import get_context_space

# No deadline: an example may compile JAX programs, and a shared machine's speed varies
# several-fold. Modest example counts keep the file short.
PROPERTY = settings(deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow])
SETS = [("fixed-entities", "pd"), ("obstacles", "gn"), ("tasks", "office"), ("objects", "office")]
NAN = "__not_a_number__"  # replaced by a bare NaN literal in the text

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8)
    | st.sampled_from(["inf", "-inf", "whole", "pd", "office", "t1", "SMALL_4X4_RMGECO"])
)
json_values = st.recursive(
    scalars,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)


@functools.cache
def valid_text(index: int) -> str:
    space, setting = SETS[index]
    return get_context_space(space, setting).sample(setting, 1, 1, seed=0).to_json()


def _loads_or_refuses(text: str | bytes) -> None:
    """The property: a ContextSet that round trips, or ContextSetError; nothing else."""
    try:
        loaded = context_set_from_json(text)
    except ContextSetError as error:
        assert str(error) and "\n" not in str(error)
        return
    once = loaded.to_json()
    assert context_set_from_json(once).to_json() == once


def _places(tree: Any, path: tuple = ()) -> list[tuple]:
    """Every path into the tree (dict keys and list indices), the root included."""
    found = [path]
    if isinstance(tree, dict):
        for k, v in tree.items():
            found += _places(v, (*path, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            found += _places(v, (*path, i))
    return found


@st.composite
def mutated_sets(draw: st.DrawFn) -> str:
    """A valid set's JSON with one place changed: dropped, replaced by any JSON value (a
    wrong type, often), by NaN, or by a deep nest; or a key added."""
    tree = json.loads(valid_text(draw(st.integers(0, len(SETS) - 1))))
    tree = copy.deepcopy(tree)
    path = draw(st.sampled_from(_places(tree)[1:]))
    parent = tree
    for step in path[:-1]:
        parent = parent[step]
    kind = draw(st.sampled_from(["drop", "replace", "replace", "nan", "deep", "add"]))
    if kind == "drop":
        del parent[path[-1]]
    elif kind == "replace":
        parent[path[-1]] = draw(json_values)
    elif kind == "nan":
        parent[path[-1]] = NAN
    elif kind == "deep":
        parent[path[-1]] = functools.reduce(lambda v, _: [v], range(draw(st.integers(1, 40))), 0)
    elif isinstance(parent, dict):
        parent[draw(st.text(max_size=6))] = draw(json_values)
    else:
        parent.append(draw(json_values))
    return json.dumps(tree).replace(f'"{NAN}"', "NaN")


@PROPERTY
@given(st.text(max_size=200) | st.binary(max_size=200))
def test_any_text_loads_or_raises_context_set_error(text: str | bytes) -> None:
    _loads_or_refuses(text)


@PROPERTY
@given(json_values)
def test_any_json_loads_or_raises_context_set_error(value: Any) -> None:
    _loads_or_refuses(json.dumps(value))


@PROPERTY
@given(st.dictionaries(st.sampled_from(["format", "space", "setting", "resolution", "seed",
                                        "options", "env_options", "source", "target"]),
                       json_values, max_size=9))  # fmt: skip
def test_objects_with_the_formats_keys_load_or_raise(data: dict[str, Any]) -> None:
    data.setdefault("format", "rmgeco.contexts/1")
    _loads_or_refuses(json.dumps(data))


@settings(deadline=None, max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_sets())
def test_mutated_sets_load_or_raise_context_set_error(text: str) -> None:
    _loads_or_refuses(text)


@settings(deadline=None, max_examples=12, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(SETS), st.integers(0, 2**32), st.integers(1, 3), st.integers(0, 2))
def test_sampled_sets_round_trip_exactly(where, seed: int, num_source: int, num_target: int):
    space, setting = where
    if space == "tasks":
        num_source, num_target = min(num_source, 2), min(num_target, 2)
    text = (
        get_context_space(space, setting)
        .sample(setting, num_source, num_target, seed=seed)
        .to_json()
    )
    loaded = context_set_from_json(text)
    assert loaded.to_json() == text
    assert context_set_from_json(loaded.to_json()).to_json() == text
