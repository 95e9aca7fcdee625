"""The SB3 + PyG baseline (benchmarks/sb3_baseline.py): runs, and its env is a valid Gymnasium env.

Skipped unless the ``sb3-pyg`` extra (stable-baselines3, torch, torch-geometric) is installed."""

from __future__ import annotations

import math

import pytest

from tests.scripts import load_script

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch_geometric")

from gymnasium.utils.env_checker import check_env


@pytest.fixture(scope="module")
def baseline():
    return load_script("benchmarks/sb3_baseline.py")


def test_run_reports_sane_figures(baseline):
    result = baseline.run(steps=64)
    assert result["steps"] == 64
    assert result["seconds"] > 0 and result["setup_seconds"] > 0
    assert math.isfinite(result["steps_per_s"]) and result["steps_per_s"] > 0
    assert result["steps_per_s"] == pytest.approx(64 / result["seconds"])
    assert result["torch_num_threads"] >= 1
    versions = result["versions"]
    for name in ("torch", "stable_baselines3", "torch_geometric", "gymnasium", "jax"):
        assert isinstance(versions[name], str) and versions[name]


def test_env_passes_gymnasium_checker(baseline):
    env = baseline.make_env()
    check_env(env, skip_render_check=True)


def test_env_draws_contexts_and_steps_the_rm(baseline):
    env = baseline.make_env()
    space = env.observation_space
    seen = set()
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        assert space.contains(obs)
        seen.add(obs["rm_id"])
    assert len(seen) > 1  # a context is drawn at every reset
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert space.contains(obs) and math.isfinite(reward)
        assert set(info) == {"env_reward", "success"}
        if terminated or truncated:
            obs, _ = env.reset()


def test_extractor_reads_one_graph_per_sample(baseline):
    import torch

    env = baseline.make_env()
    extractor = baseline.GATFeatures(env.observation_space, env.graphs())
    extractor.eval()
    batch, n_ctx = 5, env.num_contexts
    n_states, n_props = (
        env.observation_space["rm_state"].n,
        env.observation_space["abstract_state"].n,
    )
    observations = {
        # SB3's one-hot of the MultiDiscrete taxi observation: sum(nvec) entries.
        "obs": torch.zeros(batch, int(env.observation_space["obs"].nvec.sum())),
        "abstract_state": torch.zeros(batch, n_props),
        "rm_id": torch.nn.functional.one_hot(torch.arange(batch) % n_ctx, n_ctx).float(),
        "rm_state": torch.nn.functional.one_hot(torch.arange(batch) % n_states, n_states)
        .float()
        .unsqueeze(1),  # the replay buffer's [B, 1, n] layout
    }
    features = extractor(observations)
    assert features.shape == (batch, extractor.features_dim)
    assert extractor.features_dim == 32 + n_props + 32
