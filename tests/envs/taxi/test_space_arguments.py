"""Multi-Taxi context spaces check their arguments before drawing: counts, seed,
``max_draws``, ``observe_entities`` and the env options, each named with its value."""

from __future__ import annotations

from typing import Any

import pytest

from rmgeco.envs.taxi.spaces import get_context_space


@pytest.mark.parametrize(
    ("args", "options", "fragment"),
    [
        ((0, 1), {}, "num_source=0, num_target=1: need ints >= 1, >= 0"),
        ((2.0, 1), {}, "num_source=2.0"),
        ((2, -1), {}, "num_target=-1"),
        ((2, 1, -3), {}, "seed: -3; give an int >= 0"),
        ((2, 1, "0"), {}, "seed: '0'"),
        ((2, 1), {"max_draws": 2.5}, "max_draws: 2.5; give an int >= 1"),
        ((2, 1), {"observe_entities": "no"}, "observe_entities: 'no'; give True, False or None"),
        ((2, 1), {"max_steps": float("nan")}, "max_steps: nan is not allowed"),
        ((2, 1), {"num_passengers": "2"}, "num_passengers: '2'"),
        ((2, 1), {"domain_map": 4}, "domain_map: a map is a string or a list of row strings"),
    ],
)
@pytest.mark.parametrize("space", ["obstacles", "fixed-entities"])
def test_bad_arguments_are_named(space: str, args: tuple, options: dict[str, Any], fragment: str):
    with pytest.raises(ValueError) as info:
        get_context_space(space).sample("gn", *args, **options)
    assert fragment in str(info.value), str(info.value)
