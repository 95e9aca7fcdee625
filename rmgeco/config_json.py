"""Configuration dataclasses read back from the JSON they were written as
(``dataclasses.asdict`` then ``json``): the one place that turns JSON lists back into the
tuples the frozen, hashable configs hold."""

from __future__ import annotations

import dataclasses
from typing import Any


def config_fields(klass: type, data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``data`` as keyword arguments of dataclass ``klass``: a JSON list goes back to a tuple
    where the field's default is a tuple; a ValueError names unknown keys (with ``prefix``,
    e.g. ``"algo."``, before each)."""
    known = {f.name for f in dataclasses.fields(klass)}
    unknown = sorted(set(data) - known)
    if unknown:
        names = ", ".join(prefix + name for name in unknown)
        raise ValueError(f"unknown config field(s) {names} for {klass.__name__}")
    # A tuple default is a class attribute of the dataclass.
    return {
        name: tuple(value)
        if isinstance(value, list) and isinstance(getattr(klass, name, None), tuple)
        else value
        for name, value in data.items()
    }
