"""Gymnasium registration of the occluded-grasping tasks."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium

from occluded_grasp_env.env import MAX_EPISODE_STEPS, OccludedGraspEnv

#: Env id → occlusion type.
ENV_IDS: dict[str, str] = {
    "OccludedGrasp-Ground-v0": "ground",
    "OccludedGrasp-Side-v0": "side",
    "OccludedGrasp-None-v0": "none",
    "OccludedGrasp-Mixed-v0": "mixed",
}
_ALLOWED = tuple(
    name
    for name, param in inspect.signature(OccludedGraspEnv.__init__).parameters.items()
    if param.kind is inspect.Parameter.KEYWORD_ONLY
)


def make_env(**kwargs: Any) -> OccludedGraspEnv:
    """Entry point of the registered ids: rejects unknown keywords with the allowed ones."""
    unknown = sorted(set(kwargs) - set(_ALLOWED))
    if unknown:
        # Python's own wording, which tools such as TorchRL's GymEnv recognise and recover from.
        names = ", ".join(repr(name) for name in unknown)
        raise TypeError(
            f"OccludedGraspEnv got an unexpected keyword argument {names}; allowed: {list(_ALLOWED)}"
        )
    return OccludedGraspEnv(**kwargs)


make_env.metadata = OccludedGraspEnv.metadata  # type: ignore[attr-defined]


def register_envs() -> None:
    """Register every id (idempotent, so re-importing the package is harmless)."""
    for env_id, occlusion in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="occluded_grasp_env.registration:make_env",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"occlusion": occlusion},
        )
