"""Deterministic (greedy) evaluation on any context sets, all episodes in parallel.

Per seed and context set, ``episodes`` episodes of every context run together (``vmap`` over
contexts x episodes) in one ``lax.while_loop`` that stops when all have ended, bounded by the
env's ``max_steps``. Each reports the task's unshaped return (the env's or the RM's, as the
task says), whether the task's objective was met (``Task.success``) and its length. An
episode ends as in training: env termination, truncation, or a terminal RM state. The GNN
runs once per evaluation over the set's RM bank (deterministic), and random start states
come from a key that is the same at every evaluation (common random numbers: curves move with the policy, not the starts).
An environment that draws in its step (Multi-Taxi's ``stochastic_actions``) gets a key per
episode and step from the same key: every episode sees its own draws (the same ones at every
evaluation); an environment that draws nothing there gives the same results whatever key.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.prng_cpu import unroll_threefry_on_cpu
from rmgeco.training.episodes import new_episode, rm_transition, take, task_reward_of
from rmgeco.training.seeds import run_seeds, seed_parallel
from rmgeco.training.setup import (
    ContextArrays,
    Setup,
    agent_inputs,
    encode_bank,
    same_shapes,
)

Policy = Callable[[Inputs, Any, jax.Array], jax.Array]
"""``policy(inputs, env_state, context) -> int32 action``: replaces the greedy Q-policy
(an oracle in tests); unbatched (one episode)."""


class EvalResult(struct.PyTreeNode):
    """Per-episode results, ``[..., C, E]`` (seeds, contexts, episodes)."""

    episode_return: jax.Array  # float32: the task's unshaped return
    success: jax.Array  # bool: the objective was met
    length: jax.Array  # int32: steps until the episode ended


STEP_STREAM = 0x57E9
"""An episode's step keys are ``fold_in(fold_in(start key, STEP_STREAM), t)``: a stream of
their own, apart from the start's draws (with JAX's partitionable threefry, ``fold_in(key,
d)`` is ``split(key)[d]``, and the start splits its key in two)."""


class _Episode(struct.PyTreeNode):
    obs: Any
    env_state: Any
    context: jax.Array
    rm_state: jax.Array
    label: jax.Array
    result: EvalResult
    done: jax.Array
    key: jax.Array  # the episode's own: step t steps the env with fold_in(key, t)


def _start(setup: Setup, contexts: ContextArrays, context: jax.Array, key: jax.Array) -> _Episode:
    # new_episode draws a context; here it is given, so draw with a one-context view.
    one = jax.tree.map(lambda leaf: leaf[context][None], contexts)
    obs, env_state, _, u, label = new_episode(setup, one, key)
    zero = EvalResult(jnp.float32(0), jnp.bool_(False), jnp.int32(0))
    steps = jax.random.fold_in(key, STEP_STREAM)
    return _Episode(obs, env_state, context, u, label, zero, jnp.bool_(False), steps)


def _greedy(setup: Setup, params: Params) -> Policy:
    def policy(inputs: Inputs, env_state: Any, context: jax.Array) -> jax.Array:
        del env_state, context
        return setup.algorithm.greedy(setup.network, params, inputs)

    return policy


def _step(
    setup: Setup, contexts: ContextArrays, policy: Policy, nodes: Any, episode: _Episode
) -> _Episode:
    """One step of one episode; a finished episode keeps its state and results."""
    inputs = agent_inputs(setup, contexts, episode.obs, episode.context, episode.rm_state,
                          episode.label, nodes)  # fmt: skip
    action = policy(inputs, episode.env_state, episode.context)
    params = take(contexts.params, episode.context)
    obs, env_state, reward, terminated, truncated, info = setup.env.step(
        jax.random.fold_in(episode.key, episode.result.length), episode.env_state, action, params
    )
    label, u_next, rm_reward, _, rm_done = rm_transition(
        setup, contexts, env_state, episode.context, episode.rm_state
    )
    result = episode.result
    stepped = _Episode(
        obs=obs, env_state=env_state,
        context=episode.context, rm_state=u_next, label=label,
        result=EvalResult(
            episode_return=result.episode_return + task_reward_of(setup, reward, rm_reward),
            success=result.success | setup.task.success(info, rm_reward, rm_done),
            length=result.length + 1,
        ),
        done=terminated | truncated | rm_done, key=episode.key,
    )  # fmt: skip
    return jax.tree.map(lambda old, new: jnp.where(episode.done, old, new), episode, stepped)


def _episodes(
    setup: Setup, contexts: ContextArrays, params: Params, key: jax.Array, episodes: int,
    policy: Policy | None,
) -> tuple[_Episode, Callable[[_Episode], _Episode], Any]:  # fmt: skip
    """``episodes`` fresh episodes of every context ``[C, E]``, the batched step, and the
    bank's node embeddings (None without GECO)."""
    nodes = None
    if setup.encoder is not None:
        nodes = encode_bank(setup, contexts.graphs, params.embed)
    policy = policy or _greedy(setup, params)
    count = contexts.num_contexts
    keys = jax.random.split(key, (count, episodes))
    context = jnp.broadcast_to(jnp.arange(count)[:, None], (count, episodes))
    start = jax.vmap(jax.vmap(lambda c, k: _start(setup, contexts, c, k)))
    step = jax.vmap(jax.vmap(lambda e: _step(setup, contexts, policy, nodes, e)))
    return start(context, keys), step, nodes


