"""The cheapest study that still transfers with GECO, shared by the tests that kill and resume
studies and the one that counts the programs its runs share: the smoke preset with AS+RS+GECO only, one GNN layer (the least to compile that
still embeds the machines), and one source size: a scratch and a source run side by side,
and a transfer that waits on its source."""

from __future__ import annotations

import dataclasses

from rmgeco.experiments.presets import PRESETS

_SMOKE = PRESETS["smoke"]
TINY = dataclasses.replace(_SMOKE, variants=("AS+RS+GECO",), source_sizes=(1,),
                           train=dataclasses.replace(_SMOKE.train, gnn_depth=1))  # fmt: skip
TINY_FLAGS = ["--variants", "AS+RS+GECO", "--source-sizes", "1", "--gnn-depth", "1"]
"""``rmgeco reproduce smoke`` flags that give :data:`TINY`."""
