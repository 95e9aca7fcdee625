"""Reward machines for any Gymnasium environment (for Stable-Baselines3, CleanRL and other
non-JAX users): :class:`RewardMachineWrapper`, :func:`rm_vector_env` and the
:func:`info_labels` labeller. See ``docs/wrappers.md``."""

from rmgeco.wrappers.reward_machine import RewardMachineWrapper, info_labels, rm_vector_env

__all__ = ["RewardMachineWrapper", "info_labels", "rm_vector_env"]
