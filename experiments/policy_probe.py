"""What a policy does with the box: tilt, shift and the final distance to the grasp, per episode.

    python experiments/policy_probe.py RUN/best_policy [...] [--episodes 10] [--json FILE]
        [--from-goal-states] [--stochastic] [--env-kwargs JSON]

Deterministic episodes (``--stochastic``: actions sampled from the policy's distribution, white
noise, torch seeded with the episode's seed) on seeds 3,000,000 + i (apart from training,
checkpoint choice and the reported evaluations), on the env id the policy names. Per policy:
the mean over episodes of the box's largest tilt (the angle between its z axis and the
world's), its final tilt, how far it moved (x, y, z, m), the final position and orientation
errors of the grasp, and the success rate. Each episode's row also holds the final occlusion
penalty, where the grip site ends relative to the goal grasp's (world x, y, z, m), how many
of the last steps the grip site stood still (moved < 1 mm per step) and how many goals the
controller found infeasible meanwhile, the last action, and the bodies touching the box at the
end: a policy that stalls against the box before the grasp shows a long still tail at a fixed
offset, and its last action, contacts and infeasible goals say what holds it.
A learner that has found the Ground task's tipping tips the box about 45-65 degrees against the
wall; one that has not pushes it a few degrees or sideways.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.policy import LoadedPolicy, load_policy
from occluded_grasp_env.env import MAX_EPISODE_STEPS
from occluded_grasp_env.goal_states import goal_grip_pose, goal_snapshots

SEED_BASE = 3_000_000


def tilt_deg(quat: np.ndarray) -> float:
    """Angle between the box's z axis and the world's (degrees), from its (w, x, y, z) quaternion."""
    _, x, y, _ = quat
    return float(np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))))


def bodies_touching_box(scene: Any) -> list[str]:
    """Names of the bodies in contact with the box now (the bin's floor among them when it rests)."""
    model, data, box = scene.model, scene.data, scene.ids.object_body
    touching = set()
    for contact in data.contact[: data.ncon]:
        bodies = (int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2]))
        if box in bodies:
            other = bodies[1] if bodies[0] == box else bodies[0]
            touching.add(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, other) or f"body {other}")
    return sorted(touching)


