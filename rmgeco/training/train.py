"""The jitted, chunked training loop (Algorithm 1 of the paper), many seeds at once.

One run is a pure function of a PRNG key: ``Trainer.init(keys)`` then ``Trainer.chunk``
repeatedly, each a ``lax.scan`` over ``eval_interval`` steps under ``jit``. Seeds are a
leading axis of every :class:`TrainState` leaf except ``step``, which all seeds share and
which stays unbatched so that the update schedule's ``lax.cond`` is a real branch. With more
than one local device, the seed axis is split over them with ``jax.shard_map`` (no
communication: each device runs its seeds). When the devices do not divide ``num_seeds``
(the paper's 15 seeds on 2 devices), the run is padded with copies of the last seed's key
(:func:`run_seeds`): those copies repeat that seed bit for bit and are dropped from results.

Each step of each seed: the algorithm's action on ``Inputs(obs, [AS], [GECO embedding])``
-> ``env.step`` -> labels of the next state -> RM step -> learning reward (the env's, or with
RS the shaped RM reward, times ``TrainConfig.learning_reward_scale``) -> the algorithm's
``observe`` (with CRM, the step's counterfactual batch: :mod:`rmgeco.training.counterfactual`);
on the algorithm's schedule an ``update`` whose ``featurize`` runs the GNN once over the
context set's RM bank; on episode end a new context is drawn uniformly, the env reset and
the RM started from the first label (:mod:`rmgeco.training.episodes`). An algorithm with
``num_envs`` steps that many envs per seed side by side (PQN). :func:`env_step` and
:func:`learn` are one seed's acting step and update, the two pieces a chunk repeats
(``rmgeco.bench.roofline`` counts their FLOPs). The algorithms: ``docs/algorithms.md``.
"""

from __future__ import annotations

import collections
import copy
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.algorithms import replay_buffer as buffer
from rmgeco.algorithms.inputs import Inputs
from rmgeco.prng_cpu import unroll_threefry_on_cpu
from rmgeco.training.counterfactual import counterfactuals
from rmgeco.training.episodes import (
    new_episode,
    rm_transition,
    start_episodes,
    take,
    task_reward_of,
)
from rmgeco.training.memory import check_fits
from rmgeco.training.pretrained import pretrained_params
from rmgeco.training.recent import RecentEpisodes
from rmgeco.training.seeds import pad_seeds, run_seeds, seed_keys, seed_parallel
from rmgeco.training.setup import (
    ContextArrays,
    Setup,
    agent_inputs,
    encode_bank,
    encode_rows,
    same_shapes,
)
from rmgeco.training.train_config import TrainConfig

__all__ = [
    "ChunkStats", "Setup", "TrainConfig", "TrainState", "Trainer", "env_step", "init_state",
    "learn", "pad_seeds", "run_seeds", "seed_keys", "seed_parallel",
]  # fmt: skip


class TrainState(struct.PyTreeNode):
    """Everything a run carries between steps; leaves have a leading seed axis but ``step``.
    With an algorithm that runs several envs per seed (``num_envs``), the episode fields
    (env_state to episode_length) have an env axis after the seed axis."""

    agent: Any  # the algorithm's state: parameters, optimizer, replay buffer or rollout
    env_state: Any
    obs: Any
    context: jax.Array  # int32: the episode's context index (= its RM id)
    rm_state: jax.Array  # int32: the current RM state u
    label: jax.Array  # bool[P]: the current env state's propositions
    episode_return: jax.Array  # float32: the task's (unshaped) return so far
    episode_length: jax.Array  # int32
    embeddings: jax.Array | None  # float32[C, N, D]: the online GNN's, for acting ("bank")
    target_embeddings: jax.Array | None  # float32[C, N, D]: of the algorithm's target_params
    key: jax.Array
    step: jax.Array  # int32[]: env steps taken per seed, all its envs (shared, unbatched)
    recent: RecentEpisodes | None = None  # the last training episodes (recent_episodes > 0)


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
        """Add the totals of the episodes that just ended (``done``; any env axis summed)."""
        return self.replace(
            episodes=self.episodes + jnp.sum(done),
            successes=self.successes + jnp.sum(done & success),
            return_sum=self.return_sum + jnp.sum(jnp.where(done, episode_return, 0.0)),
            length_sum=self.length_sum + jnp.sum(jnp.where(done, length, 0)),
        )


def over_envs(setup: Setup, fn: Callable) -> Callable:
    """``fn`` of one env, mapped over the seed's envs when the algorithm runs several."""
    return fn if setup.algorithm.num_envs is None else jax.vmap(fn)


