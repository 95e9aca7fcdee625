"""Protocol checks at setup: a task or context set that breaks the interfaces fails here,
with an error that names the mismatch, before anything compiles or trains.

:func:`check_task` checks what a Task object declares; :func:`check_contexts` traces the
env, the labelling function and the success signal on one context's params (``jax.eval_shape``:
nothing runs) and checks every machine's propositions against the task's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.environment import Environment
from rmgeco.core.task import Task


class ProtocolError(ValueError):
    """A task, environment or context that does not follow rmgeco's interfaces."""


def check_task(task: Task) -> None:
    """The declared parts: name, environment methods, propositions, reward source."""
    name = getattr(task, "name", None)
    if not isinstance(name, str) or not name:
        raise ProtocolError(f"task {task!r}: `name` must be a non-empty string, got {name!r}")
    for attribute in ("env", "propositions", "reward_source", "labels", "context", "success",
                      "return_bounds"):  # fmt: skip
        if not hasattr(task, attribute):
            raise ProtocolError(f"task {name!r} has no `{attribute}` (see rmgeco.core.task.Task)")
    env = task.env
    if not isinstance(env, Environment):
        raise ProtocolError(
            f"task {name!r}: env {type(env).__name__} lacks num_actions / reset / step / "
            "max_steps (see rmgeco.core.environment.Environment)"
        )
    actions = env.num_actions
    if not isinstance(actions, int | np.integer) or actions < 1:
        raise ProtocolError(f"task {name!r}: env.num_actions={actions!r}, need an int >= 1")
    props = task.propositions
    if not isinstance(props, tuple) or not all(isinstance(p, str) and p for p in props):
        raise ProtocolError(f"task {name!r}: propositions {props!r}, need a tuple of names")
    if len(set(props)) < len(props):
        raise ProtocolError(f"task {name!r}: propositions {props} name one twice")
    if task.reward_source not in ("env", "rm"):
        raise ProtocolError(
            f"task {name!r}: reward_source {task.reward_source!r}; allowed: 'env', 'rm'"
        )


def _scalar(what: str, value: Any, kinds: tuple[str, ...]) -> None:
    shape, dtype = tuple(value.shape), jnp.dtype(value.dtype)
    if shape != () or dtype.kind not in kinds:
        raise ProtocolError(f"{what} is {dtype}{list(shape)}, need a scalar of kind {kinds}")


def _trace(task: Task, params: Any) -> None:
    env, name = task.env, task.name
    key, action = jax.random.key(0), jnp.int32(0)
    try:
        obs, state = jax.eval_shape(env.reset, key, params)
        out = jax.eval_shape(env.step, key, state, action, params)
    except Exception as error:  # any tracing failure is the env's, named here
        raise ProtocolError(
            f"task {name!r}: env reset/step do not trace under jit: {error}"
        ) from error
    step_obs, _, reward, terminated, truncated, info = out
    if str(jax.tree.structure(step_obs)) != str(jax.tree.structure(obs)) or any(
        a.shape != b.shape or a.dtype != b.dtype
        for a, b in zip(jax.tree.leaves(step_obs), jax.tree.leaves(obs), strict=True)
    ):
        raise ProtocolError(
            f"task {name!r}: step's observation {step_obs} differs from reset's {obs}"
        )
    _scalar(f"task {name!r}: step's reward", reward, ("f",))
    _scalar(f"task {name!r}: step's terminated", terminated, ("b",))
    _scalar(f"task {name!r}: step's truncated", truncated, ("b",))
    try:
        labels = jax.eval_shape(jax.jit(task.labels), state, params)
    except Exception as error:
        raise ProtocolError(
            f"task {name!r}: labels(state, params) does not trace under jit: {error}"
        ) from error
    if tuple(labels.shape) != (len(task.propositions),) or labels.dtype != jnp.bool_:
        raise ProtocolError(
            f"task {name!r}: labels give {labels.dtype}{list(labels.shape)}, need "
            f"bool[{len(task.propositions)}] (one per proposition: {', '.join(task.propositions)})"
        )
    success = jax.eval_shape(task.success, info, jnp.float32(0), jnp.bool_(False))
    _scalar(f"task {name!r}: success(info, rm_reward, rm_done)", success, ("b",))
    horizon = jax.eval_shape(env.max_steps, params)
    _scalar(f"task {name!r}: env.max_steps(params)", horizon, ("i", "u"))


def check_contexts(task: Task, contexts: Sequence[Context]) -> None:
    """Every context's machine reads the task's propositions; the env, labels and success
    trace on the first context's params with the shapes the loop needs."""
    if not contexts:
        raise ProtocolError(f"task {task.name!r}: no contexts")
    for i, context in enumerate(contexts):
        props = context.machine.propositions
        if props != task.propositions:
            missing = sorted(set(task.propositions) - set(props))
            extra = sorted(set(props) - set(task.propositions))
            raise ProtocolError(
                f"task {task.name!r}, context {i}: the reward machine's propositions {props} "
                f"are not the task's {task.propositions} (missing {missing}, extra {extra}, "
                "or another order)"
            )
    _trace(task, contexts[0].params)
