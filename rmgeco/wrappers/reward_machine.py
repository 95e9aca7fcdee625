"""A reward machine on any Gymnasium environment: :class:`RewardMachineWrapper`."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rmgeco.rm.completeness import first_gap
from rmgeco.rm.graph import RMGraph, to_graph
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials, shaped_reward

Labeller = Callable[..., Iterable[str]]
Choice = Literal["round-robin", "uniform"]
RewardMode = Literal["rm", "env+rm"]
UnknownLabels = Literal["error", "ignore"]
CHOICES: tuple[str, ...] = ("round-robin", "uniform")
CHOICE_STREAM = 0x524D
"""``choice="uniform"`` draws from ``np.random.default_rng([seed, CHOICE_STREAM])`` after a
``reset(seed=seed)`` (unseeded: from fresh entropy)."""
REWARD_MODES: tuple[str, ...] = ("rm", "env+rm")
UNKNOWN_LABELS: tuple[str, ...] = ("error", "ignore")
# A one-parameter labeller is called with the env; these names say its author meant the
# observation (which needs the two-parameter form).
_OBSERVATION_NAMES = frozenset({"obs", "observation", "observations", "o"})


def info_labels(key: str = "labels") -> Labeller:
    """A ``(obs, info)`` labeller reading the true propositions from ``info[key]`` (as
    ``rmgeco/Office-v0`` and the Multi-Taxi adapters report them)."""

    def labeller(obs: Any, info: dict[str, Any]) -> Iterable[str]:
        if key not in info:
            raise KeyError(f"the env's info has no {key!r} (keys: {sorted(info)}); pass a "
                           "labeller that computes the labels")  # fmt: skip
        return info[key]  # type: ignore[no-any-return]

    return labeller


class RewardMachineWrapper(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """A reward machine (or one per context or task) on a Gymnasium environment.

    **Description.** At every step the ``labeller`` names the propositions true in the new
    state, and the episode's machine moves on them (it ignores propositions outside its
    alphabet that another machine knows; see **Checks**). A machine is chosen per episode:
    in turn (``choice="round-robin"``, from ``first_machine``; a seeded reset restarts the
    turn), uniformly with the reset's seed (``"uniform"``, from a generator of the wrapper's
    own: the env's ``np_random`` draws what it would without the wrapper), or by
    ``env.reset(options={"rm_id": k})``. The episode starts in ``rm.start_state(label of the
    first observation)`` (the initial state for machines without state formulas).

    **Labeller.** ``labeller(env) -> set of str`` (one parameter: called with the wrapped env
    after each reset and step) or ``labeller(obs, info) -> set of str`` (two parameters);
    :func:`info_labels` reads ``info["labels"]``.

    **Actions.** The env's.

    **Observation.** ``Dict(obs=<the env's>, rm_state=Box(0, 1, [U]) one-hot of the machine
    state, rm_id=Discrete(K))`` with ``U`` the most states of any machine and ``K`` the number
    of machines; ``flatten=True`` gives one float32 ``Box`` instead, the Dict flattened by
    ``gymnasium.spaces.flatten`` (in the Dict's sorted key order ``obs``, ``rm_id``,
    ``rm_state``; a ``Discrete`` or ``MultiDiscrete`` part one-hot).

    **Rewards.** The machine's reward (``reward="rm"``) or the env's plus the machine's
    (``"env+rm"``); with ``shaping_gamma`` the machine's part is shaped,
    ``r + gamma * phi(u') - phi(u)`` with the value-iteration potentials of
    :mod:`rmgeco.rm.shaping` (``phi`` 0 at terminals).

    **Termination.** ``terminated`` when the env terminates or the machine reaches a terminal
    state; ``truncated`` as the env. The step's ``info`` adds ``rm_state`` (the new state),
    ``rm_id``, ``rm_reward`` (unshaped) and ``labels`` (sorted).

    **Counterfactual experiences** (``counterfactual=True``, CRM): ``info["crm"]`` holds the
    step as it would have been from every machine state ``u``, as arrays with a leading axis
    of length ``U`` (row ``u`` for state ``u``, the same length for every machine, so vector
    envs and buffers see one shape): ``valid`` (bool: ``u`` is a non-terminal state of the
    episode's machine; add only these rows), ``real`` (bool: the row of the state the episode
    was in, the real transition), ``obs`` and
    ``next_obs`` (the wrapped observation's structure with that leading axis: a dict of
    arrays, or ``[U, D]`` flattened), ``rm_state`` and ``next_rm_state`` (int64), ``reward``
    (float32, paid as the wrapper pays: shaped and with the env's reward as configured) and
    ``terminated`` (bool). Add the valid rows to a replay buffer in place of the real step.

    **Checks.** At construction: the labeller's signature, and that every machine has an
    edge for every label over its alphabet from every non-terminal state (a machine with
    ``no_match="self_loop"`` has; ``require_complete=False`` skips the check, for machines
    whose gaps are labels the env never gives, such as the Multi-Taxi task machines, whose
    taxi is in one sector at a time). At every reset and step: the labeller returned a set
    (or other iterable) of strings, each known to some machine (``unknown_labels="error"``,
    the default: a misspelt name would leave the machine where it is, silently;
    ``"ignore"`` drops such names).

    :meth:`graph` gives the episode's machine as the GNN sees it (:func:`rmgeco.rm.graph.to_graph`).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        labeller: Labeller,
        machines: RewardMachine | Sequence[RewardMachine],
        *,
        choice: Choice = "round-robin",
        first_machine: int = 0,
        reward: RewardMode = "rm",
        shaping_gamma: float | None = None,
        counterfactual: bool = False,
        flatten: bool = False,
        unknown_labels: UnknownLabels = "error",
        require_complete: bool = True,
    ) -> None:
        # Recorded so that gymnasium can rebuild the wrapper from env.spec (check_env does).
        gym.utils.RecordConstructorArgs.__init__(
            self, labeller=labeller, machines=machines, choice=choice,
            first_machine=first_machine, reward=reward, shaping_gamma=shaping_gamma,
            counterfactual=counterfactual, flatten=flatten, unknown_labels=unknown_labels,
            require_complete=require_complete,
        )  # fmt: skip
        super().__init__(env)
        self.machines = _machines(machines)
        if choice not in CHOICES:
            raise ValueError(f"choice={choice!r}; allowed: {', '.join(CHOICES)}")
        if reward not in REWARD_MODES:
            raise ValueError(f"reward={reward!r}; allowed: {', '.join(REWARD_MODES)}")
        if unknown_labels not in UNKNOWN_LABELS:
            raise ValueError(
                f"unknown_labels={unknown_labels!r}; allowed: {', '.join(UNKNOWN_LABELS)}"
            )
        if not isinstance(require_complete, bool):
            raise TypeError(f"require_complete={require_complete!r}; allowed: True, False")
        if require_complete:
            _check_complete(self.machines)
        if not isinstance(first_machine, int) or not 0 <= first_machine < len(self.machines):
            raise ValueError(
                f"first_machine={first_machine!r}; allowed: 0..{len(self.machines) - 1}"
            )
        self.choice, self.reward_mode, self.shaping_gamma = choice, reward, shaping_gamma
        self.counterfactual, self.flatten = counterfactual, flatten
        self._label = _labeller(labeller)
        self._phi = None if shaping_gamma is None else [
            potentials(rm, shaping_gamma) for rm in self.machines]  # fmt: skip
        self._alphabets = [frozenset(rm.propositions) for rm in self.machines]
        self._known = frozenset().union(*self._alphabets)
        self.unknown_labels = unknown_labels
        self.num_rm_states = max(rm.num_states for rm in self.machines)
        self.dict_space = spaces.Dict({
            "obs": env.observation_space,
            "rm_state": spaces.Box(0.0, 1.0, (self.num_rm_states,), np.float32),
            "rm_id": spaces.Discrete(len(self.machines)),
        })  # fmt: skip
        flat: Any = spaces.flatten_space(self.dict_space)  # a Box for a Dict of these
        self.observation_space = (
            spaces.Box(flat.low.astype(np.float32), flat.high.astype(np.float32), dtype=np.float32)
            if flatten else self.dict_space
        )  # fmt: skip
        self._first_machine = self._next_machine = first_machine
        # choice="uniform" draws from a generator of its own: the wrapped env's np_random
        # (what self.np_random would give) keeps the stream it has without the wrapper.
        self._choice_rng = np.random.default_rng()
        self.rm_id = first_machine
        self.rm_state: int | None = None
        self._env_obs: Any = None

    @property
    def machine(self) -> RewardMachine:
        """The episode's machine."""
        return self.machines[self.rm_id]

    def graph(self, gamma: float | None = None) -> RMGraph:
        """The episode's machine as an :class:`RMGraph` (shaped-reward column with ``gamma``,
        default the wrapper's shaping discount or 0.9)."""
        return to_graph(self.machine, gamma or self.shaping_gamma or 0.9)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        options = dict(options or {})
        chosen = options.pop("rm_id", None)
        obs, info = self.env.reset(seed=seed, options=options or None)
        if chosen is not None:
            if isinstance(chosen, bool) or not isinstance(chosen, int | np.integer) or not (
                    0 <= chosen < len(self.machines)):  # fmt: skip
                raise ValueError(f"options rm_id={chosen!r}; allowed: 0..{len(self.machines) - 1}")
            self.rm_id = int(chosen)
        elif self.choice == "uniform":
            if seed is not None:  # [seed, stream]: apart from the env's own seed(seed)
                self._choice_rng = np.random.default_rng([seed, CHOICE_STREAM])
            self.rm_id = int(self._choice_rng.integers(len(self.machines)))
        else:
            if seed is not None:  # a seeded reset restarts the turn: same seed, same episode
                self._next_machine = self._first_machine
            self.rm_id = self._next_machine
            self._next_machine = (self._next_machine + 1) % len(self.machines)
        label = self._labels(obs, info)
        self.rm_state = self.machine.start_state(label)
        self._env_obs = obs
        info = {**info, "rm_state": self.rm_state, "rm_id": self.rm_id, "labels": sorted(label)}
        return self._observe(obs, self.rm_state), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self.rm_state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self.machine.is_terminal(self.rm_state):
            raise gym.error.ResetNeeded("the reward machine reached a terminal state: reset()")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        label = self._labels(obs, info)
        u = self.rm_state
        v, rm_reward = self.machine.step(u, label)
        reward = self._paid(u, v, rm_reward, float(env_reward))
        info = {**info, "rm_state": v, "rm_id": self.rm_id, "rm_reward": rm_reward,
                "labels": sorted(label)}  # fmt: skip
        if self.counterfactual:
            info["crm"] = self._counterfactuals(obs, label, float(env_reward), bool(terminated))
        self.rm_state, self._env_obs = v, obs
        done = bool(terminated) or self.machine.is_terminal(v)
        return self._observe(obs, v), reward, done, bool(truncated), info

    def _paid(self, u: int, v: int, rm_reward: float, env_reward: float) -> float:
        paid = rm_reward
        if self._phi is not None:
            paid = float(shaped_reward(self._phi[self.rm_id], u, v, rm_reward,
                                       float(self.shaping_gamma)))  # type: ignore[arg-type]  # fmt: skip
        return paid + env_reward if self.reward_mode == "env+rm" else paid

    def _labels(self, obs: Any, info: dict[str, Any]) -> frozenset[str]:
        label = _label_set(self._label(self.env, obs, info))
        unknown = label - self._known
        if unknown and self.unknown_labels == "error":
            alphabets = "; ".join(f"machine {i}: {', '.join(sorted(a)) or 'none'}"
                                  for i, a in enumerate(self._alphabets))  # fmt: skip
            raise ValueError(
                f"the labeller returned {sorted(unknown)}, which no machine knows (alphabets: "
                f"{alphabets}); fix the names, or pass unknown_labels='ignore' to drop them"
            )
        return label & self._alphabets[self.rm_id]

    def _observe(self, obs: Any, rm_state: int) -> Any:
        one_hot = np.zeros(self.num_rm_states, np.float32)
        one_hot[rm_state] = 1.0
        full = {"obs": obs, "rm_state": one_hot, "rm_id": np.int64(self.rm_id)}
        if self.flatten:
            return np.asarray(spaces.flatten(self.dict_space, full), np.float32)
        return full

    def _counterfactuals(
        self, obs: Any, label: frozenset[str], env_reward: float, terminated: bool
    ) -> dict[str, Any]:
        rm, size = self.machine, self.num_rm_states
        valid = np.array([u < rm.num_states and not rm.is_terminal(u) for u in range(size)])
        rows = [(u, *rm.step(u, label)) if valid[u] else (u, u, 0.0) for u in range(size)]
        return {
            "valid": valid,
            "real": np.arange(size) == self.rm_state,
            "obs": _stack([self._observe(self._env_obs, u) for u, _, _ in rows]),
            "next_obs": _stack([self._observe(obs, v) for _, v, _ in rows]),
            "rm_state": np.arange(size, dtype=np.int64),
            "next_rm_state": np.array([v for _, v, _ in rows], np.int64),
            "reward": np.array(
                [self._paid(u, v, r, env_reward) if valid[u] else 0.0 for u, v, r in rows],
                np.float32,
            ),
            "terminated": np.array([terminated or rm.is_terminal(v) for _, v, _ in rows], bool),
        }


def _stack(observations: list[Any]) -> Any:
    if isinstance(observations[0], dict):
        return {k: np.stack([np.asarray(o[k]) for o in observations]) for k in observations[0]}
    return np.stack(observations)


def _machines(machines: RewardMachine | Sequence[RewardMachine]) -> tuple[RewardMachine, ...]:
    found = (machines,) if isinstance(machines, RewardMachine) else tuple(machines)
    if not found:
        raise ValueError("machines: give at least one RewardMachine")
    for i, rm in enumerate(found):
        if not isinstance(rm, RewardMachine):
            raise TypeError(f"machines[{i}] is a {type(rm).__name__}, not a RewardMachine "
                            "(read files with rmgeco.rm.io.load)")  # fmt: skip
    return found


def _label_set(returned: Any) -> frozenset[str]:
    """The labeller's answer as a set of names; a ``TypeError`` says what came back."""
    expected = "expected a set (or other iterable) of proposition names, such as {'a'} or set()"
    if isinstance(returned, str | bytes) or not isinstance(returned, Iterable):
        raise TypeError(f"the labeller returned {returned!r} ({type(returned).__name__}); "
                        f"{expected}")  # fmt: skip
    label = frozenset(returned)
    odd = sorted(repr(p) for p in label if not isinstance(p, str))
    if odd:
        raise TypeError(f"the labeller returned {', '.join(odd)} among its names; {expected}")
    return label


def _check_complete(machines: tuple[RewardMachine, ...]) -> None:
    for i, rm in enumerate(machines):
        gap = first_gap(rm)
        if gap is not None:
            state, label = gap
            shown = "{" + ", ".join(map(repr, sorted(label))) + "}" if label else "the empty label"
            raise ValueError(
                f"machines[{i}]: no edge out of state {rm.name(state)} accepts {shown} (the "
                "rest of its alphabet false), and stepping on it would fail mid-episode; add "
                "the edge (a self-loop, say), build the machine with no_match='self_loop', or "
                "pass require_complete=False if the env never gives that label"
            )


def _labeller(labeller: Labeller) -> Callable[[Any, Any, dict[str, Any]], Iterable[str]]:
    """One calling convention, ``(env, obs, info)``, for either labeller form."""
    if not callable(labeller):
        raise TypeError(f"labeller must be callable, not {type(labeller).__name__}")
    try:
        parameters = inspect.signature(labeller).parameters.values()
    except (TypeError, ValueError):
        raise TypeError("labeller: its signature cannot be read; pass a function of (env) "
                        "or of (obs, info)") from None  # fmt: skip
    positional = [p for p in parameters
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
                  and p.default is p.empty]  # fmt: skip
    if len(positional) == 1:
        if positional[0].name in _OBSERVATION_NAMES:
            raise TypeError(
                f"labeller({positional[0].name}): a labeller of one parameter is called with "
                "the env; to label the observation, take (obs, info)"
            )
        return lambda env, obs, info: labeller(env)
    if len(positional) == 2:
        return lambda env, obs, info: labeller(obs, info)
    raise TypeError(f"labeller takes {len(positional)} required arguments; allowed: (env) or "
                    "(obs, info)")  # fmt: skip


def rm_vector_env(
    make_env: Callable[[], gym.Env[Any, Any]],
    labeller: Labeller,
    machines: RewardMachine | Sequence[RewardMachine],
    num_envs: int,
    **options: Any,
) -> gym.vector.SyncVectorEnv:
    """``num_envs`` wrapped copies of ``make_env()`` in one ``SyncVectorEnv``; copy ``i``
    starts its round robin at machine ``i mod K``, so the copies cover the machines. The
    ``options`` are :class:`RewardMachineWrapper`'s. With CRM, ``info["crm"][key][i]`` is
    copy ``i``'s array (the vector env collects them in object arrays)."""
    if not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs={num_envs!r}; allowed: a positive integer")
    count = len(_machines(machines))

    def make(i: int) -> Callable[[], gym.Env[Any, Any]]:
        return lambda: RewardMachineWrapper(make_env(), labeller, machines,
                                            first_machine=i % count, **options)  # fmt: skip

    return gym.vector.SyncVectorEnv([make(i) for i in range(num_envs)])
