"""The jitted, chunked training loop (Algorithm 1 of the paper), many seeds at once.

One run is a pure function of a PRNG key: ``Trainer.init(keys)`` then ``Trainer.chunk``
repeatedly, each a ``lax.scan`` over ``eval_interval`` steps under ``jit``. Seeds are a
leading axis of every :class:`TrainState` leaf except ``step``, which all seeds share and
which stays unbatched so that the update schedule's ``lax.cond`` is a real branch. With more
than one local device, the seed axis is split over them with ``jax.shard_map`` (no
communication: each device runs its seeds). When the devices do not divide ``num_seeds``
(the paper's 15 seeds on 2 devices), the run is padded with copies of the last seed's key
(:func:`run_seeds`): those copies repeat that seed bit for bit and are dropped from results.

Each step of each seed: epsilon-greedy action on ``Inputs(obs, [AS], [GECO embedding])`` ->
``env.step`` -> labels of the next state -> RM step -> learning reward (the env's, or with RS
the shaped RM reward) -> replay buffer; every ``train_interval`` steps a DQN update whose
``inputs_fn`` runs the GNN once over the context set's RM bank; on episode end a new context
is drawn uniformly, the env reset and the RM started from the first label
(:mod:`rmgeco.agents.episodes`). :func:`env_step` and :func:`learn` are one seed's acting
step and update, the two pieces a chunk repeats (``rmgeco.bench.roofline`` counts their
FLOPs).
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.agents import buffer, dqn
from rmgeco.agents.episodes import (
    new_episode,
    rm_transition,
    start_episodes,
    take,
    task_reward_of,
)
from rmgeco.agents.seeds import pad_seeds, run_seeds, seed_keys, seed_parallel
from rmgeco.agents.setup import ContextArrays, Setup, agent_inputs, encode_bank
from rmgeco.agents.train_config import TrainConfig
from rmgeco.prng_cpu import unroll_threefry_on_cpu

__all__ = [
    "ChunkStats", "Setup", "TrainConfig", "TrainState", "Trainer", "env_step", "init_state",
    "learn", "pad_seeds", "run_seeds", "seed_keys", "seed_parallel",
]  # fmt: skip


class TrainState(struct.PyTreeNode):
    """Everything a run carries between steps; leaves have a leading seed axis but ``step``."""

    agent: dqn.DQNState
    buffer: buffer.ReplayBuffer
    env_state: Any
    obs: Any
    context: jax.Array  # int32: the episode's context index (= its RM id)
    rm_state: jax.Array  # int32: the current RM state u
    label: jax.Array  # bool[P]: the current env state's propositions
    episode_return: jax.Array  # float32: the task's (unshaped) return so far
    episode_length: jax.Array  # int32
    embeddings: jax.Array | None  # float32[C, N, D]: the online GNN's, for acting
    target_embeddings: jax.Array | None  # float32[C, N, D]: the target GNN's (GECO only)
    key: jax.Array
    step: jax.Array  # int32[]: env steps taken per seed (shared, unbatched)


class ChunkStats(struct.PyTreeNode):
    """Sums over one chunk, per seed: finished training episodes and update diagnostics."""

    episodes: jax.Array
    successes: jax.Array
    return_sum: jax.Array
    length_sum: jax.Array
    updates: jax.Array
    loss_sum: jax.Array
    q_sum: jax.Array
    td_abs_sum: jax.Array
    grad_norm_sum: jax.Array

    @classmethod
    def zeros(cls) -> ChunkStats:
        return cls(*(jnp.zeros((), jnp.float32) for _ in range(9)))

    def count_episode(
        self, done: jax.Array, success: jax.Array, episode_return: jax.Array, length: jax.Array
    ) -> ChunkStats:
        """Add an episode's totals where ``done`` (a training episode just ended)."""
        return self.replace(
            episodes=self.episodes + done,
            successes=self.successes + (done & success),
            return_sum=self.return_sum + jnp.where(done, episode_return, 0.0),
            length_sum=self.length_sum + jnp.where(done, length, 0),
        )


