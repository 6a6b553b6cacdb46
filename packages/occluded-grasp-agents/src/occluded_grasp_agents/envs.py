"""TorchRL views of the Gymnasium env: single, batched, and the ranges a curriculum sets."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import gymnasium
import torch
from torchrl.data import Unbounded
from torchrl.envs import DoubleToFloat, EnvBase, GymEnv, GymWrapper, TransformedEnv
from torchrl.envs.libs.gym import default_info_dict_reader

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env.curriculum import RestartFromVisited, VectorRestartFromVisited
from occluded_grasp_env.reward import GEOMETRY_KEYS

# TorchRL logs an INFO line per env about inferring info specs from a dummy rollout.
logging.getLogger("torchrl").setLevel(logging.WARNING)


#: The info entries training reads: success for the statistics and ADR, the rest for relabelling.
#: Reading only these (not all 12) saves about 0.4 ms of TorchRL overhead per env step.
TRAINING_INFO_KEYS = ("is_success", *GEOMETRY_KEYS)


def make_torchrl_env(
    env_id: str, env_kwargs: Mapping[str, Any], restart: Mapping[str, Any] | None = None
) -> TransformedEnv:
    """``GymEnv`` with the info entries training needs as tensordict keys, in float32.

    ``restart`` (``RestartFromVisited``'s arguments) wraps the env in the start-state curriculum.
    """
    base: GymWrapper
    if restart:
        base = GymWrapper(RestartFromVisited(gymnasium.make(env_id, **dict(env_kwargs)), **restart))
        # Per step, so each episode's own flag reaches the logs (the wrapper's attribute already
        # describes the next episode once the collector has reset the env).
        return _with_training_info(base, (), extra=("restarted",))
    base = GymEnv(env_id, **dict(env_kwargs))
    return _with_training_info(base, ())


def make_vector_torchrl_env(
    env_id: str, env_kwargs: Mapping[str, Any], num_envs: int, restart: Mapping[str, Any] | None = None
) -> TransformedEnv:
    """The batched vector env (``OccludedGraspVectorEnv``) as one TorchRL env of batch size
    ``num_envs``, with the same keys as ``make_torchrl_env``. Its worlds do not reset
    themselves (``autoreset_mode="disabled"``, what TorchRL's wrapper prefers): the collector
    resets the ended ones. ``restart`` wraps it in the start-state curriculum
    (``VectorRestartFromVisited``: one archive for all worlds)."""
    vector = gymnasium.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode="disabled",
        **dict(env_kwargs),
    )
    if restart:
        curriculum = VectorRestartFromVisited(vector, **restart)
        return _with_training_info(GymWrapper(curriculum), (num_envs,), extra=("restarted",))
    return _with_training_info(GymWrapper(vector), (num_envs,))


def _with_training_info(
    base: GymWrapper, batch: tuple[int, ...], extra: tuple[str, ...] = ()
) -> TransformedEnv:
    """``extra``: boolean info entries to read besides ``TRAINING_INFO_KEYS``."""
    # Explicit specs: without them TorchRL infers shapes from a dummy rollout.
    specs = {
        "is_success": Unbounded(shape=batch, dtype=torch.bool),
        "object_pose": Unbounded(shape=(*batch, 7), dtype=torch.float64),
        "floor_z": Unbounded(shape=batch, dtype=torch.float64),
        "wall_x": Unbounded(shape=batch, dtype=torch.float64),
        "wall_penalty": Unbounded(shape=batch, dtype=torch.bool),
        **{key: Unbounded(shape=batch, dtype=torch.bool) for key in extra},
    }
    base.set_info_dict_reader(default_info_dict_reader([*TRAINING_INFO_KEYS, *extra], spec=specs))
    return TransformedEnv(base, DoubleToFloat())


def make_training_env(
    env_id: str, env_kwargs: Mapping[str, Any], num_envs: int, restart: Mapping[str, Any] | None = None
) -> EnvBase:
    """One env, or ``num_envs`` worlds of the batched vector env; both in this process."""
    if num_envs == 1:
        return make_torchrl_env(env_id, env_kwargs, restart)
    return make_vector_torchrl_env(env_id, env_kwargs, num_envs, restart)


class WorkerEnv:
    """A picklable training-env constructor, for TorchRL's collector worker processes."""

    def __init__(self, env_id: str, env_kwargs: Mapping[str, Any], num_envs: int) -> None:
        self.env_id, self.env_kwargs, self.num_envs = env_id, dict(env_kwargs), num_envs

    def __call__(self) -> EnvBase:

        return make_training_env(self.env_id, self.env_kwargs, self.num_envs)


def curriculum_of(env: EnvBase) -> RestartFromVisited | VectorRestartFromVisited | None:
    """The start-state curriculum inside a training env made here, if it has one."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    if not isinstance(base, GymWrapper):
        return None
    inner = base._env
    return inner if isinstance(inner, (RestartFromVisited, VectorRestartFromVisited)) else None


def set_ranges(env: EnvBase, ranges: Mapping[str, tuple[float, float]]) -> None:
    """Apply randomization ranges to the live env(s); takes effect at their next reset."""
    if not ranges:
        return
    env.unwrapped.set_randomization_ranges(dict(ranges))
