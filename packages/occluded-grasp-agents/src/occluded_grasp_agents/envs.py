"""TorchRL views of the Gymnasium env: single, parallel, and the ranges a curriculum sets."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import torch
from torchrl.data import Unbounded
from torchrl.envs import DoubleToFloat, EnvBase, GymEnv, ParallelEnv, TransformedEnv
from torchrl.envs.libs.gym import default_info_dict_reader

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env.reward import GEOMETRY_KEYS

# TorchRL logs an INFO line per env about inferring info specs from a dummy rollout.
logging.getLogger("torchrl").setLevel(logging.WARNING)


#: The info entries training reads: success for the statistics and ADR, the rest for relabelling.
#: Reading only these (not all 12) saves about 0.4 ms of TorchRL overhead per env step.
TRAINING_INFO_KEYS = ("is_success", *GEOMETRY_KEYS)


def make_torchrl_env(env_id: str, env_kwargs: Mapping[str, Any]) -> TransformedEnv:
    """``GymEnv`` with the info entries training needs as tensordict keys, in float32."""
    base = GymEnv(env_id, **dict(env_kwargs))
    # Explicit specs: without them TorchRL infers shapes from a dummy rollout, which its
    # ParallelEnv workers do not see.
    specs = {
        "is_success": Unbounded(shape=(), dtype=torch.bool),
        "object_pose": Unbounded(shape=(7,), dtype=torch.float64),
        "floor_z": Unbounded(shape=(), dtype=torch.float64),
        "wall_x": Unbounded(shape=(), dtype=torch.float64),
        "wall_penalty": Unbounded(shape=(), dtype=torch.bool),
    }
    base.set_info_dict_reader(default_info_dict_reader(list(TRAINING_INFO_KEYS), spec=specs))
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
