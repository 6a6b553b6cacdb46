"""Roll out each occluded-grasping task with a scripted controller: videos, a montage, a table.

The env-only rollout (the README's main job is ``policy-selector demo``, with the trained
policies): a scripted *reach-the-goal* controller drives the gripper straight to the goal grasp.
That solves the unoccluded task and shows why the occluded ones need more than reaching: the
goal grasp there intersects the bin floor or wall, so the gripper stops against it.

    python scripts/demo.py --out out/demo [--episodes 1] [--camera sideview]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.media import write_png, write_video
from occluded_grasp_env import CAMERAS
from occluded_grasp_env.scripted import reach_goal_action

SCENARIOS = ("Ground", "Side", "None")


def run_episode(env: gymnasium.Env[Any, Any], seed: int) -> tuple[list[np.ndarray], dict[str, Any]]:
    obs, info = env.reset(seed=seed)
    frames = [np.asarray(env.render())]
    truncated = False
    while not truncated:
        obs, reward, _, truncated, info = env.step(reach_goal_action(obs, info))
        frames.append(np.asarray(env.render()))
    return frames, {
        "final_reward": float(reward),
        "success": bool(info["is_success"]),
        "lift_success": bool(info["lift_success"]),
        "occlusion_penalty": float(info["occlusion_penalty"]),
        "pos_diff_cm": float(info["pos_diff_cm"]),
        "rot_diff_deg": float(info["rot_diff_deg"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    parser.add_argument("--episodes", type=int, default=1, help="episodes per scenario (>= 1)")
    parser.add_argument("--camera", default="sideview", choices=CAMERAS)
    parser.add_argument("--size", type=int, default=352, help="frame side in pixels (a multiple of 16)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    if args.size % 16 or not 64 <= args.size <= 1280:
        parser.error(f"--size {args.size}: must be a multiple of 16 within [64, 1280]")
    os.environ.setdefault("MUJOCO_GL", "egl")
    args.out.mkdir(parents=True, exist_ok=True)

    rows, stills = [], []
    for name in SCENARIOS:
        env = gymnasium.make(
            f"OccludedGrasp-{name}-v0",
            render_mode="rgb_array",
            camera=args.camera,
            width=args.size,
            height=args.size,
            lift_at_end=True,
        )
        for episode in range(args.episodes):
            start = time.perf_counter()
            frames, result = run_episode(env, seed=episode)
            video = args.out / f"{name.lower()}_{episode}.mp4"
            write_video(video, frames)
            rows.append(
                {
                    "scenario": name,
                    "episode": episode,
                    **result,
                    "video": str(video),
                    "seconds": round(time.perf_counter() - start, 2),
                }
            )
            if episode == 0:
                stills.append(np.concatenate([frames[0], frames[len(frames) // 2], frames[-1]], axis=1))
        env.close()

    montage = args.out / "montage.png"
    write_png(montage, np.concatenate(stills, axis=0))
    write_json(args.out / "results.json", rows)
    print("Scripted reach-the-goal controller (not a learned policy); success = policy phase, lift after it.")
    print(f"{'scenario':9s} {'ep':>2s} {'success':>7s} {'lift':>5s} {'final reward':>12s} {'penalty':>8s}")
    for r in rows:
        print(
            f"{r['scenario']:9s} {r['episode']:2d} {r['success']!s:>7s} {r['lift_success']!s:>5s} "
            f"{r['final_reward']:12.2f} {r['occlusion_penalty']:8.2f}"
        )
    print(f"wrote {len(rows)} videos, {montage} and {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
