"""The cheapest study that still transfers, shared by the tests that kill and resume studies:
the smoke preset with plain DQN only (fastest to compile) and two source sizes, so two
transfers wait on their sources."""

from __future__ import annotations

import dataclasses

from rmgeco.experiments.presets import PRESETS

TINY = dataclasses.replace(PRESETS["smoke"], variants=("plain",), source_sizes=(1, 2))
TINY_FLAGS = ["--variants", "plain", "--source-sizes", "1", "2"]
"""``rmgeco reproduce smoke`` flags that give :data:`TINY`."""
