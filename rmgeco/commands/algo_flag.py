"""``--algo NAME``: the one flag read before the others, because it decides which
hyperparameters exist (``--algo pqn --algo.num-envs 64``).

:func:`parse_command` reads ``--algo`` (and the command's other such selectors) first, builds
the command's defaults from it, then lets ``tyro`` parse everything, so ``--help`` lists the
chosen algorithm's fields as ``--algo.FIELD``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import TypeVar

import tyro

from rmgeco.agents.config import ALGO_PRESETS

C = TypeVar("C")
ALGO_HELP = (
    "--algo NAME picks the algorithm and its defaults (" + ", ".join(ALGO_PRESETS) + "); "
    "--algo.FIELD sets one of its hyperparameters (`--algo NAME --help` lists them)."
)


def selector(args: Sequence[str], flag: str, *, takes_value: bool = True) -> str | bool | None:
    """The value of ``flag`` in ``args`` (the last one given), without consuming anything:
    ``None`` (or False for a switch) when absent."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    if takes_value:
        parser.add_argument(flag, dest="value")
    else:
        parser.add_argument(flag, dest="value", action="store_true")
    known, _ = parser.parse_known_args(list(args))
    return known.value  # type: ignore[no-any-return]


def parse_command(
    cls: type[C], default: Callable[[str | None], C], args: Sequence[str], *,
    prog: str, description: str,
) -> C:  # fmt: skip
    """``tyro.cli(cls)`` with defaults ``default(algo)``, ``algo`` the ``--algo`` given (or
    None); an unknown name is refused before parsing, naming the allowed ones."""
    name = selector(args, "--algo")
    if name is not None and name not in ALGO_PRESETS:
        raise ValueError(f"--algo {name!r}; allowed: {', '.join(ALGO_PRESETS)}")
    return tyro.cli(
        cls, args=list(args), default=default(name),  # type: ignore[arg-type]
        prog=prog, description=f"{description} {ALGO_HELP}",
        config=(tyro.conf.AvoidSubcommands,),
    )  # fmt: skip
