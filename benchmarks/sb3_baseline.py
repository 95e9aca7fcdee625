"""The paper's stack as a baseline: Stable-Baselines3 DQN with a PyTorch Geometric GAT.

The same task as ``rmgeco bench train``: Grid Navigation on the 4x4 map, 10 source contexts
of the ``obstacles`` context space (seed 0), 1x1 sectors (18-state reward machines),
AS + RS + GECO, the ``paper`` DQN hyperparameters (:data:`rmgeco.algorithms.dqn.PAPER`).
It is run the way the paper's code ran it, so that its cost profile is the original's:

- one ``gymnasium.Env`` (:class:`RMContextEnv`), stepped one transition at a time: at every
  reset a context is drawn uniformly (Algorithm 1); each step runs our jitted JAX env, the
  labelling function and the RM transition in one jitted call (rmgeco's ``new_episode`` and
  ``rm_transition``), and returns a Dict observation ``{obs, abstract_state (labels),
  rm_id, rm_state}`` with the shaped RM reward (RS);
- SB3's ``DQN`` with ``MultiInputPolicy``, whose features extractor
  (:class:`GATFeatures`, torch) runs the paper's GNN, ``GATConv(F, 32, edge_dim) -> dropout
  0.5 -> ReLU -> GATConv(32, 32) -> dropout -> ReLU -> GATConv(32, 32)``, on a
  ``torch_geometric`` ``Batch`` of one RM graph per sample (as the original did), reads out
  the current RM state's node, and concatenates it with an MLP (32-32-32) of the observation
  and the abstract state; Q head ``net_arch`` [64, 64].

Timeouts are not bootstrapped (``handle_timeout_termination=False``), as in the original,
whose env reported them as termination (``PAPER.bootstrap_on_truncation`` is False).
Exploration falls from 1.0 to 0.05 over 50,000 steps whatever ``steps`` is
(``exploration_fraction = 50_000 / steps``; SB3 extrapolates the linear schedule past 1).

Needs the ``sb3-pyg`` extra (``pip install -e '.[sb3-pyg]'``): stable-baselines3, torch 2.13.0 and
torch-geometric. ``python benchmarks/sb3_baseline.py --steps 3000 --json`` prints
``run()``'s result; ``seconds`` times ``model.learn(steps)`` alone.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from rmgeco.algorithms.dqn import PAPER
from rmgeco.envs.taxi.bridge import observation_space
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.training.episodes import new_episode, rm_transition
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig

try:
    import stable_baselines3
    import torch
    import torch_geometric
    from stable_baselines3 import DQN
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from torch import nn
    from torch_geometric.data import Batch, Data
    from torch_geometric.nn import GATConv
except ImportError as err:  # pragma: no cover - depends on the installed extras
    raise ImportError(
        "benchmarks/sb3_baseline.py needs the sb3-pyg extra (stable-baselines3, torch 2.13.0, "
        f"torch-geometric): pip install -e '.[sb3-pyg]' (missing: {err.name or err})"
    ) from err

__all__ = ["GATFeatures", "RMContextEnv", "make_env", "make_model", "run"]

HIDDEN = 32
"""Width of the observation MLP's and the GNN's layers (the paper's)."""


def paper_config() -> TrainConfig:
    """AS + RS + GECO with the paper's DQN values and the paper's graph features
    (node: the state's propositions; edge: the shaped RM reward)."""
    return TrainConfig(
        algo=PAPER, abstract_state=True, abstract_state_kind="labels", reward_shaping=True,
        geco=True, gnn_features="paper", gnn_hidden=HIDDEN, gnn_depth=3, gnn_dropout=0.5,
        gnn_backend="segment",  # PyG reads edge lists
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# The env: a context per episode, the RM stepped alongside, the shaped RM reward
# ---------------------------------------------------------------------------------------------


class RMContextEnv(gym.Env):
    """Grid Navigation over a set of contexts, with the RM's state and the shaped RM reward.

    Observation: ``{"obs": int32[D] (the taxi's symbolic observation), "abstract_state":
    int8[P] (the labels L(s)), "rm_id": the episode's context (= its RM), "rm_state": u}``.
    Reward: the shaped RM reward ``r + 0.9 phi(u') - phi(u)``. An episode ends when the env
    terminates or the RM reaches a terminal state; the env's timeout is ``truncated``.
    ``info`` holds the env's (unshaped) ``env_reward`` and ``success``.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self, num_source: int = 10, context_seed: int = 0, resolution: int = 1,
        space: str = "obstacles", setting: str = "gn",
    ) -> None:  # fmt: skip
        contexts = get_context_space(space).sample(
            setting, num_source, 1, seed=context_seed, resolution=resolution
        )
        self.config = paper_config()
        setup, arrays, _ = make_setup(self.config, contexts, eval_sets=())
        self.setup, self.contexts = setup, arrays
        self.num_contexts = arrays.num_contexts
        num_states = int(arrays.potentials.shape[1])
        num_props = len(contexts.machines("source")[0].propositions)
        self.observation_space = spaces.Dict(
            {
                "obs": observation_space(setup.env.taxi, arrays.params),  # type: ignore[attr-defined]
                "abstract_state": spaces.MultiBinary(num_props),
                "rm_id": spaces.Discrete(self.num_contexts),
                "rm_state": spaces.Discrete(num_states),
            }
        )
        self.action_space = spaces.Discrete(setup.env.num_actions)
        self._reset_fn = jax.jit(self._reset_program)
        self._step_fn = jax.jit(self._step_program)
        self._key: jax.Array | None = None
        self._carry: tuple[Any, ...] | None = None

    # The jitted programs (traced once each): rmgeco's own episode start and RM transition.
    def _reset_program(self, key: jax.Array):
        key, episode_key = jax.random.split(key)
        obs, env_state, context, u, label = new_episode(self.setup, self.contexts, episode_key)
        return key, env_state, (obs, label, context, u)

    def _step_program(self, key, env_state, context, u, action):
        key, env_key = jax.random.split(key)
        params = jax.tree.map(lambda leaf: leaf[context], self.contexts.params)
        obs, env_state, reward, terminated, truncated, info = self.setup.env.step(
            env_key, env_state, action, params
        )
        label, u_next, rm_reward, shaped, rm_done = rm_transition(
            self.setup, self.contexts, env_state, context, u
        )
        terminated = terminated | rm_done
        success = self.setup.task.success(info, rm_reward, rm_done)
        host = (obs, label, context, u_next, shaped, reward, terminated, truncated, success)
        return key, env_state, host

    def _observation(self, obs, label, context, u) -> dict[str, Any]:
        return {
            "obs": np.asarray(obs, np.int32),
            "abstract_state": np.asarray(label, np.int8),
            "rm_id": int(context),
            "rm_state": int(u),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        key = jax.random.key(int(self.np_random.integers(0, 2**31 - 1)))
        self._key, env_state, host = self._reset_fn(key)
        obs, label, context, u = jax.device_get(host)
        self._carry = (env_state, jnp.int32(context), jnp.int32(u))
        return self._observation(obs, label, context, u), {}

    def step(self, action: Any):
        if self._carry is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        env_state, context, u = self._carry
        self._key, env_state, host = self._step_fn(
            self._key, env_state, context, u, jnp.int32(int(action))
        )
        obs, label, ctx, u_next, shaped, env_reward, terminated, truncated, success = (
            jax.device_get(host)
        )
        self._carry = (env_state, context, jnp.int32(u_next))
        info = {"env_reward": float(env_reward), "success": bool(success)}
        observation = self._observation(obs, label, ctx, u_next)
        return observation, float(shaped), bool(terminated), bool(truncated), info

    def graphs(self) -> list[dict[str, np.ndarray]]:
        """Each context's RM graph without padding: ``x[N, F]``, ``edge_index[2, M]``
        (senders, receivers) and ``edge_attr[M, 1]`` (the shaped reward)."""
        g = jax.device_get(self.contexts.graphs)
        out = []
        for i in range(self.num_contexts):
            nodes, edges = int(g.node_mask[i].sum()), np.asarray(g.edge_mask[i])
            out.append(
                {
                    "x": np.asarray(g.node_features[i, :nodes], np.float32),
                    "edge_index": np.stack([g.senders[i][edges], g.receivers[i][edges]]),
                    "edge_attr": np.asarray(g.edge_features[i][edges], np.float32),
                }
            )
        return out


def make_env(num_source: int = 10, context_seed: int = 0, resolution: int = 1) -> RMContextEnv:
    """The benchmark's env (the paper's task by default)."""
    return RMContextEnv(num_source=num_source, context_seed=context_seed, resolution=resolution)


# ---------------------------------------------------------------------------------------------
# The paper's feature extractor
# ---------------------------------------------------------------------------------------------


class GATFeatures(BaseFeaturesExtractor):
    """``concat(MLP(obs) 32, abstract state P, GAT embedding of the current RM state 32)``.

    The GNN runs on a ``Batch`` of one graph per sample (the sample's RM, looked up by its
    ``rm_id``), as the paper's code did, and reads out node ``rm_state`` of each."""

    def __init__(
        self, observation_space: spaces.Dict, graphs: list[dict[str, np.ndarray]],
        hidden: int = HIDDEN, dropout: float = 0.5,
    ) -> None:  # fmt: skip
        # SB3 one-hot encodes the MultiDiscrete taxi observation (as it did the original's).
        obs_dim = spaces.flatdim(observation_space["obs"])
        props = int(observation_space["abstract_state"].n)
        super().__init__(observation_space, features_dim=hidden + props + hidden)
        self.obs_mlp = nn.Sequential(
            nn.Linear(obs_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
            nn.Linear(hidden, hidden),
        )  # fmt: skip
        node_dim, edge_dim = graphs[0]["x"].shape[1], graphs[0]["edge_attr"].shape[1]
        self.conv1 = GATConv(node_dim, hidden, edge_dim=edge_dim)
        self.conv2 = GATConv(hidden, hidden)
        self.conv3 = GATConv(hidden, hidden)
        self.dropout = nn.Dropout(dropout)
        self.graphs = [
            Data(
                x=torch.tensor(g["x"]),
                edge_index=torch.tensor(g["edge_index"], dtype=torch.long),
                edge_attr=torch.tensor(g["edge_attr"]),
            )
            for g in graphs
        ]

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        # SB3 one-hot encodes Discrete entries: [B, n] or, from the replay buffer, [B, 1, n].
        rm_id = observations["rm_id"].flatten(1).argmax(dim=-1)
        u = observations["rm_state"].flatten(1).argmax(dim=-1)
        batch = Batch.from_data_list([self.graphs[i] for i in rm_id.tolist()])
        h = self.conv1(batch.x, batch.edge_index, batch.edge_attr)
        h = torch.relu(self.dropout(h))
        h = torch.relu(self.dropout(self.conv2(h, batch.edge_index)))
        h = self.conv3(h, batch.edge_index)
        embedding = h[batch.ptr[:-1] + u]
        encoded = self.obs_mlp(observations["obs"])
        return torch.cat([encoded, observations["abstract_state"], embedding], dim=-1)


def make_model(env: RMContextEnv, steps: int, seed: int = 0) -> DQN:
    """SB3's DQN with the paper's hyperparameters (``PAPER``) and :class:`GATFeatures`."""
    p = PAPER
    assert p.loss == "huber" and not p.double_dqn and not p.dueling  # SB3 DQN's own choices
    return DQN(
        "MultiInputPolicy",
        env,
        learning_rate=p.learning_rate,
        buffer_size=p.buffer_size,
        learning_starts=p.learning_starts,
        batch_size=p.batch_size,
        tau=1.0,
        gamma=p.gamma,
        train_freq=p.train_interval,
        gradient_steps=1,
        target_update_interval=p.target_update_interval,
        exploration_fraction=p.epsilon_decay_steps / steps,
        exploration_initial_eps=p.epsilon_start,
        exploration_final_eps=p.epsilon_end,
        max_grad_norm=p.max_grad_norm,
        replay_buffer_kwargs={"handle_timeout_termination": p.bootstrap_on_truncation},
        policy_kwargs={
            "features_extractor_class": GATFeatures,
            "features_extractor_kwargs": {"graphs": env.graphs()},
            "net_arch": list(p.q_hidden),
        },
        seed=seed,
        device="cpu",
        verbose=0,
    )


def versions() -> dict[str, str]:
    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch_geometric": torch_geometric.__version__,
        "gymnasium": gym.__version__,
        "jax": jax.__version__,
        "numpy": np.__version__,
    }


def run(steps: int = 3000, seed: int = 0, threads: int | None = None) -> dict:
    """Train ``steps`` env steps; ``seconds`` times ``model.learn(steps)`` alone, and
    ``setup_seconds`` the contexts, the env's compilation (warmed by one reset and step) and
    the model. ``threads``: ``torch.set_num_threads`` (None: torch's default, recorded as
    ``torch_num_threads``; on a loaded 2-core machine, 2 threads can be much slower than 1)."""
    if steps < 1:
        raise ValueError(f"steps={steps}: must be at least 1")
    default_threads = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    start = time.perf_counter()
    env = make_env()
    env.reset(seed=seed)
    env.step(env.action_space.sample())  # compile the env's programs before timing
    model = make_model(env, steps, seed)
    setup_seconds = time.perf_counter() - start
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - start
    return {
        "steps": int(model.num_timesteps),
        "seconds": seconds,
        "steps_per_s": model.num_timesteps / seconds,
        "setup_seconds": setup_seconds,
        "task": "gn 4x4, obstacles, 10 source contexts, 1x1 sectors, AS+RS+GECO, paper",
        "torch_num_threads": torch.get_num_threads(),
        "torch_default_threads": default_threads,
        "versions": versions(),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="env steps to train")
    parser.add_argument("--seed", type=int, default=0, help="SB3 / env seed")
    parser.add_argument(
        "--threads", type=int, default=None, help="torch.set_num_threads (default: torch's)"
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    result = run(steps=args.steps, seed=args.seed, threads=args.threads)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"SB3 DQN + PyG GAT: {result['steps']} steps in {result['seconds']:.1f} s = "
            f"{result['steps_per_s']:.0f} steps/s (setup {result['setup_seconds']:.1f} s, "
            f"torch threads {result['torch_num_threads']})"
        )


if __name__ == "__main__":
    sys.exit(main())
