"""Your own JAX environment and reward machines, trained with AS+RS+GECO (docs/new-environment.md)."""
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.core import Context, Domain, ReturnBounds, make_set
from rmgeco.core.registry import register
from rmgeco.rm.io import load
from rmgeco.training.runner import train
from rmgeco.training.train_config import TrainConfig


class CorridorParams(struct.PyTreeNode):  # a context's params: where the landmarks are
    a_cell: jax.Array; b_cell: jax.Array; max_steps: jax.Array  # noqa: E702


@dataclass(frozen=True)
class Corridor:  # cells 0..4, start at 2; actions 0 left, 1 right; the observation is the cell
    num_actions: int = 2
    def reset(self, key, params):
        return jnp.full(1, 2, jnp.int32), (jnp.int32(2), jnp.int32(0))  # state: (cell, time)
    def step(self, key, state, action, params):
        cell, time = jnp.clip(state[0] + 2 * action - 1, 0, 4), state[1] + 1
        return cell[None], (cell, time), jnp.float32(0), jnp.bool_(False), time >= params.max_steps, {}
    def max_steps(self, params):
        return params.max_steps


@dataclass(frozen=True)
class Landmarks:  # the Task: propositions, labels, contexts, success, return bounds
    name: str = "landmarks"
    env: Corridor = Corridor()
    propositions: tuple[str, ...] = ("a", "b")  # the RM files' alphabet, sorted
    reward_source: str = "rm"  # the reward machine pays; the corridor pays nothing
    def labels(self, state, params):
        return jnp.stack([state[0] == params.a_cell, state[0] == params.b_cell])
    def context(self, description):  # {"order": "a_then_b"}: which machine; landmarks at 0, 4
        machine = load(Path(__file__).with_name(f"{description['order']}.txt"))
        return Context(CorridorParams(jnp.int32(0), jnp.int32(4), jnp.int32(20)), machine, dict(description))
    def success(self, info, rm_reward, rm_done):
        return rm_done & (rm_reward > 0)
    def return_bounds(self, context):
        return ReturnBounds(worst=0.0, optimal=1.0)


def main(steps: int = 8_000, seeds: int = 4):
    register(Domain("corridor", "two landmarks", {"landmarks": lambda options, res: Landmarks()}, {}))
    source, target = [{"order": "a_then_b"}], [{"order": "b_then_a"}]  # the obs cannot tell them apart
    contexts = make_set("given", "landmarks", 1, 0, {}, {}, source, target)
    dqn = dataclasses.replace(DEFAULT, train_interval=1, epsilon_decay_steps=steps // 2)
    config = TrainConfig(algo=dqn, abstract_state=True, abstract_state_kind="rm_state", reward_shaping=True,
                         geco=True, total_steps=steps, eval_interval=steps // 4, eval_episodes=1,
                         num_seeds=seeds, progress=False)  # AS (the RM state) + RS + GECO
    return train(config, contexts)  # Results: eval_rows (source and target), best params, timings
