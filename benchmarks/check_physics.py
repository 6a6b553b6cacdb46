"""Behavioural checks behind the "fast" physics preset: the same scripted motions under both presets.

Each row is one scripted motion from the same start state; the numbers should agree between the
"reference" (original) and "fast" presets. Pass ``--preset NAME`` to add a preset of your own
(for example after editing ``occluded_grasp_env.physics.PRESETS``).

    python benchmarks/check_physics.py
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env import VERSIONS
from occluded_grasp_env.rotations import planar_pitch
from occluded_grasp_env.scripted import move_towards


def drive(env: gymnasium.Env[Any, Any], obs: dict[str, np.ndarray], target: list[float], steps: int) -> Any:
    info: dict[str, Any] = {}
    for _ in range(steps):
        obs, _, _, _, info = env.step(move_towards(obs["observation"], target))
    return obs, info


def scenario(name: str, physics: str, version: str = "v0") -> str:
    kwargs: dict[str, Any] = {"physics": physics, "joint_noise": 0.0}
    if name == "rest":
        env = gymnasium.make(f"OccludedGrasp-Ground-{version}", **kwargs)
        obs, info = env.reset(seed=0)
        start = info["object_pose"][:3]
        obs, info = drive(env, obs, [0.494, 0.0, 0.148], 40)
        return f"drift {1000 * np.linalg.norm(info['object_pose'][:3] - start):.2f} mm"
    if name == "slide":
        env = gymnasium.make(f"OccludedGrasp-None-{version}", wall_gap=0.1, **kwargs)
        obs, info = env.reset(seed=0)
        x = info["object_pose"][0]
        obs, _ = drive(env, obs, [x - 0.08, 0.0, 0.08], 8)
        obs, info = drive(env, obs, [x + 0.1, 0.0, 0.08], 12)
        return f"slid {100 * (info['object_pose'][0] - x):.1f} cm"
    if name.startswith("tip"):
        _, gap, friction, height = name.split(":")
        env = gymnasium.make(
            f"OccludedGrasp-None-{version}",
            wall_gap=float(gap),
            randomization={"table_friction": float(friction)},
            **kwargs,
        )
        obs, info = env.reset(seed=0)
        x = info["object_pose"][0]
        obs, _ = drive(env, obs, [x - 0.07, 0.0, 0.16], 8)
        obs, _ = drive(env, obs, [x - 0.07, 0.0, float(height)], 3)
        obs, info = drive(env, obs, [x + 0.12, 0.0, float(height)], 12)
        return f"tipped {math.degrees(float(planar_pitch(info['object_pose'][3:]))):.0f}°"
    if name == "lift":
        env = gymnasium.make(f"OccludedGrasp-None-{version}", wall_gap=0.08, **kwargs)
        obs, info = env.reset(seed=0)
        box = info["object_pose"][:3]
        obs, _ = drive(env, obs, [box[0], 0.0, 0.17], 6)
        drive(env, obs, [box[0], 0.0, box[2] + 0.01], 6)
        u: Any = env.unwrapped
        lifted = u.grasp_and_lift()
        return f"lift {'held' if lifted else 'dropped'} (z {u.data.xpos[u.ids.object_body, 2]:.3f})"
    raise ValueError(name)


SCENARIOS = [
    "rest",
    "slide",
    "lift",
    "tip:0.05:1.0:0.12",
    "tip:0.05:1.0:0.115",
    "tip:0.04:1.0:0.12",
    "tip:0.05:0.8:0.12",
    "tip:0.06:0.8:0.115",
    "tip:0.03:1.0:0.12",
]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--preset", action="append", default=[], help="extra preset name to compare")
    parser.add_argument("--version", default="v0", choices=sorted(VERSIONS), help="env id version")
    args = parser.parse_args()
    presets = ["reference", "fast", *args.preset]
    print(f"{'scenario':22s}" + "".join(f"{p:>26s}" for p in presets))
    for name in SCENARIOS:
        cells = []
        for physics in presets:
            start = time.perf_counter()
            cells.append(f"{scenario(name, physics, args.version)} [{time.perf_counter() - start:.1f}s]")
        print(f"{name:22s}" + "".join(f"{c:>26s}" for c in cells))


if __name__ == "__main__":
    main()
