"""Neural networks on arrays: graph encoders for reward machines (:mod:`rmgeco.nn.gnn`, readouts in
:mod:`rmgeco.nn.readout`) and
the Q-networks (:mod:`rmgeco.nn.networks`, imported from there)."""

from rmgeco.nn.gnn import (
    Edges,
    GATLayer,
    GATv2Layer,
    GINELayer,
    RMEncoder,
)
from rmgeco.nn.readout import gather_readout, masked_mean, readout

__all__ = [
    "Edges",
    "GATLayer",
    "GATv2Layer",
    "GINELayer",
    "RMEncoder",
    "gather_readout",
    "masked_mean",
    "readout",
]
