"""The task reward of the original code (``og_env.py::compute_rewards``), batched over any leading dimensions.

``r = −(α1·d_pos + α2·d_rot) + P − M·[not success]``: a dense pose term between the achieved and
desired grasp (grip-site distance in metres, rotation angle in radians), an occlusion penalty ``P ≤ 0`` that
charges the *goal* gripper, placed on the box as it is now, for reaching below the bin floor and,
where the transition's ``wall_penalty`` is set, beyond the far wall. Everything is a function of
the transition's own data (goal poses, box pose, floor height, wall position and whether the wall
counts), so relabelled goals get the reward the env would have given.

``M`` (``miss_penalty``, 0 in the original) charges every step that is not a success by a fixed
amount. The dense term's slope is the same at 2.9 cm as at 20 cm, so a policy that ends just
inside the success thresholds earns hardly more than one just outside; a step at the threshold
makes the margin worth having. It stays off by default: on Ground, 1.5 made two seeds learn
less, not more (``docs/experiments/journal.md``).

The wall counts for the Side and None tasks (the DeepRob code's penalty) and not for Ground (the
original paper's code): a box tipped up to stand against the wall sticks out above it, and the
Ground grasp then straddles it with one finger over the wall, a real grasp that the wall term
would charge as an intrusion (``docs/differences.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from occluded_grasp_env.goals import GRIP_SITE_OFFSET
from occluded_grasp_env.rotations import (
    FloatArray,
    compose_pose,
    quat_conj,
    quat_mul,
    quat_rotate,
    rotation_angle,
)

#: Points of the open gripper, in the hand-base frame, that must not cross the floor or wall:
#: the two finger bases, the two fingertips at grip-site depth, and the two ends of the hand.
MARKER_POINTS: Final = np.array(
    [
        [-0.04, 0.0, 0.0524],
        [0.04, 0.0, 0.0524],
        [-0.04, 0.0, GRIP_SITE_OFFSET],
        [0.04, 0.0, GRIP_SITE_OFFSET],
        [0.09, 0.0, 0.0],
        [-0.09, 0.0, 0.0],
    ]
)
#: Whether each occlusion type's penalty charges the far wall, when the env is not told.
WALL_PENALTY_BY_TYPE: Final[Mapping[str, bool]] = {"ground": False, "side": True, "none": True}
#: The keys of ``info`` that the reward reads.
GEOMETRY_KEYS: Final = ("object_pose", "floor_z", "wall_x", "wall_penalty")


@dataclass(frozen=True)
class RewardWeights:
    """Reward coefficients and the success thresholds."""

    alpha1: float = 50.0  #: per metre of grip-site distance
    alpha2: float = 2.0  #: per radian of rotation distance
    beta: float = 200.0  #: per metre of mean marker intrusion
    success_distance: float = 0.03  #: m
    success_angle: float = math.radians(10.0)  #: rad
    miss_penalty: float = 0.0  #: per step that is not a success

    def __post_init__(self) -> None:
        for name in ("alpha1", "alpha2", "beta", "success_distance", "success_angle", "miss_penalty"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}={value!r} must be a finite number >= 0")


DEFAULT_WEIGHTS: Final = RewardWeights()


def grip_site(pose: FloatArray) -> FloatArray:
    """Grip-site position of hand-base poses ``[..., 7]``."""
    return pose[..., :3] + quat_rotate(pose[..., 3:7], (0.0, 0.0, GRIP_SITE_OFFSET))


def reward_terms(
    achieved_goal: ArrayLike,
    desired_goal: ArrayLike,
    object_pose: ArrayLike,
    floor_z: ArrayLike,
    wall_x: ArrayLike,
    wall_penalty: ArrayLike,
    weights: RewardWeights = DEFAULT_WEIGHTS,
) -> dict[str, FloatArray]:
    """Every reward term, batched; shapes broadcast over the leading dimensions.

    ``wall_penalty`` (bool) says per transition whether points beyond ``wall_x`` are charged.

    Returns:
        ``reward``, ``pose_reward``, ``occlusion_penalty``, ``miss_penalty`` (``−M`` or 0),
        ``pos_diff_m``, ``rot_diff_rad`` and ``is_success`` (bool), each of the batch shape.
    """
    achieved = np.asarray(achieved_goal, dtype=np.float64)
    desired = np.asarray(desired_goal, dtype=np.float64)
    obj = np.asarray(object_pose, dtype=np.float64)
    floor = np.asarray(floor_z, dtype=np.float64)
    wall = np.asarray(wall_x, dtype=np.float64)
    wall_counts = np.asarray(wall_penalty, dtype=bool)

    pos_diff = np.linalg.norm(grip_site(desired) - grip_site(achieved), axis=-1)
    rot_diff = rotation_angle(quat_mul(desired[..., 3:7], quat_conj(achieved[..., 3:7])))
    pose_reward = -(weights.alpha1 * pos_diff + weights.alpha2 * rot_diff)

    hand_pos, hand_quat = compose_pose(obj[..., :3], obj[..., 3:7], desired[..., :3], desired[..., 3:7])
    points = hand_pos[..., None, :] + quat_rotate(hand_quat[..., None, :], MARKER_POINTS)
    below_floor = np.minimum(points[..., 2] - floor[..., None], 0.0)
    beyond_wall = np.where(wall_counts[..., None], np.minimum(wall[..., None] - points[..., 0], 0.0), 0.0)
    penalty = weights.beta * np.mean(np.minimum(below_floor, beyond_wall), axis=-1)

    success = (penalty == 0.0) & (pos_diff < weights.success_distance) & (rot_diff < weights.success_angle)
    miss = np.where(success, 0.0, -weights.miss_penalty)
    return {
        "reward": pose_reward + penalty + miss,
        "pose_reward": pose_reward,
        "occlusion_penalty": penalty,
        "miss_penalty": miss,
        "pos_diff_m": pos_diff,
        "rot_diff_rad": rot_diff,
        "is_success": success,
    }


def geometry_from_info(info: Any, batch_shape: tuple[int, ...]) -> dict[str, FloatArray]:
    """Read box pose, floor height, wall x and whether the wall counts from ``info``.

    ``info`` may be one info dict, a dict of batched arrays, or a sequence (or numpy object
    array) of per-transition info dicts, as Stable-Baselines3's ``HerReplayBuffer`` passes it.
    """
    if isinstance(info, Mapping):
        columns = {key: _require(info, key) for key in GEOMETRY_KEYS}
        arrays = {key: np.asarray(value, dtype=np.float64) for key, value in columns.items()}
    elif isinstance(info, (Sequence, np.ndarray)):
        items = (
            list(np.asarray(info, dtype=object).reshape(-1)) if isinstance(info, np.ndarray) else list(info)
        )
        if not items or not all(isinstance(item, Mapping) for item in items):
            raise ValueError(
                "info must be a dict or a sequence of info dicts carrying "
                f"{list(GEOMETRY_KEYS)}; got {type(info).__name__} of {len(items)} items"
            )
        arrays = {
            key: np.stack([np.asarray(_require(item, key), dtype=np.float64) for item in items])
            for key in GEOMETRY_KEYS
        }
    else:
        raise ValueError(f"info must be a dict or a sequence of dicts, got {type(info).__name__}")
    try:
        return {
            "object_pose": np.broadcast_to(arrays["object_pose"].reshape(*batch_shape, 7), (*batch_shape, 7)),
            "floor_z": arrays["floor_z"].reshape(batch_shape),
            "wall_x": arrays["wall_x"].reshape(batch_shape),
            "wall_penalty": arrays["wall_penalty"].reshape(batch_shape).astype(bool),
        }
    except ValueError:
        raise ValueError(
            f"info geometry does not match the goals' batch shape {batch_shape}: "
            + ", ".join(f"{k} {tuple(v.shape)}" for k, v in arrays.items())
        ) from None


def _require(info: Mapping[str, Any], key: str) -> Any:
    if key not in info:
        raise ValueError(
            f"info has no {key!r}: compute_reward needs the transition's {list(GEOMETRY_KEYS)} "
            "(with Stable-Baselines3's HerReplayBuffer, pass replay_buffer_kwargs="
            "{'copy_info_dict': True})"
        )
    return info[key]
