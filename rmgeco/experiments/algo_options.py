"""A learning study's variants with algorithm settings of their own: ``MODS,FIELD=VALUE,...``.

``AS+CRM,batch_size=256`` is CRM with batches of 256 rows beside the study's other variants,
``AS+CRM,q_hidden=512x512x512`` CRM on a 3 x 512 network (the reference's Water network
variants), all scored together (one normaliser, one table). ``FIELD`` is a field of the
variant's algorithm configuration (the study's ``--algo``, or its hierarchical counterpart
for HRM), ``-`` or ``_`` alike; ``VALUE`` is read by the field's type: ``true`` / ``false``,
a number, a name, or layer widths joined by ``x`` (``()`` for none).

Names are canonical (the modifications in their order, then the options in the
configuration's field order, values written back as read), so two spellings are one variant.
"""

from __future__ import annotations

import dataclasses
from typing import Any, get_args, get_type_hints

from rmgeco.training.mods import variant_name


def split_options(variant: str) -> tuple[str, dict[str, str]]:
    """``(modifications, {field: text})`` of a variant name; ValueError for a malformed
    option or a field given twice."""
    mods, *parts = variant.split(",")
    options: dict[str, str] = {}
    for part in parts:
        key, sep, text = part.partition("=")
        field = key.strip().replace("-", "_")
        if not sep or not field or not text.strip():
            raise ValueError(f"variant {variant!r}: option {part!r} is not FIELD=VALUE")
        if field in options:
            raise ValueError(f"variant {variant!r}: {field} given twice")
        options[field] = text.strip()
    return mods, options


def _read(config: Any, field: str, text: str, variant: str) -> Any:
    current = getattr(config, field)
    try:
        if isinstance(current, bool):
            if text.lower() not in ("true", "false"):
                raise ValueError(text)
            return text.lower() == "true"
        if isinstance(current, int):
            return int(text)
        if isinstance(current, float):
            return float(text)
        if isinstance(current, tuple):
            return () if text == "()" else tuple(int(width) for width in text.split("x"))
        if isinstance(current, str):
            allowed = get_args(get_type_hints(type(config)).get(field))
            if allowed and text not in allowed:  # a Literal: one of its names
                raise ValueError(f"variant {variant!r}: {config.name} {field}={text!r}; "
                                 f"allowed: {', '.join(map(str, allowed))}")  # fmt: skip
            return text
    except ValueError as error:
        if "allowed:" in str(error):
            raise
        pass
    kind = {bool: "true or false", int: "a whole number", float: "a number",
            tuple: "layer widths joined by x, or ()", str: "a name"}  # fmt: skip
    wanted = next((words for cls, words in kind.items() if isinstance(current, cls)), None)
    if wanted is None:
        raise ValueError(f"variant {variant!r}: {config.name} {field} cannot be set per variant")
    raise ValueError(f"variant {variant!r}: {config.name} {field}={text!r}: {wanted}")


def with_options(config: Any, options: dict[str, str], variant: str) -> Any:
    """``config`` (an algorithm configuration) with ``options`` set; ValueError naming an
    unknown field (and the fields there are) or a value of the wrong kind. The
    configuration's own checks judge the values."""
    fields = [f.name for f in dataclasses.fields(config)]
    unknown = sorted(set(options) - set(fields))
    if unknown:
        raise ValueError(f"variant {variant!r}: {config.name} has no field "
                         f"{', '.join(unknown)}; its fields: {', '.join(fields)}")  # fmt: skip
    values = {field: _read(config, field, text, variant) for field, text in options.items()}
    return dataclasses.replace(config, **values)


def _write(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "x".join(map(str, value)) or "()"
    return str(value)


def canonical(variant: str, config: Any) -> str:
    """The variant's canonical name; ``config``: its algorithm with the options set."""
    mods, options = split_options(variant)
    order = [f.name for f in dataclasses.fields(config) if f.name in options]
    return variant_name(mods) + "".join(f",{f}={_write(getattr(config, f))}" for f in order)
