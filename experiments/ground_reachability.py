"""How far the arm can reach the fixed Ground grasp, by box tilt and joint-limit margin.

The Ground goal holds the box's front face with the fingers across its thickness, so the hand
must pitch towards the wall. On the arm's start branch (elbow up, wrist not flipped) that pitch
runs into wrist joint 6's upper limit. This script places the box leaning on the far wall at a
series of tilts, solves a joint-limit-clamped inverse kinematics for the goal grip pose from the
start posture, and prints the closest reachable grip pose (distance, rotation, joint 6) for each
margin the controller could use. Kinematics only: contacts are not simulated.

``--settle TILT`` then checks that such a pose is a real, stable success: it puts the arm at the
solution for that tilt (margin 0.1) and the box leaning on the wall, lets the box settle for a
few env steps with zero actions, and reports the env's success and its grasp-and-lift. At 90°
the box stands on its far face, taller than the wall, and the grasp has one finger over the wall.

    python experiments/ground_reachability.py [--tilts 30 35 40 45 50] [--margins 0.1 0.05 0]
        [--settle 45]
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import gymnasium
import mujoco
import numpy as np

import occluded_grasp_env
from occluded_grasp_env.env import INITIAL_JOINTS
from occluded_grasp_env.goal_states import clamped_ik, goal_grip_pose, leaning_box_pose, place_goal_grasp
from occluded_grasp_env.rotations import quat_rotate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tilts", type=float, nargs="+", default=[30, 35, 38, 40, 42, 45, 50, 60])
    parser.add_argument("--margins", type=float, nargs="+", default=[0.1, 0.05, 0.0])
    parser.add_argument("--settle", type=float, default=None, metavar="TILT")
    args = parser.parse_args()
    for tilt in [*args.tilts, *([] if args.settle is None else [args.settle])]:
        if not 0.0 <= tilt <= 90.0:
            parser.error(f"tilt {tilt}: must be in [0, 90] degrees")
    if any(not 0.0 <= m <= 0.5 for m in args.margins):
        parser.error(f"--margins {args.margins}: each must be in [0, 0.5] rad")

    env = gymnasium.make("OccludedGrasp-Ground-v0", joint_noise=0.0, lift_at_end=True)
    obs, info = env.reset(seed=0)
    scene: occluded_grasp_env.OccludedGraspEnv = env.unwrapped  # type: ignore[assignment]
    model, ids = scene.model, scene.ids
    assert model is not None and ids is not None
    data = mujoco.MjData(model)
    half = 0.5 * np.asarray(info["object_size"])
    wall_x = float(info["wall_x"])
    floor_z = float(info["floor_z"])

    print("margin  tilt   distance  rotation  joint6   success-tolerant (< 3 cm, < 10°)")
    for margin in args.margins:
        limits = (ids.arm_joint_low + margin, ids.arm_joint_high - margin)
        for tilt in args.tilts:
            box = leaning_box_pose(math.radians(tilt), half, wall_x, floor_z)
            target = goal_grip_pose(box, obs["desired_goal"])
            joints, dist, rot = clamped_ik(
                model, data, ids.arm_qpos, ids.arm_dofs, ids.grip_site, target, limits
            )
            ok = dist < 0.03 and math.degrees(rot) < 10.0
            print(
                f"{margin:5.2f}  {tilt:4.0f}°  {100 * dist:6.2f} cm  {math.degrees(rot):6.1f}°"
                f"  {joints[5]:6.3f}   {'yes' if ok else 'no'}"
            )
    print(f"joint 6 limit: {ids.arm_joint_high[5]:.4f} rad; start posture {INITIAL_JOINTS[5]:.2f}")
    if args.settle is not None:
        settle(env, (obs, info), math.radians(args.settle))
    env.close()


def settle(env: gymnasium.Env, reset: tuple[Any, Any], tilt: float) -> None:
    """Teleport arm and box into the goal grasp at ``tilt`` and report what the env says."""
    scene: occluded_grasp_env.OccludedGraspEnv = env.unwrapped  # type: ignore[assignment]
    place_goal_grasp(scene, reset, tilt)
    for _ in range(5):
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    up = quat_rotate(info["object_pose"][3:], (0.0, 0.0, 1.0))
    print(
        f"settled from {math.degrees(tilt):.0f}°: box at {math.degrees(math.acos(up[2])):.1f}°,"
        f" grip {info['pos_diff_cm']:.2f} cm / {info['rot_diff_deg']:.1f}° from the goal,"
        f" penalty {info['occlusion_penalty']:.2f}, success {bool(info['is_success'])},"
        f" grasp-and-lift {scene.grasp_and_lift()}"
    )


if __name__ == "__main__":
    main()
