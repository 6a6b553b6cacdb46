"""Does MuJoCo Warp step this project's scene? Load, put on Warp's CPU device, time a few steps.

    pip install mujoco-warp   # not a dependency of the project
    python experiments/warp_cpu_smoke.py [--worlds 4] [--steps 10]

The scene's MJCF with the ``"fast"`` preset's options and the noslip pass off (MuJoCo Warp has
none). The first ``mjw.step`` compiles the kernels (cached under ``~/.cache/warp`` afterwards);
the timing after it is Warp's CPU device, meant for development, not for speed.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import mujoco_warp as mjw
import warp as wp

from occluded_grasp_env.physics import PRESETS
from occluded_grasp_env.scene import scene_path


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--worlds", type=int, default=4)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args()
    model = mujoco.MjModel.from_xml_path(scene_path())
    PRESETS["fast"].apply(model)
    model.opt.noslip_iterations = 0
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    wp.config.quiet = True
    with wp.ScopedDevice("cpu"):
        start = time.perf_counter()
        warp_model = mjw.put_model(model)
        warp_data = mjw.put_data(model, data, nworld=args.worlds)
        mjw.step(warp_model, warp_data)
        wp.synchronize()
        first = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(args.steps):
            mjw.step(warp_model, warp_data)
        wp.synchronize()
        each = (time.perf_counter() - start) / args.steps
    print(f"mujoco_warp {getattr(mjw, '__version__', '?')}, warp {wp.__version__}")
    print(f"first step (compilation or cache load): {first:.1f} s")
    print(
        f"{args.worlds} worlds: {1000 * each:.1f} ms per physics step "
        f"({1000 * each / args.worlds:.2f} ms per world)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