def _extras(setup: Setup, state: TrainState, label: jax.Array, u_next: jax.Array) -> dict:
    extras = {"rm": state.context, "u": state.rm_state, "next_u": u_next}
    if setup.config.abstract_state and setup.config.abstract_state_kind == "labels":
        extras |= {"label": state.label, "next_label": label}
    return extras


def env_step(setup: Setup, contexts: ContextArrays, state: TrainState, stats: ChunkStats):
    """One acting step of one seed: act, step, label, RM, store. Returns ``(state, stats,
    done, reset_key)``: where ``done``, ``episodes.start_episodes`` with ``reset_key`` starts
    the next episode (the state keeps the finished one's last env state until then)."""
    config = setup.config
    key, act_key, env_key, reset_key = jax.random.split(state.key, 4)
    inputs = agent_inputs(setup, contexts, state.obs, state.context, state.rm_state,
                          state.label, state.embeddings)  # fmt: skip
    action = dqn.act(act_key, state.agent.params, setup.network, inputs, state.step, config.agent)
    params = take(contexts.params, state.context)
    obs, env_state, reward, terminated, truncated, info = setup.env.step(
        env_key, state.env_state, action, params
    )
    label, u_next, rm_reward, shaped, rm_done = rm_transition(
        setup, contexts, env_state, state.context, state.rm_state
    )
    # A terminal RM state ends the episode too (the reward-machines convention); in the
    # Multi-Taxi settings it coincides with the env's objective.
    terminated = terminated | rm_done
    task_reward = task_reward_of(setup, reward, rm_reward)
    transition = buffer.Transition(
        obs=state.obs, action=action, next_obs=obs, terminated=terminated,
        reward=shaped if config.reward_shaping else task_reward,  # the original used 0 here
        truncated=truncated, extras=_extras(setup, state, label, u_next),
    )  # fmt: skip
    episode_return = state.episode_return + task_reward
    done = terminated | truncated
    success = setup.task.success(info, rm_reward, rm_done)
    stats = stats.count_episode(done, success, episode_return, state.episode_length + 1)
    state = state.replace(
        buffer=buffer.add(state.buffer, transition), env_state=env_state, obs=obs,
        rm_state=u_next, label=label, key=key,
        episode_return=jnp.where(done, 0.0, episode_return),
        episode_length=jnp.where(done, 0, state.episode_length + 1),
    )  # fmt: skip
    return state, stats, done, reset_key


def _episode(state: TrainState) -> tuple[Any, ...]:
    return state.obs, state.env_state, state.context, state.rm_state, state.label


def make_inputs_fn(
    setup: Setup, contexts: ContextArrays, dropout_key: jax.Array, target_embed: Any,
    target_nodes: jax.Array | None = None,
) -> dqn.InputsFn:  # fmt: skip
    """The ``inputs_fn`` of one update: the GNN runs once over the bank, rows are gathered
    by (rm id, u) and (rm id, u'). The online GNN runs with dropout. The target's (called
    with ``target_embed`` itself) is deterministic, as SB3 keeps its target in eval mode, and
    its node embeddings ``target_nodes``, when given, are reused: they change only when the
    target is copied."""

    def inputs_fn(embed: Any, batch: buffer.Transition) -> tuple[dqn.Inputs, dqn.Inputs]:
        extras, nodes = batch.extras, None
        if setup.encoder is not None and embed is target_embed and target_nodes is not None:
            nodes = target_nodes
        elif setup.encoder is not None:
            key = None if embed is target_embed else dropout_key
            nodes = encode_bank(setup, contexts.graphs, embed, key)
        now = agent_inputs(setup, contexts, batch.obs, extras["rm"], extras["u"],
                           extras.get("label"), nodes)  # fmt: skip
        after = agent_inputs(setup, contexts, batch.next_obs, extras["rm"], extras["next_u"],
                             extras.get("next_label"), nodes)  # fmt: skip
        return now, after

    return inputs_fn


