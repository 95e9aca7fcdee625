"""``--algo NAME``: the one flag read before the others, because it decides which
hyperparameters exist (``--algo pqn --algo.num-envs 64``).

:func:`parse_command` reads ``--algo`` (and the command's other such selectors) first, builds
the command's defaults from it, then lets ``tyro`` parse everything, so ``--help`` lists the
chosen algorithm's fields as ``--algo.FIELD``.
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable, Sequence
from typing import TypeVar

import tyro

from rmgeco.algorithms import algo_help, algo_presets
from rmgeco.core.registry import listing

C = TypeVar("C")


def algo_flag_help() -> str:
    """What ``--algo`` takes, from the registered algorithms."""
    return (f"--algo NAME picks the algorithm and its defaults ({algo_help()}); --algo.FIELD "
            "sets one of its hyperparameters (`--algo NAME --help` lists them).")  # fmt: skip


def selector(
    args: Sequence[str], flag: str, *, takes_value: bool = True, many: bool = False
) -> str | bool | list[str] | None:
    """The value of ``flag`` in ``args`` (the last one given; ``many``: its list of values),
    without consuming anything: ``None`` (or False for a switch) when absent."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    if many:
        parser.add_argument(flag, dest="value", nargs="*")
    elif takes_value:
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
    None); an unknown name is refused before parsing, naming the allowed ones. The
    description lists the registered algorithms, environments, tasks and context spaces."""
    name = selector(args, "--algo")
    presets = algo_presets()
    if name is not None and name not in presets:
        raise ValueError(f"--algo {name!r}; allowed: {', '.join(presets)}")
    with warnings.catch_warnings():
        # ``TrainConfig.algo`` is annotated with the algorithm protocol; tyro reads the
        # fields from the default's own class and says so.
        warnings.filterwarnings("ignore", message="The field `algo` is annotated")
        return tyro.cli(
            cls, args=list(args), default=default(name),  # type: ignore[arg-type]
            prog=prog, description=f"{description} {algo_flag_help()} {listing()}",
            config=(tyro.conf.AvoidSubcommands,),
        )  # fmt: skip
