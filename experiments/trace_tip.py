"""One scripted tip of ``benchmarks/check_physics.py``, step by step, with and without noslip.

    python experiments/trace_tip.py [--gap 0.04] [--friction 1.0] [--height 0.12] [--impratio 100]

Prints, for every env step of the push, the box's x, z and tilt and the grip site's x, z under
the ``"fast"`` preset and under ``"fast"`` with ``noslip_iterations=0`` and ``--impratio``: where
the two part is where the missing noslip pass matters.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env import physics
from occluded_grasp_env.rotations import planar_pitch
from occluded_grasp_env.scripted import move_towards


def trace(preset: str, gap: float, friction: float, height: float) -> None:
    env = gymnasium.make(
        "OccludedGrasp-None-v1",
        wall_gap=gap,
        randomization={"table_friction": friction},
        physics=preset,
        joint_noise=0.0,
    )
    obs, info = env.reset(seed=0)
    x = float(info["object_pose"][0])
    scene: Any = env.unwrapped
    print(f"{preset}: box {scene._object_size.tolist()} m at x {x:.3f}, wall at {info['wall_x']:.3f}")
    plan = [([x - 0.07, 0.0, 0.16], 8), ([x - 0.07, 0.0, height], 3), ([x + 0.12, 0.0, height], 12)]
    step = 0
    for target, steps in plan:
        for _ in range(steps):
            obs, _, _, _, info = env.step(move_towards(obs["observation"], np.array(target)))
            step += 1
            pose, grip = info["object_pose"], scene.data.site_xpos[scene.ids.grip_site]
            tilt = math.degrees(float(planar_pitch(pose[3:])))
            print(
                f"  step {step:2d}: box x {pose[0]:.3f} z {pose[2]:.3f} tilt {tilt:5.1f}°,"
                f" grip x {grip[0]:.3f} z {grip[2]:.3f}"
            )
    env.close()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--gap", type=float, default=0.04, help="box to wall (m)")
    parser.add_argument("--friction", type=float, default=1.0, help="bin floor friction")
    parser.add_argument("--height", type=float, default=0.12, help="push height (m)")
    parser.add_argument("--impratio", type=float, default=100.0, help="impratio without noslip")
    args = parser.parse_args()
    name = f"no noslip, impratio {args.impratio:g}"
    physics.PRESETS[name] = dataclasses.replace(  # type: ignore[index]  # a scratch preset, this process only
        physics.PRESETS["fast"], name=name, noslip_iterations=0, impratio=args.impratio
    )
    for preset in ("fast", name):
        trace(preset, args.gap, args.friction, args.height)


if __name__ == "__main__":
    main()