def sampled_action(policy: LoadedPolicy, obs: dict[str, np.ndarray]) -> np.ndarray:
    """An action drawn from the policy's tanh-Gaussian, as its training episodes drew them
    (before any colored noise)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        action: np.ndarray = policy.actor(policy._inputs(obs))["action"].numpy().astype(np.float64)
    return action


def probe(
    policy_dir: Path,
    episodes: int,
    from_goal_states: bool = False,
    stochastic: bool = False,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    policy = load_policy(policy_dir)
    env = gymnasium.make(policy.manifest["env_id"], **{**policy.env_kwargs, **(env_kwargs or {})})
    scene = env.unwrapped
    starts = goal_snapshots(scene, episodes) if from_goal_states else []  # type: ignore[arg-type]
    rows = []
    for episode in range(episodes):
        options = {"start_from": starts[episode][0]} if starts else None
        obs, info = env.reset(seed=SEED_BASE + episode, options=options)
        torch.manual_seed(SEED_BASE + episode)
        start = np.asarray(info["object_pose"][:3]).copy()
        tilts, sites, infeasible = [], [], []
        for _ in range(MAX_EPISODE_STEPS):
            action = sampled_action(policy, obs) if stochastic else policy.act(obs)
            before = scene.controller.rejected_goals  # type: ignore[attr-defined]
            obs, _, _, _, info = env.step(action)
            infeasible.append(scene.controller.rejected_goals - before)  # type: ignore[attr-defined]
            tilts.append(tilt_deg(np.asarray(info["object_pose"][3:])))
            sites.append(scene.data.site_xpos[scene.ids.grip_site].copy())  # type: ignore[attr-defined]
        goal_site, _ = goal_grip_pose(
            np.asarray(info["object_pose"], dtype=np.float64),
            np.asarray(obs["desired_goal"], dtype=np.float64),
        )
        moves = np.linalg.norm(np.diff(np.asarray(sites), axis=0), axis=1)
        still = int(np.argmax(moves[::-1] >= 1e-3)) if (moves >= 1e-3).any() else len(moves)
        rows.append(
            {
                "max_tilt_deg": max(tilts),
                "final_tilt_deg": tilts[-1],
                "shift_m": (np.asarray(info["object_pose"][:3]) - start).tolist(),
                "pos_diff_cm": float(info["pos_diff_cm"]),
                "rot_diff_deg": float(info["rot_diff_deg"]),
                "success": bool(info["is_success"]),
                "occlusion_penalty": float(info["occlusion_penalty"]),
                "grip_offset_m": (sites[-1] - goal_site).tolist(),
                "still_final_steps": still,
                # Goals the controller found infeasible (rejected, or clamped to the joint limits)
                # during that still tail: a hand held by the limits, not by contact.
                "infeasible_goals_while_still": int(sum(infeasible[len(infeasible) - still :]))
                if still
                else 0,
                "final_action": np.asarray(action, dtype=np.float64).tolist(),
                "final_box_contacts": bodies_touching_box(scene),
            }
        )
    env.close()
    mean = {
        key: float(np.mean([r[key] for r in rows]))
        for key in ("max_tilt_deg", "final_tilt_deg", "pos_diff_cm", "rot_diff_deg", "success")
    }
    mean["shift_m"] = np.mean([r["shift_m"] for r in rows], axis=0).tolist()
    return {
        "policy": str(policy_dir),
        "env_steps": policy.manifest.get("env_steps"),
        "stochastic": stochastic,
        "env_kwargs": {**policy.env_kwargs, **(env_kwargs or {})},
        "episodes": rows,
        "mean": mean,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("policies", nargs="+", type=Path, help="policy folders (policy/ or best_policy/)")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per policy (>= 1)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument(
        "--from-goal-states",
        action="store_true",
        help="start each episode from a settled goal grasp (occluded_grasp_env.goal_states: Ground's "
        "tilted 45-70 degrees, Side's slid 7-10 cm off the wall) instead of the task's start: does "
        "the policy keep the grasp?",
    )
    parser.add_argument(
        "--env-kwargs",
        default="{}",
        help="JSON env arguments over the policy's own, e.g. '{\"joint_limit_margin\": 0.05}'",
    )
    parser.add_argument(
        "--stochastic",
        action="store_true",
        help="sample the actions from the policy's distribution instead of taking its mean",
    )
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    try:
        overrides = json.loads(args.env_kwargs)
    except json.JSONDecodeError as error:
        parser.error(f"--env-kwargs {args.env_kwargs!r}: not JSON ({error})")
    if not isinstance(overrides, dict):
        parser.error(f"--env-kwargs {args.env_kwargs!r}: must be a JSON object")
    results = [
        probe(path, args.episodes, args.from_goal_states, args.stochastic, overrides)
        for path in args.policies
    ]
    header = (
        "policy",
        "max tilt (°)",
        "final tilt (°)",
        "box shift x, y, z (cm)",
        "grasp error (cm, °)",
        "success",
    )
    print("| " + " | ".join(header) + " |")
    print("| --- | --- | --- | --- | --- | --- |")
    for result in results:
        m = result["mean"]
        shift = ", ".join(f"{100 * v:.1f}" for v in m["shift_m"])
        print(
            f"| {result['policy']} | {m['max_tilt_deg']:.0f} | {m['final_tilt_deg']:.0f} | {shift} | "
            f"{m['pos_diff_cm']:.1f}, {m['rot_diff_deg']:.0f} | {100 * m['success']:.0f} % |"
        )
    if args.json:
        write_json(args.json, {"seed_base": SEED_BASE, "results": results})


if __name__ == "__main__":
    main()
