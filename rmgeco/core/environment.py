"""The environment interface: a single-agent world as pure functions, in the gymnax style.

An :class:`Environment` object holds only static configuration (what fixes array shapes).
Everything a context changes is its ``params``, a pytree: a batch of contexts is a batched
``params``, so one compiled program serves every context of a set, and the training loop
picks an episode's context by indexing it. ``reset`` and ``step`` are pure and jittable;
randomness comes only from the ``key`` argument.

What the training loop needs, and nothing more:

- ``num_actions``: actions are ``int32`` scalars in ``[0, num_actions)``;
- ``reset(key, params) -> (obs, state)``;
- ``step(key, state, action, params) -> (obs, state, reward, terminated, truncated, info)``
  with a float32 scalar reward, bool scalars, and ``info`` a dict of arrays (the task reads
  its success signal from it). A time limit is a truncation (Gymnasium's semantics): the
  loop bootstraps from the next state there;
- ``max_steps(params) -> int32``: the episode's step limit in that context (evaluation runs
  that long at most).

The observation is any pytree of arrays; its shapes are the same in every context
(:func:`observation_spec` reads them without running the env). An env whose observation is
an int vector of bounded entries may say so with an ``observation_sizes`` attribute (entry i
in ``[0, sizes[i])``): tabular algorithms need it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import jax

Observation = Any
"""A pytree of arrays (an int vector, an image, or a dict of them)."""


@runtime_checkable
class Environment(Protocol):
    """A single-agent environment: static config in the object, a context in ``params``."""

    @property
    def num_actions(self) -> int:
        """Actions are ``int32`` in ``[0, num_actions)``."""
        ...

    def reset(self, key: jax.Array, params: Any) -> tuple[Observation, Any]:
        """A new episode in the context ``params``: ``(obs, state)``."""
        ...

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any
    ) -> tuple[Observation, Any, jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """One step: ``(obs, state, reward, terminated, truncated, info)``."""
        ...

    def max_steps(self, params: Any) -> jax.Array:
        """The episode's step limit in the context ``params`` (int32)."""
        ...


def observation_spec(env: Environment, params: Any) -> Any:
    """The observation's shapes and dtypes (a pytree of ``jax.ShapeDtypeStruct``), read by
    tracing ``reset`` (nothing runs)."""
    obs, _ = jax.eval_shape(env.reset, jax.random.key(0), params)
    return obs
