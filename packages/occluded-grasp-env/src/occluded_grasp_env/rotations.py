"""Batched quaternion helpers in MuJoCo's (w, x, y, z) order.

MuJoCo's ``mju_*`` functions work on one quaternion at a time; the reward has to run on whole
replay batches, so these small numpy versions broadcast over any leading dimensions instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def quat_mul(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Hamilton product ``q1 ⊗ q2``."""
    a = np.asarray(q1, dtype=np.float64)
    b = np.asarray(q2, dtype=np.float64)
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ),
        axis=-1,
    )


def quat_conj(q: ArrayLike) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion)."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vectors ``v`` by unit quaternions ``q`` (broadcasting).

    Written out component-wise: ``np.cross`` costs several microseconds per call, and this runs
    a few times per env step and per reward batch.
    """
    qa = np.asarray(q, dtype=np.float64)
    va = np.asarray(v, dtype=np.float64)
    w, x, y, z = qa[..., 0], qa[..., 1], qa[..., 2], qa[..., 3]
    vx, vy, vz = va[..., 0], va[..., 1], va[..., 2]
    # t = 2 u × v ; v' = v + w t + u × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return np.stack(
        (
            vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx),
        ),
        axis=-1,
    )


def axis_angle_quat(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Quaternion of a rotation by ``angle`` about the unit ``axis``."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    ax = np.asarray(axis, dtype=np.float64)
    return np.concatenate((np.cos(half), np.sin(half) * ax), axis=-1)


def rotation_angle(q: ArrayLike) -> FloatArray:
    """Angle in [0, π] of the rotation ``q``; q and −q agree.

    ``2·atan2(|v|, |w|)`` equals ``2·arccos(|w|)`` for unit quaternions but keeps its precision
    near zero, where arccos loses half the digits (which matters in float32 replay buffers).
    """
    qa = np.asarray(q, dtype=np.float64)
    angle: FloatArray = 2.0 * np.arctan2(np.linalg.norm(qa[..., 1:], axis=-1), np.abs(qa[..., 0]))
    return angle


def compose_pose(
    frame_pos: ArrayLike, frame_quat: ArrayLike, local_pos: ArrayLike, local_quat: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Pose of a local pose expressed in ``frame``: ``p = p_f + R_f p_l``, ``q = q_f ⊗ q_l``."""
    pos = np.asarray(frame_pos, dtype=np.float64) + quat_rotate(frame_quat, local_pos)
    return pos, quat_mul(frame_quat, local_quat)


def relative_pose(
    frame_pos: ArrayLike, frame_quat: ArrayLike, pos: ArrayLike, quat: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Inverse of ``compose_pose``: the pose ``(pos, quat)`` seen from ``frame``."""
    inv = quat_conj(frame_quat)
    local = quat_rotate(inv, np.asarray(pos, dtype=np.float64) - np.asarray(frame_pos))
    return local, quat_mul(inv, quat)


def planar_pitch(quat: ArrayLike) -> FloatArray:
    """Rotation angle about the world y axis, read from the rotated x/z axes.

    ``atan2(R[0, 2], R[2, 2])`` equals the middle intrinsic x-y-z Euler angle for pure rotations
    about y within (−π/2, π/2), and unlike that Euler angle it stays continuous up to ±π.
    """
    q = np.asarray(quat, dtype=np.float64)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r02 = 2.0 * (x * z + w * y)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    pitch: FloatArray = np.arctan2(r02, r22)
    return pitch
