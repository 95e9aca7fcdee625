"""What every environment package's Gymnasium adapter shares: the render modes, the check of
a discrete action, and a hashable key of a context's params, so adapters built from equal
options share compiled programs. Nothing here knows an environment."""

from __future__ import annotations

import hashlib
from typing import Any

import jax
import numpy as np

RENDER_MODES = ("ansi", "rgb_array")
RENDER_FPS = 4


def discrete_action(action: Any, count: int) -> int:
    """``action`` as a Python int in ``0..count-1``: an int, a numpy integer or a one-element
    integer array (what agents pass). A bool, a fraction or any float is refused, where
    ``int(0.5)`` would quietly have made it action 0."""
    value = action
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise ValueError(f"action of shape {value.shape}; one action expected")
        value = value.reshape(()).item()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"action {action!r} ({type(action).__name__}); allowed: an int in "
                        f"0..{count - 1}")  # fmt: skip
    if not 0 <= value < count:
        raise ValueError(f"action {action!r}; allowed: 0..{count - 1}")
    return value


def discrete_actions(actions: Any, count: int, num: int) -> np.ndarray:
    """``num`` actions (one per env of a vector env) as int32, each checked as
    :func:`discrete_action` does."""
    array = np.asarray(actions)
    if array.shape != (num,):
        raise ValueError(f"actions of shape {array.shape}; expected ({num},)")
    if array.dtype.kind not in "iu":
        raise TypeError(f"actions of dtype {array.dtype}; allowed: integers in 0..{count - 1}")
    if array.size and not (array.min() >= 0 and array.max() < count):
        raise ValueError(f"actions {array.tolist()}; allowed: 0..{count - 1}")
    return array.astype(np.int32)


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
