"""Drawing distinct contexts: a seeded stream of candidate descriptions, de-duplicated.

Any context space uses it: a :class:`Candidates` says how to draw one description and how
to check it; :func:`draw_distinct` draws until enough distinct valid ones are found.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

Description = dict[str, Any]


@dataclass(frozen=True)
class Candidates:
    """What a space draws from: ``draw(rng)`` gives one candidate description (None: a dead
    end, drawn again), ``valid`` checks it (once per distinct candidate), ``count`` is how
    many distinct valid contexts exist (None: unknown), ``what`` names them in errors."""

    draw: Callable[[np.random.Generator], Description | None]
    valid: Callable[[Description], bool]
    count: int | None
    what: str


def _at_least(value: object, low: int) -> bool:
    """An int (Python or NumPy; bool is not one) of at least ``low``."""
    return (
        isinstance(value, int | np.integer) and not isinstance(value, bool) and bool(value >= low)
    )


def check_request(num_source: object, num_target: object, seed: object) -> None:
    """ValueError unless ``num_source`` >= 1, ``num_target`` >= 0 and ``seed`` >= 0 are ints."""
    if not (_at_least(num_source, 1) and _at_least(num_target, 0)):
        raise ValueError(
            f"num_source={num_source!r}, num_target={num_target!r}: need ints >= 1, >= 0"
        )
    if not _at_least(seed, 0):
        raise ValueError(f"seed: {seed!r}; give an int >= 0")


def max_draws(value: object, needed: int) -> int:
    """The ``max_draws`` option: an int >= 1, or None for ``max(1000, 100 * needed)``."""
    if value is None:
        return max(1000, 100 * needed)
    if not isinstance(value, int | np.integer) or not _at_least(value, 1):
        raise ValueError(f"max_draws: {value!r}; give an int >= 1 (or leave it out)")
    return int(value)


def draw_distinct(
    rng: np.random.Generator, candidates: Candidates, needed: int, max_draws: int, space: str
) -> list[Description]:
    """The first ``needed`` distinct valid candidates of a seeded stream of draws.

    As the original (an oversample, de-duplicated), but the stream goes on until enough are
    found, within ``max_draws``; each draw uses the same random calls whatever ``needed`` is,
    so a smaller request gets a prefix of a larger one. Raises ValueError, with the count of
    what exists, when more are requested than exist or the draws run out.
    """
    if candidates.count is not None and needed > candidates.count:
        raise ValueError(
            f"{space}: {needed} distinct contexts requested, but only {candidates.count} "
            f"exist ({candidates.what})"
        )
    found: dict[str, Description] = {}
    rejected: set[str] = set()
    for _ in range(max_draws):
        candidate = candidates.draw(rng)
        if candidate is None:
            continue
        key = json.dumps(candidate, sort_keys=True)
        if key in found or key in rejected:
            continue
        if not candidates.valid(candidate):
            rejected.add(key)
            continue
        found[key] = candidate
        if len(found) == needed:
            return list(found.values())
    exist = candidates.count if candidates.count is not None else "an unknown number of"
    raise ValueError(
        f"{space}: found only {len(found)} distinct valid contexts in {max_draws} draws, "
        f"{needed} requested; {exist} exist ({candidates.what}); ask for fewer or raise max_draws"
    )