def evaluate_set(
    setup: Setup, contexts: ContextArrays, params: Params, key: jax.Array,
    episodes: int, max_steps: int, policy: Policy | None = None,
) -> EvalResult:  # fmt: skip
    """``episodes`` greedy episodes of every context of one set, for one seed: ``[C, E]``."""
    first, step, _ = _episodes(setup, contexts, params, key, episodes, policy)

    def running(carry: tuple[_Episode, jax.Array]) -> jax.Array:
        episode, t = carry
        return ~jnp.all(episode.done) & (t < max_steps)

    episode, _ = jax.lax.while_loop(
        running, lambda c: (step(c[0]), c[1] + 1), (first, jnp.int32(0))
    )
    return episode.result


class Visits(struct.PyTreeNode):
    """What greedy episodes visit, ``[T, C, E, ...]`` (step, context, episode)."""

    inputs: Inputs
    """What the Q-network read at each step (obs, [AS], [embedding], RM id and state)."""
    label: jax.Array
    """bool[T, C, E, P]: the true propositions of the visited env state."""
    alive: jax.Array
    """bool[T, C, E]: the step belongs to its episode (it had not ended before it)."""


def visit_set(
    setup: Setup, contexts: ContextArrays, params: Params, key: jax.Array,
    episodes: int, max_steps: int,
) -> Visits:  # fmt: skip
    """The states ``episodes`` greedy episodes of every context visit, for one seed, as the
    evaluation runs them (same starts for the same ``key``): ``max_steps`` rows per episode,
    those after its end marked not ``alive``."""
    first, step, nodes = _episodes(setup, contexts, params, key, episodes, None)
    read = jax.vmap(jax.vmap(lambda e: agent_inputs(
        setup, contexts, e.obs, e.context, e.rm_state, e.label, nodes)))  # fmt: skip

    def record(episode: _Episode, _: Any) -> tuple[_Episode, Visits]:
        return step(episode), Visits(read(episode), episode.label, ~episode.done)

    _, visits = jax.lax.scan(record, first, length=max_steps)
    return visits


UNBOUNDED = 2**30
"""A step limit this large or larger (Multi-Taxi's ``UNLIMITED``) means none."""


def horizon(setup: Setup, sets: Mapping[str, ContextArrays]) -> int:
    """The longest episode any set allows: the largest ``max_steps``; an error if unbounded."""
    limits = jax.vmap(setup.env.max_steps)
    per_seed = jax.vmap(limits)
    longest = max(int(np.max(np.asarray((per_seed if c.per_seed else limits)(c.params))))
                  for c in sets.values())  # fmt: skip
    if longest >= UNBOUNDED:
        raise ValueError("evaluation needs a finite max_steps in every context")
    return longest


