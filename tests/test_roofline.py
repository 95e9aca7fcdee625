"""The arithmetic roof: XLA's FLOP counts per env step, the matmul peak, and the bench table."""

import dataclasses

import jax
import jax.numpy as jnp
import pytest

from rmgeco.algorithms.dqn import PAPER
from rmgeco.bench import train_bench
from rmgeco.bench.roofline import compiled_flops, matmul_peak_gflops, step_flops, update_period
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


def _setup(contexts, algo=PAPER, **mods):
    config = TrainConfig(algo=algo, progress=False, **mods)
    setup, source, _ = make_setup(config, contexts, ("source",))
    return setup, source


@pytest.mark.parametrize(("train_interval", "learning_starts"), [(4, 0), (1, 1000), (4, 10)])
def test_the_update_period_is_the_steady_one_after_learning_starts(
    contexts, train_interval, learning_starts
):
    algo = dataclasses.replace(PAPER, train_interval=train_interval,
                               learning_starts=learning_starts)  # fmt: skip
    setup, _ = _setup(contexts, algo=algo)
    assert update_period(setup) == train_interval  # not the first update's step (1001)


@pytest.mark.slow
@pytest.mark.xdist_group("roofline")  # the bench's FLOP counts below load its programs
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


FAKE_SB3 = """
import json, sys, time
began = time.time()
time.sleep(0.5)
seed = int(sys.argv[sys.argv.index("--seed") + 1])
print("training...")
print(json.dumps({"steps_per_s": 100.0 + seed, "began": began, "ended": time.time()}))
"""


def test_the_sb3_baseline_runs_one_process_per_core_side_by_side(tmp_path, monkeypatch):
    # A stand-in for benchmarks/sb3_baseline.py (the sb3-pyg extra is not in CI): its
    # steps/s says its seed, and its clock says when it ran.
    script = tmp_path / "sb3_baseline.py"
    script.write_text(FAKE_SB3)
    monkeypatch.setattr(train_bench, "SB3_SCRIPT", script)
    sb3 = train_bench.sb3_baseline(TrainBenchConfig(sb3_steps=5, seed=3), processes=2)
    assert sb3["processes"] == 2 and sb3["steps_per_s_per_process"] == [103.0, 104.0]
    assert sb3["steps_per_s"] == 207.0 and sb3["steps_per_s_per_core"] == 103.5
    assert sb3["began"] < sb3["ended"]  # the first process's own figures are kept
    script.write_text("import sys; sys.exit('no torch here')")
    assert train_bench.sb3_baseline(TrainBenchConfig(sb3_steps=5), 2) == {
        "skipped": "the SB3 baseline failed: no torch here"}  # fmt: skip


def test_the_sb3_processes_overlap(tmp_path, monkeypatch):
    # Here the stand-in's "steps_per_s" carries the time it ended.
    script = tmp_path / "sb3_baseline.py"
    script.write_text(FAKE_SB3.replace('"steps_per_s": 100.0 + seed', '"steps_per_s": time.time()'))
    monkeypatch.setattr(train_bench, "SB3_SCRIPT", script)
    ended = train_bench.sb3_baseline(TrainBenchConfig(sb3_steps=5), 2)["steps_per_s_per_process"]
    assert abs(ended[0] - ended[1]) < 0.4  # side by side: each sleeps 0.5 s


@pytest.mark.slow
@pytest.mark.xdist_group("roofline")
def test_bench_reports_the_roof_of_each_variant(tmp_path, monkeypatch):
    # DQN alone with the roof, then both algorithms without it: each program compiles once.
    script = tmp_path / "sb3_baseline.py"
    script.write_text(FAKE_SB3)
    monkeypatch.setattr(train_bench, "SB3_SCRIPT", script)
    config = TrainBenchConfig(
        steps=200,
        chunk=200,
        seeds=2,
        num_source=2,
        variants=("plain",),
        sb3_steps=5,
        algos=("dqn",),
        water=(),
    )
    result = run_train_bench(config)
    row = result["variants"]["plain"]
    cores = jax.local_device_count()  # the SB3 baseline runs as many processes
    assert result["sb3"]["processes"] == cores
    assert row["ratio_to_sb3"] == pytest.approx(row["steps_per_s"] / result["sb3"]["steps_per_s"])
    assert row["steps_per_s_per_core"] == pytest.approx(row["steps_per_s"] / cores)
    assert "one per core rmgeco used" in format_table(result)
    assert row["roof_steps_per_s"] == pytest.approx(
        result["matmul_peak_gflops"] * 1e9 / row["flops_per_step"]
    )
    assert row["gflops_per_s"] == pytest.approx(row["flops_per_step"] * row["steps_per_s"] / 1e9)
    table = format_table(result)
    assert "roof steps/s" in table and "dense-matmul peak" in table
    off = run_train_bench(dataclasses.replace(config, roofline=False, algos=("dqn", "pqn"),
                                              sb3_steps=0, water=("AS",), water_seeds=2))  # fmt: skip
    assert "roof_steps_per_s" not in off["variants"]["plain"] and off["matmul_peak_gflops"] is None
    assert "roof steps/s" in format_table(off)  # the header stays; the cells say "-"
    pqn = off["pqn"]["plain"]
    assert pqn["ratio_to_dqn"] == pytest.approx(
        pqn["steps_per_s"] / off["variants"]["plain"]["steps_per_s"]
    )
    assert "| PQN plain |" in format_table(off)
    water = off["water"]["AS"]  # Water's DQN beside, over the same run's plain GN DQN
    assert water["ratio_to_dqn"] == pytest.approx(
        water["steps_per_s"] / off["variants"]["plain"]["steps_per_s"]
    )
    assert "| Water DQN AS |" in format_table(off) and "Water rows:" in format_table(off)
    with pytest.raises(ValueError, match="unknown water variants"):
        TrainBenchConfig(water=("AS+GECO",))
