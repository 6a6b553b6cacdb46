"""Roll out each occluded-grasping task with a scripted controller: videos, a montage, a table.

The env-only rollout (the README's main job is ``scripts/selector_demo.py``, with the trained
policies): a scripted *reach-the-goal* controller drives the gripper straight to the goal grasp.
That solves the unoccluded task and shows why the occluded ones need more than reaching: the
goal grasp there intersects the bin floor or wall, so the gripper stops against it.

    python scripts/demo.py --out out/demo [--episodes 1] [--camera sideview]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium
import imageio.v3 as iio
import numpy as np
from _demo_options import add_video_arguments, atomic_path, check_video_arguments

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
        "pos_diff_cm": float(info["pos_diff"]),
        "rot_diff_deg": float(info["rot_diff"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    parser.add_argument("--episodes", type=int, default=1, help="episodes per scenario (>= 1)")
    add_video_arguments(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    check_video_arguments(parser, args)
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
            with atomic_path(video) as tmp:
                iio.imwrite(tmp, np.stack(frames), fps=4, extension=".mp4")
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
    with atomic_path(montage) as tmp:
        iio.imwrite(tmp, np.concatenate(stills, axis=0), extension=".png")
    with atomic_path(args.out / "results.json") as tmp:
        tmp.write_text(json.dumps(rows, indent=2))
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
