"""TorchRL views of the Gymnasium env: single, parallel, and the ranges a curriculum sets."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import gymnasium
from torchrl.envs import DoubleToFloat, EnvBase, GymEnv, ParallelEnv, TransformedEnv

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env import OccludedGraspEnv, Randomization

# TorchRL logs an INFO line per env about inferring info specs from a dummy rollout.
logging.getLogger("torchrl").setLevel(logging.WARNING)


def make_torchrl_env(env_id: str, env_kwargs: Mapping[str, Any]) -> TransformedEnv:
    """``GymEnv`` with the env's info entries as tensordict keys, in float32.

    The info entries (box pose, floor height, wall x, success) are what hindsight relabelling and
    the success statistics read.
    """
    base = GymEnv(env_id, **dict(env_kwargs))
    base.auto_register_info_dict()
    return TransformedEnv(base, DoubleToFloat())


class _EnvFactory:
    """Picklable env constructor for ParallelEnv's worker processes."""

    def __init__(self, env_id: str, env_kwargs: Mapping[str, Any]) -> None:
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs)

    def __call__(self) -> TransformedEnv:
        return make_torchrl_env(self.env_id, self.env_kwargs)


def make_training_env(env_id: str, env_kwargs: Mapping[str, Any], num_envs: int) -> EnvBase:
    """One env in this process, or ``num_envs`` in worker processes (``ParallelEnv``)."""
    if num_envs == 1:
        return make_torchrl_env(env_id, env_kwargs)
    return ParallelEnv(num_envs, _EnvFactory(env_id, env_kwargs), mp_start_method="spawn")


def set_ranges(env: EnvBase, ranges: Mapping[str, tuple[float, float]]) -> None:
    """Apply randomization ranges to the live env(s); takes effect at their next reset."""
    if not ranges:
        return
    env.unwrapped.set_randomization_ranges(dict(ranges))


def base_randomization(env_id: str, env_kwargs: Mapping[str, Any]) -> Randomization:
    """The ranges an env starts with (what ADR expands from)."""
    env = gymnasium.make(env_id, **dict(env_kwargs))
    try:
        unwrapped = env.unwrapped
        assert isinstance(unwrapped, OccludedGraspEnv)
        return unwrapped.randomization
    finally:
        env.close()