def learn(setup: Setup, contexts: ContextArrays, state: TrainState, stats: ChunkStats):
    """One DQN update of one seed, then the acting embeddings recomputed once."""
    config = setup.config.agent
    key, sample_key, dropout_key = jax.random.split(state.key, 3)
    batch = buffer.sample(state.buffer, sample_key, config.batch_size)
    target = state.agent.target_params.embed
    inputs_fn = make_inputs_fn(setup, contexts, dropout_key, target, state.target_embeddings)
    agent, metrics = dqn.update(state.agent, batch, setup.network, config, inputs_fn)
    embeddings = state.embeddings
    if setup.encoder is not None:
        embeddings = encode_bank(setup, contexts.graphs, agent.params.embed)
    stats = stats.replace(
        updates=stats.updates + 1,
        loss_sum=stats.loss_sum + metrics["loss"],
        q_sum=stats.q_sum + metrics["q_mean"],
        td_abs_sum=stats.td_abs_sum + metrics["td_abs_mean"],
        grad_norm_sum=stats.grad_norm_sum + metrics["grad_norm"],
    )
    return state.replace(agent=agent, embeddings=embeddings, key=key), stats


def state_axes(state: TrainState) -> TrainState:
    """``vmap`` axes of a TrainState: 0 everywhere but the shared ``step``."""
    return jax.tree.map(lambda _: 0, state).replace(step=None)


def init_state(
    setup: Setup, contexts: ContextArrays, key: jax.Array, embed_params: Any = None
) -> TrainState:
    """A fresh run of one seed: agent, empty buffer, first episode (``step`` 0)."""
    net_key, gnn_key, episode_key, key = jax.random.split(key, 4)
    obs, env_state, context, u, label = new_episode(setup, contexts, episode_key)
    embeddings = None
    if setup.encoder is not None:
        if embed_params is None:
            embed_params = setup.encoder.init(gnn_key, contexts.graphs, method="encode_nodes")
        embeddings = encode_bank(setup, contexts.graphs, embed_params)
    inputs = agent_inputs(setup, contexts, obs, context, u, label, embeddings)
    agent = dqn.init(net_key, setup.network, setup.config.agent, inputs, embed_params)
    example = buffer.Transition(obs, jnp.int32(0), jnp.float32(0), obs, jnp.bool_(False),
                                jnp.bool_(False), {"rm": context, "u": u, "next_u": u})  # fmt: skip
    state = TrainState(
        agent=agent, buffer=buffer.init(example, 1), env_state=env_state, obs=obs,
        context=context, rm_state=u, label=label, episode_return=jnp.float32(0),
        episode_length=jnp.int32(0), embeddings=embeddings, target_embeddings=embeddings,
        key=key, step=jnp.int32(0),
    )  # fmt: skip
    example = example.replace(extras=_extras(setup, state, label, u))
    return state.replace(buffer=buffer.init(example, setup.config.agent.buffer_size))


