"""A torch twin of ``occluded_grasp_env.reward.reward_terms``, for GPU/CPU replay buffers.

TorchRL's HER buffer recomputes rewards on tensors; converting each batch to numpy and back would
cost more than the reward itself. This module needs torch, which the env package does not: import
it only where torch is installed (the agents package depends on it).
"""

from __future__ import annotations

import torch

from occluded_grasp_env.goals import GRIP_SITE_OFFSET
from occluded_grasp_env.reward import DEFAULT_WEIGHTS, MARKER_POINTS, RewardWeights


def _quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    w1, x1, y1, z1 = a.unbind(-1)
    w2, x2, y2, z2 = b.unbind(-1)
    return torch.stack(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ),
        dim=-1,
    )


def _quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    w, u = q[..., :1], q[..., 1:]
    u, v = u + torch.zeros_like(v), v + torch.zeros_like(u)  # broadcast both (cross needs equal shapes)
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    rotated: torch.Tensor = v + w * t + torch.linalg.cross(u, t, dim=-1)
    return rotated


def reward_terms_torch(
    achieved_goal: torch.Tensor,
    desired_goal: torch.Tensor,
    object_pose: torch.Tensor,
    floor_z: torch.Tensor,
    wall_x: torch.Tensor,
    wall_penalty: torch.Tensor,
    weights: RewardWeights = DEFAULT_WEIGHTS,
) -> dict[str, torch.Tensor]:
    """Same terms, shapes and meaning as the numpy version; computed in the inputs' dtype."""
    offset = achieved_goal.new_tensor((0.0, 0.0, GRIP_SITE_OFFSET))
    markers = achieved_goal.new_tensor(MARKER_POINTS)
    site_a = achieved_goal[..., :3] + _quat_rotate(achieved_goal[..., 3:7], offset)
    site_d = desired_goal[..., :3] + _quat_rotate(desired_goal[..., 3:7], offset)
    pos_diff = torch.linalg.vector_norm(site_d - site_a, dim=-1)
    conj = achieved_goal[..., 3:7] * achieved_goal.new_tensor((1.0, -1.0, -1.0, -1.0))
    error = _quat_mul(desired_goal[..., 3:7], conj)
    rot_diff = 2.0 * torch.atan2(torch.linalg.vector_norm(error[..., 1:], dim=-1), error[..., 0].abs())
    pose_reward = -(weights.alpha1 * pos_diff + weights.alpha2 * rot_diff)

    obj_pos, obj_quat = object_pose[..., :3], object_pose[..., 3:7]
    hand_pos = obj_pos + _quat_rotate(obj_quat, desired_goal[..., :3])
    hand_quat = _quat_mul(obj_quat, desired_goal[..., 3:7])
    points = hand_pos[..., None, :] + _quat_rotate(hand_quat[..., None, :], markers)
    below_floor = torch.clamp(points[..., 2] - floor_z[..., None], max=0.0)
    beyond_wall = torch.clamp(wall_x[..., None] - points[..., 0], max=0.0)
    beyond_wall = torch.where(wall_penalty[..., None], beyond_wall, torch.zeros_like(beyond_wall))
    penalty = weights.beta * torch.minimum(below_floor, beyond_wall).mean(dim=-1)
    success = (penalty == 0.0) & (pos_diff < weights.success_distance) & (rot_diff < weights.success_angle)
    miss = torch.where(success, pose_reward.new_zeros(()), pose_reward.new_tensor(-weights.miss_penalty))
    return {
        "reward": pose_reward + penalty + miss,
        "pose_reward": pose_reward,
        "occlusion_penalty": penalty,
        "miss_penalty": miss,
        "pos_diff_m": pos_diff,
        "rot_diff_rad": rot_diff,
        "is_success": success,
    }
