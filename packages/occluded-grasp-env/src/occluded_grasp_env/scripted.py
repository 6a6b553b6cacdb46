"""Scripted (non-learned) controllers, for demos, physics checks and tests.

They read the env's observation and info only, so they work through any wrapper.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from occluded_grasp_env.goals import GRIP_SITE_OFFSET
from occluded_grasp_env.randomization import Randomization
from occluded_grasp_env.rotations import FloatArray, quat_conj, quat_mul, quat_rotate, rotation_angle

_DEFAULT_RANGES: Final = Randomization()
#: The default controller step sizes (m and rad per unit action): the randomization's defaults.
MAX_TRANSLATION: Final = _DEFAULT_RANGES.max_translation.high
MAX_ROTATION: Final = _DEFAULT_RANGES.max_rotation.high


def grip_site_of(observation: FloatArray) -> FloatArray:
    """Grip-site position from an osc6d observation (its first 7 values are the hand pose)."""
    return observation[:3] + quat_rotate(observation[3:7], (0.0, 0.0, GRIP_SITE_OFFSET))


def move_towards(observation: FloatArray, target: ArrayLike, dims: int = 6) -> FloatArray:
    """osc6d action moving the grip site straight towards ``target``, orientation held."""
    action = np.zeros(dims)
    action[:3] = np.clip((np.asarray(target) - grip_site_of(observation)) / MAX_TRANSLATION, -1.0, 1.0)
    return action


def reach_goal_action(obs: dict[str, FloatArray], info: dict[str, Any]) -> FloatArray:
    """osc6d action that drives the grip site to the goal grasp, approaching along its z axis.

    It solves the unoccluded task and stops against the floor or wall on the occluded ones,
    which is the point of the demo: reaching alone cannot get there.
    """
    box_pos, box_quat = info["object_pose"][:3], info["object_pose"][3:]
    goal = obs["desired_goal"]
    hand_quat = quat_mul(box_quat, goal[3:])
    approach = quat_rotate(hand_quat, (0.0, 0.0, 1.0))
    goal_site = box_pos + quat_rotate(box_quat, goal[:3]) + GRIP_SITE_OFFSET * approach
    hand_now = obs["observation"][:7]
    offset = goal_site - grip_site_of(obs["observation"])
    lateral = offset - (offset @ approach) * approach
    # Come in from 6 cm behind the grasp until aligned with the approach axis.
    target = goal_site - 0.06 * approach if np.linalg.norm(lateral) > 0.015 else goal_site
    error = quat_mul(hand_quat, quat_conj(hand_now[3:]))
    if error[0] < 0.0:
        error = -error
    # atan2 keeps small angles precise where 2·acos(w) rounds them away (see rotations.py).
    angle = float(rotation_angle(error))
    rotvec = error[1:] / max(1e-9, math.sin(angle / 2.0)) * angle if angle > 1e-6 else np.zeros(3)
    action = np.concatenate(
        (
            (target - grip_site_of(obs["observation"])) / MAX_TRANSLATION,
            rotvec / (MAX_ROTATION / math.sqrt(3.0)),
        )
    )
    clipped: FloatArray = np.clip(action, -1.0, 1.0)
    return clipped
