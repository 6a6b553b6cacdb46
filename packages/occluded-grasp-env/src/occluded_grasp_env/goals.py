"""Grasp goals: the perimeter parametrization of the original code (``og_env.py::sample_goal``).

A scalar ``u`` in [0, 4) runs once around the box; each unit interval is one face, with rounded
corners. ``grasp_pose(u, ...)`` turns it into the goal hand-base pose in the box frame.
"""

from __future__ import annotations

import math
from typing import Final, Literal

import numpy as np

from occluded_grasp_env.rotations import FloatArray, axis_angle_quat, quat_mul, quat_rotate

OcclusionType = Literal["ground", "side", "none"]
OCCLUSION_TYPES: Final[tuple[OcclusionType, ...]] = ("ground", "side", "none")

#: Offset of the grip site (between the fingertips) from the hand base, along the hand's z axis.
GRIP_SITE_OFFSET: Final = 0.097
#: Grasp points sit this far inside the box's edges.
EDGE_INSET: Final = 0.02
FIXED_GOAL: Final = 1.5

GROUND_FACES: Final[dict[str, tuple[float, float]]] = {
    "left": (0.0, 1.0),
    "front": (1.0, 2.0),
    "right": (2.0, 3.0),
    "back": (3.0, 4.0),
}
TOP_FACES: Final[dict[str, tuple[float, float]]] = {
    "left": (0.0, 1.0),
    "top": (1.0, 2.0),
    "right": (2.0, 3.0),
    "bottom": (3.0, 4.0),
}
#: "all" for side/none leaves out the bottom face, which the table blocks for good.
ALL_GOALS: Final[dict[OcclusionType, tuple[float, float]]] = {
    "ground": (0.0, 4.0),
    "side": (0.25, 2.75),
    "none": (0.25, 2.75),
}

_Q_APPROACH_X: Final = axis_angle_quat((0.0, 1.0, 0.0), math.pi / 2)  # gripper z → box +x
_Q_APPROACH_DOWN: Final = axis_angle_quat((0.0, 1.0, 0.0), math.pi)  # gripper z → box −z


def faces_for(occlusion: OcclusionType) -> dict[str, tuple[float, float]]:
    """Named goal ranges valid for an occlusion type."""
    return GROUND_FACES if occlusion == "ground" else TOP_FACES


def goal_range_for(occlusion: OcclusionType, goal_range: object) -> tuple[float, float]:
    """Resolve the ``goal_range`` argument into a ``(min, max)`` interval of ``u``.

    Raises:
        ValueError: for an unknown name or an interval outside [0, 4].
    """
    if isinstance(goal_range, str):
        if goal_range == "fixed":
            return (FIXED_GOAL, FIXED_GOAL)
        if goal_range == "all":
            return ALL_GOALS[occlusion]
        faces = faces_for(occlusion)
        if goal_range in faces:
            return faces[goal_range]
        allowed = ["fixed", "all", *faces]
        raise ValueError(
            f"goal_range={goal_range!r} is not valid for occlusion {occlusion!r}; "
            f"allowed: {allowed} or a (min, max) pair within [0, 4]"
        )
    try:
        low, high = (float(v) for v in goal_range)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(
            f"goal_range={goal_range!r} must be a name or a (min, max) pair within [0, 4]"
        ) from None
    if not (0.0 <= low <= high <= 4.0):
        raise ValueError(f"goal_range={goal_range!r} must satisfy 0 <= min <= max <= 4")
    return (low, high)


def _corner_profile(s: float) -> tuple[float, float]:
    """Position along a face (−1..1) and corner angle for s in [0, 1)."""
    if s < 0.25:
        return -1.0, -math.pi * (s - 0.25)
    if s < 0.75:
        return 4.0 * (s - 0.5), 0.0
    return 1.0, -math.pi * (s - 0.75)


def grasp_pose(u: float, half_size: FloatArray, occlusion: OcclusionType) -> FloatArray:
    """Goal hand-base pose ``[x, y, z, qw, qx, qy, qz]`` in the box frame for parameter ``u``.

    Args:
        u: perimeter parameter, taken modulo 4.
        half_size: the box's half extents (x, y, z).
        occlusion: "ground" grasps the side faces with vertical fingers; "side"/"none" grasp
            around the x axis (top face by default) with the fingers straddling the box along x.
    """
    u = float(u) % 4.0
    face = min(int(u), 3)
    p, a = _corner_profile(u - face)
    reach = np.asarray(half_size, dtype=np.float64) - EDGE_INSET
    if occlusion == "ground":
        unit, yaw = [
            ((-p, -1.0, 0.0), math.pi / 2 + a),
            ((-1.0, p, 0.0), a),
            ((p, 1.0, 0.0), -math.pi / 2 + a),
            ((1.0, -p, 0.0), -math.pi + a),
        ][face]
        quat = quat_mul(axis_angle_quat((0.0, 0.0, 1.0), yaw), _Q_APPROACH_X)
        site = np.asarray(unit) * reach
    else:
        unit, angle = [
            ((0.0, 1.0, p), math.pi / 2 + a),
            ((0.0, -p, 1.0), a),
            ((0.0, -1.0, -p), -math.pi / 2 + a),
            ((0.0, p, -1.0), -math.pi + a),
        ][face]
        quat = quat_mul(axis_angle_quat((1.0, 0.0, 0.0), -angle), _Q_APPROACH_DOWN)
        site = np.asarray(unit) * reach
    hand = site + quat_rotate(quat, (0.0, 0.0, -GRIP_SITE_OFFSET))
    return np.concatenate((hand, quat))
