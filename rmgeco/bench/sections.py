"""The sections of the benchmark page (docs/benchmarks.md): each one's heading and the table
its command prints and records."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rmgeco.bench.env_bench import format_env_table
from rmgeco.bench.study_flops import format_study_table
from rmgeco.bench.train_bench import format_table

SECTIONS: dict[str, tuple[str, Callable[[dict[str, Any]], str]]] = {
    "env-taxi": ("Multi-Taxi environment", format_env_table),
    "env-office": ("Office environment", format_env_table),
    "env-craft": ("Craft environment", format_env_table),
    "env-water": ("Water environment", format_env_table),
    "train": ("Training", format_table),
    "study-water": ("The Water protocol's size", format_study_table),
    "study-water-quick": ("The Water protocol's quick form: size", format_study_table),
}  # fmt: skip
"""Section name -> (heading, table of the command's JSON result)."""
