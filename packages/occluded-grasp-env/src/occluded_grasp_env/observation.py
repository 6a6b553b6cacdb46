"""Observation, reward and step info from the simulated poses, for one world or many at once.

``OccludedGraspEnv`` calls these with one world's arrays, the vector env with every world's
stacked: every operation works per element or per row, and each row's result is the same to the
bit as one world's (the vector env's parity tests hold it to that). That is why ``unit_quat``
takes its norms with ``np.vecdot``: per row it is the same BLAS dot product as
``np.linalg.norm`` of one quaternion, where ``np.linalg.norm(..., axis=-1)`` sums in another
order and differs in the last bit for about one quaternion in eight.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from occluded_grasp_env.reward import RewardWeights, reward_terms
from occluded_grasp_env.rotations import FloatArray, axis_angle_quat, planar_pitch, quat_mul, relative_pose

# Offsets that put each planar angle of the xz observation away from atan2's ±π cut.
_Q_MINUS_PI: Final = axis_angle_quat((0.0, 1.0, 0.0), -math.pi)
_Q_MINUS_HALF_PI: Final = axis_angle_quat((0.0, 1.0, 0.0), -math.pi / 2)


def unit_quat(quat: FloatArray) -> FloatArray:
    """Renormalised quaternions (last axis), parts clipped to ±1 (products can round to 1 + 1e-16)."""
    unit: FloatArray = np.clip(quat / np.sqrt(np.vecdot(quat, quat))[..., None], -1.0, 1.0)
    return unit


def observe(
    hand_pos: FloatArray,
    hand_quat: FloatArray,
    object_pose: FloatArray,
    seen_pos: FloatArray,
    seen_quat: FloatArray,
    desired_goal: FloatArray,
    planar: bool,
) -> dict[str, FloatArray]:
    """The observation dict: the true hand pose relative to the box is the achieved goal; the
    policy's vector sees the box as perception reports it (``seen_*``, noisy)."""
    hand_quat = unit_quat(hand_quat)
    rel_pos, rel_quat = relative_pose(object_pose[..., :3], object_pose[..., 3:], hand_pos, hand_quat)
    achieved = np.concatenate((rel_pos, unit_quat(rel_quat)), axis=-1)
    seen_quat = unit_quat(seen_quat)
    seen_rel_pos, seen_rel_quat = relative_pose(seen_pos, seen_quat, hand_pos, hand_quat)
    seen_rel_quat = unit_quat(seen_rel_quat)
    if planar:
        vector = np.stack(
            (
                hand_pos[..., 0],
                hand_pos[..., 2],
                planar_pitch(quat_mul(hand_quat, _Q_MINUS_PI)),
                seen_pos[..., 0],
                seen_pos[..., 2],
                planar_pitch(quat_mul(seen_quat, _Q_MINUS_HALF_PI)),
                seen_rel_pos[..., 0],
                seen_rel_pos[..., 2],
                planar_pitch(quat_mul(seen_rel_quat, _Q_MINUS_HALF_PI)),
            ),
            axis=-1,
        )
    else:
        vector = np.concatenate(
            (hand_pos, hand_quat, seen_pos, seen_quat, seen_rel_pos, seen_rel_quat), axis=-1
        )
    return {"observation": vector, "achieved_goal": achieved, "desired_goal": desired_goal.copy()}


def evaluate(
    achieved_goal: FloatArray,
    desired_goal: FloatArray,
    object_pose: FloatArray,
    floor_z: ArrayLike,
    wall_x: ArrayLike,
    wall_penalty: ArrayLike,
    weights: RewardWeights,
) -> tuple[FloatArray, dict[str, Any]]:
    """Reward and the reward's part of the info, as arrays of the batch shape (``object_pose``
    and the geometry are what ``compute_reward`` reads back from the info)."""
    terms = reward_terms(achieved_goal, desired_goal, object_pose, floor_z, wall_x, wall_penalty, weights)
    info = {
        "is_success": terms["is_success"],
        "pos_diff_cm": 100.0 * terms["pos_diff_m"],
        "rot_diff_deg": np.degrees(terms["rot_diff_rad"]),
        "occlusion_penalty": terms["occlusion_penalty"],
        "pose_reward": terms["pose_reward"],
        "object_pose": object_pose,
        "floor_z": np.asarray(floor_z, dtype=np.float64),
        "wall_x": np.asarray(wall_x, dtype=np.float64),
        "wall_penalty": np.asarray(wall_penalty, dtype=bool),
    }
    return terms["reward"], info


def row(batch: dict[str, Any], index: int | tuple[()]) -> dict[str, Any]:
    """One world's entries of a batched dict (``index=()`` for a dict of one world's arrays):
    numpy scalars for scalars, copies for arrays."""
    out = {}
    for key, value in batch.items():
        item = value[index]
        out[key] = item.copy() if isinstance(item, np.ndarray) else item
    return out