@dataclass(eq=False)
class Trainer:
    """The jitted programs of one setup: ``init(keys)`` and ``chunk(state)``.

    ``traces`` counts how often each program was traced (a retrace would recompile)."""

    setup: Setup
    contexts: ContextArrays

    def __post_init__(self) -> None:
        self.traces: collections.Counter[str] = collections.Counter()
        unroll_threefry_on_cpu()  # same bits, no rolled loop (rmgeco.prng_cpu)
        config = self.setup.config
        shape = jax.eval_shape(lambda k: init_state(self.setup, self.contexts, k),
                               jax.random.key(0))  # fmt: skip
        axes = self._axes = state_axes(shape)
        self.devices = jax.local_device_count()
        self.sharded = self.devices > 1
        self.num_run_seeds = run_seeds(config.num_seeds)
        init = seed_parallel(self._init_batch, (None, 0, None), axes, self.num_run_seeds)
        chunk = seed_parallel(self._chunk_batch, (None, axes), (axes, 0), self.num_run_seeds)
        self._init = jax.jit(init)
        refresh = seed_parallel(self._refresh_batch, (None, axes), axes, self.num_run_seeds)
        self._refresh = jax.jit(refresh)
        self._chunk = jax.jit(chunk, donate_argnums=1)

    def init(self, keys: jax.Array, embed_params: Any = None) -> TrainState:
        """Fresh runs, one per key, padded to ``num_run_seeds`` (:func:`pad_seeds`);
        ``embed_params`` (shared) seeds the GNN, e.g. pretrained."""
        return self._init(self.contexts, pad_seeds(keys, self.num_run_seeds), embed_params)

    def compile_chunk(self, state: TrainState) -> Callable[[TrainState], Any]:
        """The chunk program compiled ahead of time for states like ``state`` (to time the
        compilation apart); call it like :meth:`chunk`."""
        compiled = self._chunk.lower(self.contexts, state).compile()
        return lambda s: compiled(self.contexts, s)

    def refresh_embeddings(self, state: TrainState) -> TrainState:
        """The acting and target node embeddings recomputed from the state's GNN parameters
        (after parameters were put into a state from outside, e.g. for transfer)."""
        if self.setup.encoder is None:
            return state
        return self._refresh(self.contexts, state)

    def _refresh_batch(self, contexts: ContextArrays, state: TrainState) -> TrainState:
        encode = jax.vmap(lambda p: encode_bank(self.setup, contexts.graphs, p))
        return state.replace(embeddings=encode(state.agent.params.embed),
                             target_embeddings=encode(state.agent.target_params.embed))  # fmt: skip

    def chunk(self, state: TrainState) -> tuple[TrainState, ChunkStats]:
        """``eval_interval`` more steps of every seed; ``state`` is donated (consumed)."""
        return self._chunk(self.contexts, state)

    def _init_batch(self, contexts: ContextArrays, keys: jax.Array, embed: Any) -> TrainState:
        self.traces["init"] += 1
        init = lambda key: init_state(self.setup, contexts, key, embed)  # noqa: E731
        return jax.vmap(init, out_axes=self._axes)(keys)

    def _chunk_batch(self, contexts: ContextArrays, state: TrainState):
        self.traces["chunk"] += 1
        setup, axes = self.setup, state_axes(state)
        acting = jax.vmap(lambda s, st: env_step(setup, contexts, s, st), (axes, 0),
                          (axes, 0, 0, 0))  # fmt: skip
        starting = jax.vmap(lambda e, d, k: start_episodes(setup, contexts, e, d, k))
        updating = jax.vmap(lambda s, st: learn(setup, contexts, s, st), (axes, 0), (axes, 0))

        def refresh(state: TrainState) -> TrainState:
            target = jax.vmap(lambda p: encode_bank(setup, contexts.graphs, p))
            return state.replace(target_embeddings=target(state.agent.target_params.embed))

        def learning(state: TrainState, stats: ChunkStats) -> tuple[TrainState, ChunkStats]:
            state, stats = updating(state, stats)
            if setup.encoder is None:
                return state, stats
            # The seeds share the schedule, so seed 0's update count is everyone's: a real
            # branch, taken when the update has just copied the target.
            copied = state.agent.updates[0] % dqn.target_period(setup.config.agent) == 0
            return jax.lax.cond(copied, refresh, lambda s: s, state), stats

        def body(carry: tuple[TrainState, ChunkStats], _: Any):
            state, stats, done, reset_keys = acting(*carry)
            # A reset is as dear as a step: run it only when some seed of this device has
            # finished an episode (a real branch; the keys are drawn either way, so the
            # run is the same as resetting every step and selecting).
            episode = jax.lax.cond(
                done.any(), starting, lambda e, *_: e, _episode(state), done, reset_keys
            )
            obs, env_state, context, u, label = episode
            state = state.replace(obs=obs, env_state=env_state, context=context, rm_state=u,
                                  label=label, step=state.step + 1)  # fmt: skip
            # `step` is shared by the seeds, so this is a real branch, not a select.
            update = dqn.is_update_step(setup.config.agent, state.step)
            return jax.lax.cond(update, learning, lambda *c: c, state, stats), None

        num_seeds = jax.tree.leaves(state.key)[0].shape[0]
        stats = jax.vmap(lambda _: ChunkStats.zeros())(jnp.arange(num_seeds))
        carry, _ = jax.lax.scan(body, (state, stats), length=setup.config.eval_interval)
        return carry