def concatenate(sets: Mapping[str, ContextArrays]) -> tuple[ContextArrays, dict[str, slice]]:
    """The sets' contexts laid end to end in one set (they are padded alike), and where each
    set's contexts are: one evaluation program serves them all (compiled once, not per set)."""
    names = sorted(sets)
    # CRM's rows index their own set's contexts (training only): not merged.
    parts = [sets[n].replace(crm_rows=None) for n in names]
    axis = 1 if parts[0].per_seed else 0  # the context axis
    merged = jax.tree.map(lambda *leaves: jnp.concatenate(leaves, axis), *parts)
    offsets = np.cumsum([0] + [sets[n].num_contexts for n in names])
    return merged, {
        n: slice(int(a), int(b)) for n, a, b in zip(names, offsets, offsets[1:], strict=False)
    }


@dataclass(eq=False)
class Evaluator:
    """Greedy evaluation of every seed on the named context sets, one jitted program.

    ``evaluator(params, keys)``: ``params`` the agents' (seed-batched) ``Params``,
    ``keys`` one per seed; returns ``{set name: EvalResult [S, C, E]}``. ``traces`` counts
    how often the program was traced."""

    setup: Setup
    sets: Mapping[str, ContextArrays]
    episodes: int
    policy: Policy | None = None

    def __post_init__(self) -> None:
        unroll_threefry_on_cpu()  # same bits, no rolled loop (rmgeco.prng_cpu)
        self.traces = 0
        self.max_steps = horizon(self.setup, self.sets)
        self.contexts, self.slices = concatenate(self.sets)
        self._c = 0 if self.contexts.per_seed else None  # each seed's own contexts, or shared
        self._run = jax.jit(
            seed_parallel(self._batch, (self._c, 0, 0), 0, run_seeds(self.setup.config.num_seeds))
        )

    def on(self, sets: Mapping[str, ContextArrays]) -> Evaluator:
        """The same program on other sets whose merged contexts have the same shapes and
        whose episodes the same step limit (another run of a study padded to its shapes)."""
        contexts, slices = concatenate(sets)
        if not same_shapes(contexts, self.contexts) or horizon(self.setup, sets) != self.max_steps:
            raise ValueError("Evaluator.on: the sets differ in shapes or in max_steps")
        other = copy.copy(self)
        other.sets, other.contexts, other.slices = sets, contexts, slices
        return other

    def __call__(self, params: Params, keys: jax.Array) -> dict[str, EvalResult]:
        result = self._run(self.contexts, params, keys)
        return {
            name: jax.tree.map(lambda leaf, at=at: leaf[:, at], result)
            for name, at in self.slices.items()
        }

    def _batch(self, contexts: ContextArrays, params: Params, keys: jax.Array) -> EvalResult:
        self.traces += 1

        def one_seed(contexts: ContextArrays, params: Params, key: jax.Array) -> EvalResult:
            return evaluate_set(self.setup, contexts, params, key, self.episodes,
                                self.max_steps, self.policy)  # fmt: skip

        return jax.vmap(one_seed, (self._c, 0, 0))(contexts, params, keys)


def eval_table(step: int, results: dict[str, EvalResult]) -> list[dict[str, Any]]:
    """Rows of one evaluation: means over episodes per seed, set and context."""
    rows = []
    for name, result in results.items():
        returns, success, length = (np.asarray(x, np.float64) for x in
                                    (result.episode_return, result.success, result.length))  # fmt: skip
        for seed, context in np.ndindex(returns.shape[:2]):
            rows.append({
                "step": step, "seed": seed, "set": name, "context": context,
                "return": float(returns[seed, context].mean()),
                "success": float(success[seed, context].mean()),
                "length": float(length[seed, context].mean()),
            })  # fmt: skip
    return rows
