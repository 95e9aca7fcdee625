"""What every environment package's Gymnasium adapter shares: the render modes and a
hashable key of a context's params, so adapters built from equal options share compiled
programs. Nothing here knows an environment."""

from __future__ import annotations

import hashlib
from typing import Any

import jax
import numpy as np

RENDER_MODES = ("ansi", "rgb_array")
RENDER_FPS = 4


def check_render_mode(render_mode: str | None) -> None:
    """Raise ValueError unless ``render_mode`` is None, ``"ansi"`` or ``"rgb_array"``."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode {render_mode!r}; allowed: None, 'ansi', 'rgb_array'")


class ParamsKey:
    """Params (and hashable ``extra`` settings), hashable by value, so adapters built from
    equal options share compiled programs."""

    def __init__(self, params: Any, *extra: Any) -> None:
        self.params, self.extra = params, extra
        digest = hashlib.sha1(repr(extra).encode())
        for leaf in jax.tree.leaves(params):
            array = np.asarray(leaf)
            digest.update(f"{array.dtype}{array.shape}".encode())
            digest.update(array.tobytes())
        self.digest = digest.digest()

    def __hash__(self) -> int:
        return hash(self.digest)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ParamsKey) and other.digest == self.digest
