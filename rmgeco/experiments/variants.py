"""A study's variants by name: the modifications, and for GECO its readout and its GNN.

A variant name is ``MODS[@READOUT][,KEY=VALUE]...``:

- ``MODS``: modifications joined by ``+`` (:mod:`rmgeco.training.mods`), or ``plain``;
- ``READOUT``: ``current``, ``mean`` or ``both`` (which RM-state embedding GECO appends);
- ``KEY=VALUE``: the GNN of this variant, where it differs from the study's: ``layer``
  (``gat``, ``gatv2``, ``gine``), ``depth``, ``hidden``, ``heads`` (positive integers),
  ``features`` (the graph's columns), ``skip`` (``none``, ``residual``) and ``encoder`` (a
  pretrained encoder: a shipped one's name or a file, ``rmgeco encoder pretrain``).

``AS+RS+GECO@mean`` is fig8's mean readout, ``AS+RS+GECO,depth=6,layer=gine`` a six-layer GINE.
Names are canonical (modifications in their order, options in the order above), so two
spellings of one variant are one variant. Readout and options need GECO or GECOUPT.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, get_args

from rmgeco.training.mods import mod_fields, parse_mods
from rmgeco.training.train_config import GNNLayer, GNNSkip, GraphFeatures, Readout

READOUTS: tuple[str, ...] = get_args(Readout)
LAYERS: tuple[str, ...] = get_args(GNNLayer)
FEATURES: tuple[str, ...] = get_args(GraphFeatures)
SKIPS: tuple[str, ...] = get_args(GNNSkip)
OPTION_FIELDS = {"layer": "gnn_layer", "depth": "gnn_depth", "hidden": "gnn_hidden",
                 "heads": "gnn_heads", "features": "gnn_features", "skip": "gnn_skip",
                 "encoder": "gnn_encoder"}  # fmt: skip
"""Option key -> the TrainConfig field it sets."""
CHOICES = {"layer": LAYERS, "features": FEATURES, "skip": SKIPS}
"""The options that take a name, and the names allowed; ``encoder`` takes a name or a path,
the others a positive int."""


@dataclass(frozen=True)
class Variant:
    """One variant, parsed (:func:`parse_variant`); ``name`` gives it back canonical."""

    mods: tuple[str, ...]
    readout: str | None = None
    layer: str | None = None
    depth: int | None = None
    hidden: int | None = None
    heads: int | None = None
    features: str | None = None
    skip: str | None = None
    encoder: str | None = None

    @property
    def options(self) -> dict[str, Any]:
        """The GNN options given, by key, in canonical order."""
        return {k: getattr(self, k) for k in OPTION_FIELDS if getattr(self, k) is not None}

    @property
    def name(self) -> str:
        text = "+".join(self.mods) or "plain"
        if self.readout is not None:
            text += f"@{self.readout}"
        return text + "".join(f",{k}={v}" for k, v in self.options.items())

    @property
    def uses_gnn(self) -> bool:
        return "GECO" in self.mods or "GECOUPT" in self.mods

    @property
    def is_default_gnn(self) -> bool:
        """GECO with the study's GNN and the current-state readout (the paper's)."""
        return self.uses_gnn and self.readout in (None, "current") and not self.options

    @property
    def baseline(self) -> Variant:
        """The variant without GECO (or GECOUPT): what GECO is compared against."""
        return Variant(tuple(m for m in self.mods if m not in ("GECO", "GECOUPT")))

    def train_fields(self) -> dict[str, Any]:
        """The TrainConfig fields this variant sets (readout and options only where given)."""
        fields = mod_fields(self.mods)
        if self.readout is not None:
            fields["gnn_readout"] = self.readout
        fields |= {OPTION_FIELDS[k]: v for k, v in self.options.items()}
        return fields


def parse_variant(text: str) -> Variant:
    """The variant a name means; ValueError naming the bad part and what is allowed."""
    head, *options = text.split(",")
    mods, at, readout = head.partition("@")
    try:
        variant = Variant(parse_mods(mods))
    except ValueError as error:
        raise ValueError(f"variant {text!r}: {error}") from None
    if at:
        if readout not in READOUTS:
            raise ValueError(f"variant {text!r}: readout {readout!r}; allowed: "
                             f"{', '.join(READOUTS)}")  # fmt: skip
        variant = dataclasses.replace(variant, readout=readout)
    for option in options:
        key, eq, value = option.partition("=")
        key = key.strip()
        if key not in OPTION_FIELDS or not eq:
            raise ValueError(f"variant {text!r}: option {option!r}; allowed: "
                             f"{', '.join(f'{k}=...' for k in OPTION_FIELDS)}")  # fmt: skip
        if getattr(variant, key) is not None:
            raise ValueError(f"variant {text!r}: {key} given twice")
        given: dict[str, Any] = {key: _option_value(text, key, value.strip())}
        variant = dataclasses.replace(variant, **given)
    if (variant.readout is not None or variant.options) and not variant.uses_gnn:
        raise ValueError(f"variant {text!r}: a readout or GNN option needs GECO or GECOUPT")
    return variant


def _option_value(text: str, key: str, value: str) -> str | int:
    if key == "encoder":
        if not value or any(c in value for c in "@+=") or value != value.strip():
            raise ValueError(f"variant {text!r}: encoder={value!r}; allowed: a shipped "
                             "encoder's name or a file path without '@', '+', '=' or ','")  # fmt: skip
        return value
    if key in CHOICES:
        if value not in CHOICES[key]:
            raise ValueError(f"variant {text!r}: {key} {value!r}; allowed: "
                             f"{', '.join(CHOICES[key])}")  # fmt: skip
        return value
    if not (value.isascii() and value.isdigit()) or int(value) < 1:
        raise ValueError(f"variant {text!r}: {key}={value!r}; allowed: a positive integer")
    return int(value)


def canonical(text: str) -> str:
    """A variant name in canonical form (``"rs+as"`` -> ``"AS+RS"``)."""
    return parse_variant(text).name


def baseline_name(text: str) -> str:
    """The name of the variant without GECO (``"AS+RS+GECO@mean"`` -> ``"AS+RS"``)."""
    return parse_variant(text).baseline.name