def env_keys(setup: Setup, key: jax.Array) -> jax.Array:
    """``key`` for one env, or one key per env when the algorithm runs several."""
    count = setup.algorithm.num_envs
    return key if count is None else jax.random.split(key, count)


def steps_per_iteration(setup: Setup) -> int:
    """Env steps one loop iteration takes per seed (its envs)."""
    return setup.algorithm.num_envs or 1


def _extras(setup: Setup, context, u, label, u_next, next_label) -> dict:
    extras = {"rm": context, "u": u, "next_u": u_next}
    if setup.config.abstract_state and setup.config.abstract_state_kind == "labels":
        extras |= {"label": label, "next_label": next_label}
    return extras


def _world_step(
    setup: Setup, contexts: ContextArrays, key: jax.Array, env_state: Any, obs: Any,
    action: jax.Array, context: jax.Array, u: jax.Array, label: jax.Array,
) -> tuple[Any, ...]:  # fmt: skip
    """One env's step, labels and RM step: ``(transition, experience, env_state, label,
    u', task reward, success)``; the experience is the transition, or with CRM its
    counterfactual batch (:mod:`rmgeco.training.counterfactual`)."""
    config = setup.config
    params = take(contexts.params, context)
    next_obs, env_state, reward, terminated, truncated, info = setup.env.step(
        key, env_state, action, params
    )
    next_label, u_next, rm_reward, shaped, rm_done = rm_transition(
        setup, contexts, env_state, context, u
    )
    # A terminal RM state ends the episode too (the reward-machines convention); in the
    # Multi-Taxi settings it coincides with the env's objective.
    env_terminated, terminated = terminated, terminated | rm_done
    task_reward = task_reward_of(setup, reward, rm_reward)
    learning = shaped if config.reward_shaping else task_reward  # the original used 0 here
    transition = buffer.Transition(
        obs=obs, action=action, next_obs=next_obs, terminated=terminated,
        reward=learning * config.learning_reward_scale, truncated=truncated,
        extras=_extras(setup, context, u, label, u_next, next_label),
    )  # fmt: skip
    experience = transition
    if config.counterfactual_batch:
        experience = counterfactuals(setup, contexts, transition, context, next_label, reward,
                                     env_terminated)  # fmt: skip
    success = setup.task.success(info, rm_reward, rm_done)
    return transition, experience, env_state, next_label, u_next, task_reward, success


def env_step(setup: Setup, contexts: ContextArrays, state: TrainState, stats: ChunkStats):
    """One acting step of one seed (all its envs): act, step, label, RM, observe. Returns
    ``(state, stats, done, reset_key)``: where ``done``, ``episodes.start_episodes`` with
    ``reset_key`` starts the next episode (the state keeps the finished one's last env
    state until then)."""
    algorithm = setup.algorithm
    key, act_key, env_key, reset_key = jax.random.split(state.key, 4)
    embeddings = state.embeddings
    if setup.encoder is not None and setup.config.gnn_encode == "rows":  # this step's machines
        embed = algorithm.params(state.agent).embed
        embeddings = encode_rows(setup, contexts.graphs, embed, state.context)
    inputs = agent_inputs(setup, contexts, state.obs, state.context, state.rm_state,
                          state.label, embeddings)  # fmt: skip
    action, agent = algorithm.act(act_key, state.agent, setup.network, inputs, state.step)
    world = over_envs(setup, lambda *a: _world_step(setup, contexts, *a))
    transition, experience, env_state, label, u_next, task_reward, success = world(
        env_keys(setup, env_key), state.env_state, state.obs, action, state.context,
        state.rm_state, state.label,
    )  # fmt: skip
    episode_return = state.episode_return + task_reward
    done = transition.terminated | transition.truncated
    length = state.episode_length + 1
    stats = stats.count_episode(done, success, episode_return, length)
    if state.recent is not None:
        rate = episode_return / length.astype(jnp.float32)
        state = state.replace(recent=state.recent.record(done, state.context, rate))
    state = state.replace(
        agent=algorithm.observe(agent, experience), env_state=env_state,
        obs=transition.next_obs, rm_state=u_next, label=label, key=key,
        episode_return=jnp.where(done, 0.0, episode_return),
        episode_length=jnp.where(done, 0, length),
    )  # fmt: skip
    return state, stats, done, reset_key


def _episode(state: TrainState) -> tuple[Any, ...]:
    return state.obs, state.env_state, state.context, state.rm_state, state.label


