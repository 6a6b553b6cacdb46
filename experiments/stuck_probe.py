"""Where a policy's episodes end: whether the hand still moves, what the gripper touches, and
where the grasp lies from it.

    python experiments/stuck_probe.py RUN/policy [...] [--episodes 10] [--json FILE]

A policy that ends centimetres from the grasp either stops commanding (a fixed point of the
actor) or keeps commanding a motion the scene blocks. Deterministic episodes on the seeds of
``policy_probe.py`` (3,000,000 + i); per episode at the last step: the action, how far the grip
site moved over the last ``--window`` steps (cm), the grip-site error to the goal in the box
frame (cm; x, y, z of the box's own axes), the bodies the gripper touches, and the arm joint
closest to its limit with its margin (rad).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np
from policy_probe import SEED_BASE

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.policy import LoadedPolicy, load_policy
from occluded_grasp_env.env import MAX_EPISODE_STEPS
from occluded_grasp_env.reward import grip_site

GRIPPER_BODIES = ("hand", "left_finger", "right_finger")


def gripper_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[str]:
    """``gripper body–other body`` for every active contact of the gripper, sorted, once each."""
    pairs = set()
    for contact in data.contact[: data.ncon]:
        bodies = [model.body(model.geom_bodyid[g]).name for g in (contact.geom1, contact.geom2)]
        for mine, other in (bodies, bodies[::-1]):
            if mine in GRIPPER_BODIES and other not in GRIPPER_BODIES:
                pairs.add(f"{mine}–{other}")
    return sorted(pairs)


def probe(policy_dir: Path, episodes: int, window: int) -> list[dict[str, Any]]:
    """One row per episode (see the module's docstring)."""
    policy = load_policy(policy_dir)
    env = gymnasium.make(policy.manifest["env_id"], **policy.manifest.get("env_kwargs", {}))
    rows = [episode_end(policy, env, episode, window) for episode in range(episodes)]
    env.close()
    return rows


def episode_end(
    policy: LoadedPolicy, env: gymnasium.Env[Any, Any], episode: int, window: int
) -> dict[str, Any]:
    model, data, ids = env.unwrapped.model, env.unwrapped.data, env.unwrapped.ids  # type: ignore[attr-defined]
    obs, _ = env.reset(seed=SEED_BASE + episode)
    sites, action = [], np.zeros(0)
    info: dict[str, Any] = {}
    for _ in range(MAX_EPISODE_STEPS):
        action = policy.act(obs)
        obs, _, _, _, info = env.step(action)
        sites.append(data.site_xpos[ids.grip_site].copy())
    error = grip_site(obs["desired_goal"]) - grip_site(obs["achieved_goal"])
    joints = data.qpos[ids.arm_qpos]
    margins = np.minimum(joints - ids.arm_joint_low, ids.arm_joint_high - joints)
    closest = int(np.argmin(margins))
    return {
        "episode": episode,
        "final_action": np.round(action, 3).tolist(),
        "site_motion_cm": float(100 * np.linalg.norm(sites[-1] - sites[-1 - window])),
        "error_box_frame_cm": (100 * error).tolist(),
        "pos_diff_cm": float(info["pos_diff_cm"]),
        "rot_diff_deg": float(info["rot_diff_deg"]),
        "success": bool(info["is_success"]),
        "gripper_contacts": gripper_contacts(model, data),
        "closest_joint": closest + 1,
        "joint_margin_rad": float(margins[closest]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("policies", nargs="+", type=Path, help="policy folders (policy/ or best_policy/)")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per policy (>= 1)")
    parser.add_argument("--window", type=int, default=10, help="last steps over which motion is measured")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    if not 1 <= args.window < MAX_EPISODE_STEPS:
        parser.error(f"--window {args.window}: must be in [1, {MAX_EPISODE_STEPS - 1}]")
    results = {str(path): probe(path, args.episodes, args.window) for path in args.policies}
    header = (
        "policy",
        "episode",
        "final action",
        "grip site moved (cm)",
        "error in box frame (cm)",
        "gripper touches",
        "closest joint (margin, rad)",
        "success",
    )
    print("| " + " | ".join(header) + " |")
    print("| --- " * len(header) + "|")
    for path, rows in results.items():
        for r in rows:
            action = ", ".join(f"{v:.2f}" for v in r["final_action"])
            error = ", ".join(f"{v:.1f}" for v in r["error_box_frame_cm"])
            touches = ", ".join(r["gripper_contacts"]) or "—"
            joint = f"{r['closest_joint']} ({r['joint_margin_rad']:.2f})"
            success = "yes" if r["success"] else "no"
            print(
                f"| {path} | {r['episode']} | {action} | {r['site_motion_cm']:.2f} | {error} | "
                f"{touches} | {joint} | {success} |"
            )
    if args.json:
        write_json(args.json, {"seed_base": SEED_BASE, "window": args.window, "results": results})


if __name__ == "__main__":
    main()
