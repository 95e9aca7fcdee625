"""The arithmetic roof: XLA's FLOP counts per env step, the matmul peak, and the bench table."""

import dataclasses

import jax
import jax.numpy as jnp
import pytest

from rmgeco.algorithms.dqn import PAPER
from rmgeco.bench.roofline import compiled_flops, matmul_peak_gflops, step_flops
from rmgeco.bench.train_bench import TrainBenchConfig, format_table, run_train_bench
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.training.setup import encode_bank, make_setup
from rmgeco.training.train_config import TrainConfig


def test_compiled_flops_counts_a_matmul_exactly():
    a, b = jnp.ones((8, 16)), jnp.ones((16, 4))
    assert compiled_flops(lambda x, y: x @ y, a, b) == 2 * 8 * 16 * 4


@pytest.fixture(scope="module")
def contexts():
    return get_context_space("obstacles").sample("gn", 2, 1, seed=0, resolution=1)


def _setup(contexts, **mods):
    config = TrainConfig(algo=PAPER, progress=False, **mods)
    setup, source, _ = make_setup(config, contexts, ("source",))
    return setup, source


@pytest.mark.slow
def test_step_flops_add_up_and_count_the_gnn(contexts):
    plain = step_flops(*_setup(contexts))
    geco_setup, geco_source = _setup(contexts, geco=True)
    geco = step_flops(geco_setup, geco_source)
    for counts in (plain, geco):
        assert counts["acting_flops"] > 0 and counts["update_flops"] > counts["acting_flops"]
        interval = PAPER.train_interval
        assert counts["flops_per_step"] == pytest.approx(
            counts["acting_flops"] + counts["update_flops"] / interval
        )
    # A GECO update runs the GNN over the bank at least twice (the loss with dropout, with
    # its gradient, and the acting embeddings after it): more than two forward passes.
    params = geco_setup.encoder.init(jax.random.key(0), geco_source.graphs, method="encode_nodes")
    forward = compiled_flops(lambda p: encode_bank(geco_setup, geco_source.graphs, p), params)
    assert geco["update_flops"] - plain["update_flops"] > 2 * forward


def test_matmul_peak_is_positive_and_finite():
    peak = matmul_peak_gflops(size=128, repeats=2)
    assert 0.0 < peak < 1e6


@pytest.mark.slow
def test_bench_reports_the_roof_of_each_variant():
    # DQN alone with the roof, then both algorithms without it: each program compiles once.
    config = TrainBenchConfig(
        steps=200,
        chunk=200,
        seeds=2,
        num_source=2,
        variants=("plain",),
        sb3_steps=0,
        algos=("dqn",),
    )
    result = run_train_bench(config)
    row = result["variants"]["plain"]
    assert row["roof_steps_per_s"] == pytest.approx(
        result["matmul_peak_gflops"] * 1e9 / row["flops_per_step"]
    )
    assert row["gflops_per_s"] == pytest.approx(row["flops_per_step"] * row["steps_per_s"] / 1e9)
    table = format_table(result)
    assert "roof steps/s" in table and "dense-matmul peak" in table
    off = run_train_bench(dataclasses.replace(config, roofline=False, algos=("dqn", "pqn")))
    assert "roof_steps_per_s" not in off["variants"]["plain"] and off["matmul_peak_gflops"] is None
    assert "roof steps/s" in format_table(off)  # the header stays; the cells say "-"
    pqn = off["pqn"]["plain"]
    assert pqn["ratio_to_dqn"] == pytest.approx(
        pqn["steps_per_s"] / off["variants"]["plain"]["steps_per_s"]
    )
    assert "pqn plain" in format_table(off)