@dataclass(frozen=True, eq=False)
class Featurizer:
    """Stored experience as network inputs, for one update of one seed (the algorithms'
    ``featurize``, :data:`rmgeco.algorithms.protocol.Featurize`): the GNN runs once over the
    bank, rows are gathered by (rm id, u) and (rm id, u')."""

    setup: Setup
    contexts: ContextArrays
    target_nodes: jax.Array | None = None
    """The cached node embeddings of the algorithm's target parameters (GECO only)."""

    def __call__(
        self, embed: Any, batch: buffer.Transition, dropout_key: jax.Array | None = None,
        nodes: jax.Array | None = None,
    ) -> tuple[Inputs, Inputs]:  # fmt: skip
        setup, contexts, extras = self.setup, self.contexts, batch.extras
        if setup.encoder is not None and nodes is None and setup.config.gnn_encode == "rows":
            nodes = encode_rows(setup, contexts.graphs, embed, extras["rm"], dropout_key)
        elif setup.encoder is not None and nodes is None:
            nodes = encode_bank(setup, contexts.graphs, embed, dropout_key)
        now = agent_inputs(setup, contexts, batch.obs, extras["rm"], extras["u"],
                           extras.get("label"), nodes)  # fmt: skip
        after = agent_inputs(setup, contexts, batch.next_obs, extras["rm"], extras["next_u"],
                             extras.get("next_label"), nodes)  # fmt: skip
        return now, after


def learn(setup: Setup, contexts: ContextArrays, state: TrainState, stats: ChunkStats):
    """One update of one seed, then the acting embeddings recomputed once."""
    algorithm = setup.algorithm
    key, sample_key, dropout_key = jax.random.split(state.key, 3)
    featurize = Featurizer(setup, contexts, state.target_embeddings)
    agent, metrics = algorithm.update((sample_key, dropout_key), state.agent, setup.network,
                                      featurize)  # fmt: skip
    embeddings = state.embeddings
    if setup.encoder is not None and setup.config.gnn_encode == "bank":  # "rows": at acting
        embeddings = encode_bank(setup, contexts.graphs, algorithm.params(agent).embed)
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
    starting = over_envs(setup, lambda k: new_episode(setup, contexts, k))
    obs, env_state, context, u, label = starting(env_keys(setup, episode_key))
    embeddings = None
    if setup.encoder is not None:
        if embed_params is None:
            embed_params = setup.encoder.init(gnn_key, contexts.graphs, method="encode_nodes")
        embeddings = encode_bank(setup, contexts.graphs, embed_params)
    inputs = agent_inputs(setup, contexts, obs, context, u, label, embeddings)
    one = (lambda tree: tree) if setup.algorithm.num_envs is None else _first_env
    obs0, context0, u0, label0 = one((obs, context, u, label))
    example = buffer.Transition(
        obs0, jnp.int32(0), jnp.float32(0), obs0, jnp.bool_(False), jnp.bool_(False),
        _extras(setup, context0, u0, label0, u0, label0),
    )  # fmt: skip
    if setup.config.counterfactual_batch:
        example = counterfactuals(setup, contexts, example, context0, label0, jnp.float32(0),
                                  jnp.bool_(False))  # fmt: skip
    agent = setup.algorithm.init(net_key, setup.network, inputs, example, embed_params)
    zeros = jnp.zeros_like(jnp.asarray(context))
    return TrainState(
        agent=agent, env_state=env_state, obs=obs, context=context, rm_state=u, label=label,
        episode_return=zeros.astype(jnp.float32), episode_length=zeros.astype(jnp.int32),
        embeddings=embeddings, key=key, step=jnp.int32(0),
        target_embeddings=None if setup.algorithm.target_params(agent) is None else embeddings,
        recent=RecentEpisodes.empty(setup.config.recent_episodes, contexts.num_contexts)
        if setup.config.recent_episodes else None,
    )  # fmt: skip


