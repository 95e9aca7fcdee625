"""``gnn_encode="rows"`` (only the machines a step needs) trains as the bank does, and the
zero-shot levers ('placed' features, the 'successors' readout) run through a training chunk."""

from __future__ import annotations

import jax
import numpy as np

from rmgeco.training.setup import make_setup
from rmgeco.training.train import Trainer, seed_keys
from tests.training.test_train import config, contexts

LEVERS = dict(abstract_state=True, reward_shaping=True, geco=True, gnn_depth=1,
              gnn_dropout=0.0, gnn_readout="successors", gnn_features="placed")  # fmt: skip


def _two_chunks(**changes):
    setup, source, _ = make_setup(config(**LEVERS, **changes), contexts())
    trained = Trainer(setup, source)
    state = trained.init(seed_keys(trained.setup.config))
    for _ in range(2):
        state, stats = trained.chunk(state)
    return setup, state, stats


def test_rows_encoding_learns_what_the_bank_encoding_learns() -> None:
    setup, bank, bank_stats = _two_chunks()
    _, rows, rows_stats = _two_chunks(gnn_encode="rows")
    # Without dropout the rows' embeddings are the bank's: the same updates, to rounding
    # (2 of 26,880 weights differ by 8e-5 here: Adam's step on near-zero gradients).
    assert float(bank_stats.updates[0]) > 0
    for a, b in zip(jax.tree.leaves(bank.agent.learner.params),
                    jax.tree.leaves(rows.agent.learner.params), strict=True):  # fmt: skip
        np.testing.assert_allclose(a, b, rtol=2e-4, atol=2e-4)  # Adam magnifies rounding
    np.testing.assert_allclose(bank_stats.loss_sum, rows_stats.loss_sum, rtol=1e-3)
    # The successors readout: the current node and four ways, each as wide as a node.
    assert setup.encoder is not None and setup.encoder.output_dim == 5 * 32
