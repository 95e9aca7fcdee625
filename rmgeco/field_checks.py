"""Range, type and finiteness checks of configuration fields, declared once per config.

The configs call :func:`check_fields` from ``__post_init__`` with the names of their fields
by kind; a bad value raises ``ValueError`` naming the owner, the field, the value and what
is allowed (``dqn gamma=1.5: a number in [0, 1]``). ``bool`` is refused where a number is
wanted (``True`` is an ``int`` to Python, never a step count to us).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

__all__ = ["check_decay", "check_fields"]


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fail(owner: str, name: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"{owner} {name}={value!r}: {allowed}")


def check_fields(
    config: Any, owner: str, *,
    counts: Iterable[str] = (), nonnegative_counts: Iterable[str] = (),
    fractions: Iterable[str] = (), step_sizes: Iterable[str] = (), positive: Iterable[str] = (),
    finite: Iterable[str] = (), widths: Iterable[str] = (),
) -> None:  # fmt: skip
    """Check ``config``'s fields: ``counts`` ints >= 1, ``nonnegative_counts`` ints >= 0,
    ``fractions`` finite numbers in [0, 1], ``step_sizes`` in (0, 1] (a step of 0 learns
    nothing), ``positive`` finite numbers > 0, ``finite``
    finite numbers, ``widths`` non-empty tuples of ints >= 1 (layer widths)."""
    for name in counts:
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise _fail(owner, name, value, "a whole number, at least 1")
    for name in nonnegative_counts:
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise _fail(owner, name, value, "a whole number, at least 0")
    for name in fractions:
        value = getattr(config, name)
        if not _is_number(value) or not 0.0 <= value <= 1.0:  # NaN fails both comparisons
            raise _fail(owner, name, value, "a number in [0, 1]")
    for name in step_sizes:
        value = getattr(config, name)
        if not _is_number(value) or not 0.0 < value <= 1.0:
            raise _fail(owner, name, value, "a number in (0, 1]; 0 learns nothing")
    for name in positive:
        value = getattr(config, name)
        if not _is_number(value) or not math.isfinite(value) or value <= 0:
            raise _fail(owner, name, value, "a finite number above 0")
    for name in finite:
        value = getattr(config, name)
        if not _is_number(value) or not math.isfinite(value):
            raise _fail(owner, name, value, "a finite number")
    for name in widths:
        value = getattr(config, name)
        if not isinstance(value, tuple) or not all(
            isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in value
        ):
            raise _fail(owner, name, value, "a tuple of layer widths, each at least 1")


def check_decay(owner: str, start: float, end: float) -> None:
    """An exploration rate that decays, as its name says: ``end`` at most ``start`` (an
    ``epsilon_end`` above ``epsilon_start`` explores more the longer it trains)."""
    if end > start:
        raise ValueError(f"{owner} epsilon_end={end!r} above epsilon_start={start!r}: "
                         "epsilon decays from start to end; give an end at most the start")  # fmt: skip
