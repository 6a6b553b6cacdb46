"""Helpers shared by the env tests."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env.scripted import move_towards

IDS = ["OccludedGrasp-Ground-v1", "OccludedGrasp-Side-v1", "OccludedGrasp-None-v1", "OccludedGrasp-Mixed-v1"]


def make(env_id: str = "OccludedGrasp-Ground-v1", **kwargs: Any) -> gymnasium.Env[Any, Any]:
    return gymnasium.make(env_id, **kwargs)


def grip_site(env: gymnasium.Env[Any, Any]) -> np.ndarray:
    u = env.unwrapped
    return u.data.site_xpos[u.ids.grip_site].copy()  # type: ignore[attr-defined,no-any-return]


def move_grip_site(env: gymnasium.Env[Any, Any], target: Any, steps: int) -> dict[str, Any]:
    """Drive the grip site towards ``target`` with position-only osc6d actions."""
    info: dict[str, Any] = {}
    obs = env.unwrapped._observe()  # type: ignore[attr-defined]
    for _ in range(steps):
        obs, _, _, _, info = env.step(move_towards(obs["observation"], target))
    return info