def _first_env(tree: Any) -> Any:
    return jax.tree.map(lambda leaf: leaf[0], tree)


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
        # Contexts shared by the seeds (axis None), or each seed's own (ContextArrays.per_seed).
        self._c = c = 0 if self.contexts.per_seed else None
        one = take(self.contexts, 0) if self.contexts.per_seed else self.contexts
        shape = jax.eval_shape(lambda k: init_state(self.setup, one, k), jax.random.key(0))
        axes = self._axes = state_axes(shape)
        self.devices = jax.local_device_count()
        self.sharded = self.devices > 1
        self.num_run_seeds = run_seeds(config.num_seeds)
        check_fits(shape, self.num_run_seeds)  # before any buffer is allocated
        init = seed_parallel(self._init_batch, (c, 0, None), axes, self.num_run_seeds)
        chunk = seed_parallel(self._chunk_batch, (c, axes), (axes, 0), self.num_run_seeds)
        self._init = jax.jit(init)
        refresh = seed_parallel(self._refresh_batch, (c, axes), axes, self.num_run_seeds)
        self._refresh = jax.jit(refresh)
        self._chunk = jax.jit(chunk, donate_argnums=1)

    def on(self, contexts: ContextArrays) -> Trainer:
        """The same programs on other contexts of the same shapes (another run of a study
        padded to its shapes): nothing is traced or compiled again."""
        if not same_shapes(contexts, self.contexts):
            raise ValueError("Trainer.on: the contexts differ in structure or shapes")
        other = copy.copy(self)
        other.contexts = contexts
        return other

    def init(self, keys: jax.Array, embed_params: Any = None) -> TrainState:
        """Fresh runs, one per key, padded to ``num_run_seeds`` (:func:`pad_seeds`);
        ``embed_params`` (shared) seeds the GNN; by default the config's pretrained encoder
        (``gnn_encoder``), if any, else a fresh initialisation per seed."""
        if embed_params is None:
            embed_params = pretrained_params(self.setup.config, self.setup.encoder,
                                             self.contexts.graphs)  # fmt: skip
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
        algorithm = self.setup.algorithm
        encode = jax.vmap(lambda c, p: encode_bank(self.setup, c.graphs, p), (self._c, 0))
        state = state.replace(embeddings=encode(contexts, algorithm.params(state.agent).embed))
        target = algorithm.target_params(state.agent)
        if target is None:
            return state
        return state.replace(target_embeddings=encode(contexts, target.embed))

    def chunk(self, state: TrainState) -> tuple[TrainState, ChunkStats]:
        """``eval_interval`` more steps of every seed; ``state`` is donated (consumed)."""
        return self._chunk(self.contexts, state)

    def _init_batch(self, contexts: ContextArrays, keys: jax.Array, embed: Any) -> TrainState:
        self.traces["init"] += 1
        init = lambda c, key: init_state(self.setup, c, key, embed)  # noqa: E731
        return jax.vmap(init, (self._c, 0), self._axes)(contexts, keys)

    def _chunk_batch(self, contexts: ContextArrays, state: TrainState):
        self.traces["chunk"] += 1
        setup, axes, algorithm, c = self.setup, state_axes(state), self.setup.algorithm, self._c
        acting = functools.partial(jax.vmap(lambda cs, s, st: env_step(setup, cs, s, st),
                                            (c, axes, 0), (axes, 0, 0, 0)), contexts)  # fmt: skip

        def start(cs: ContextArrays, going: Any, done: jax.Array, key: jax.Array) -> Any:
            one_env = lambda e, d, k: start_episodes(setup, cs, e, d, k)  # noqa: E731
            return over_envs(setup, one_env)(going, done, env_keys(setup, key))

        starting = functools.partial(jax.vmap(start, (c, 0, 0, 0)), contexts)
        updating = functools.partial(jax.vmap(lambda cs, s, st: learn(setup, cs, s, st),
                                              (c, axes, 0), (axes, 0)), contexts)  # fmt: skip

        def refresh(state: TrainState) -> TrainState:
            target = jax.vmap(lambda cs, p: encode_bank(setup, cs.graphs, p), (c, 0))
            params = algorithm.target_params(state.agent)
            assert params is not None  # only called when the algorithm has a target
            return state.replace(target_embeddings=target(contexts, params.embed))

        def learning(state: TrainState, stats: ChunkStats) -> tuple[TrainState, ChunkStats]:
            state, stats = updating(state, stats)
            if setup.encoder is None or state.target_embeddings is None:
                return state, stats
            # The seeds share the schedule, so seed 0's is everyone's: a real branch, taken
            # when the update has just changed the target.
            changed = jax.vmap(algorithm.target_changed)(state.agent)[0]
            return jax.lax.cond(changed, refresh, lambda s: s, state), stats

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
                                  label=label, step=state.step + steps_per_iteration(setup))  # fmt: skip
            # `step` is shared by the seeds, so this is a real branch, not a select.
            update = algorithm.is_update_step(state.step)
            return jax.lax.cond(update, learning, lambda *c: c, state, stats), None

        num_seeds = jax.tree.leaves(state.key)[0].shape[0]
        stats = jax.vmap(lambda _: ChunkStats.zeros())(jnp.arange(num_seeds))
        length = setup.config.eval_interval // steps_per_iteration(setup)
        carry, _ = jax.lax.scan(body, (state, stats), length=length)
        return carry
