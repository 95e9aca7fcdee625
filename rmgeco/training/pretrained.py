"""A GECO run's GNN seeded from a pretrained encoder file (``--gnn-encoder``)."""

from __future__ import annotations

from typing import Any

import jax

from rmgeco.nn.dense_edges import DenseGraph
from rmgeco.nn.encoder_file import load, matched_params
from rmgeco.rm.graph import RMGraph
from rmgeco.training.train_config import TrainConfig


def encoder_architecture(config: TrainConfig, graphs: RMGraph | DenseGraph) -> dict[str, Any]:
    """What an encoder file must match for this run (:data:`ARCHITECTURE_KEYS`)."""
    return {
        "layer": config.gnn_layer, "depth": config.gnn_depth, "hidden": config.gnn_hidden,
        "heads": config.gnn_heads, "skip": config.gnn_skip, "features": config.gnn_features,
        "node_columns": int(graphs.node_features.shape[-1]),
        "edge_columns": int(graphs.edge_features.shape[-1]),
    }  # fmt: skip


def pretrained_params(
    config: TrainConfig, encoder: Any, graphs: RMGraph | DenseGraph | None
) -> Any | None:
    """The GNN variables of ``config.gnn_encoder`` for ``encoder`` on ``graphs`` (the run's
    bank); None without a pretrained encoder. ValueError where the file's GNN differs."""
    if encoder is None or graphs is None or config.gnn_encoder is None:
        return None
    template = jax.eval_shape(
        lambda: encoder.init(jax.random.key(0), graphs, method="encode_nodes")
    )
    return matched_params(load(config.gnn_encoder), encoder_architecture(config, graphs),
                          template)  # fmt: skip
