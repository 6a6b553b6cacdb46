"""Env throughput per physics preset and controller, next to the physics floor measured in the same run.

The floor replays the states the env visited: from each, plain ``mj_step`` runs the same number of
substeps with the control held, with no controller, Python loop or observation around it. The
ratio env/floor says how much of the physics speed the env keeps. Reset is timed without a box
size change (no recompile).

    python scripts/bench_env.py [--steps 400] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)

CASES = [("fast", "osc6d"), ("fast", "xz"), ("reference", "osc6d"), ("reference", "xz")]


def bench_case(physics: str, controller: str, steps: int, seed: int = 0) -> dict[str, Any]:
    env = gymnasium.make("OccludedGrasp-Ground-v0", physics=physics, controller=controller)
    u: Any = env.unwrapped
    env.action_space.seed(seed)
    env.reset(seed=seed)
    states, elapsed = [], 0.0
    for t in range(steps):
        if t and t % 40 == 0:
            env.reset()
        action = env.action_space.sample()
        states.append((u.data.qpos.copy(), u.data.qvel.copy(), u.data.ctrl.copy(), u.data.act.copy()))
        start = time.perf_counter()
        env.step(action)
        elapsed += time.perf_counter() - start
    floor = 0.0
    data = mujoco.MjData(u.model)
    for qpos, qvel, ctrl, act in states:
        data.qpos[:], data.qvel[:], data.ctrl[:], data.act[:] = qpos, qvel, ctrl, act
        mujoco.mj_forward(u.model, data)
        start = time.perf_counter()
        mujoco.mj_step(u.model, data, nstep=u.n_substeps)
        floor += time.perf_counter() - start
    resets = []
    for _ in range(30):
        start = time.perf_counter()
        env.reset()
        resets.append(time.perf_counter() - start)
    env.close()
    return {
        "physics": physics,
        "controller": controller,
        "substeps": u.n_substeps,
        "control_hz": u.control_freq,
        "env_steps_per_s": steps / elapsed,
        "floor_steps_per_s": steps / floor,
        "ratio_to_floor": floor / elapsed,
        "reset_ms": 1e3 * float(np.median(resets)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=400, help="env steps per case (>= 40)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    if args.steps < 40:
        parser.error(f"--steps {args.steps}: must be >= 40")
    os.environ.setdefault("MUJOCO_GL", "egl")
    rows = [bench_case(p, c, args.steps) for p, c in CASES]
    fast = next(r for r in rows if r["physics"] == "fast" and r["controller"] == "osc6d")
    ref = next(r for r in rows if r["physics"] == "reference" and r["controller"] == "osc6d")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; one process")
    print(
        f"{'preset':10s} {'ctrl':6s} {'substeps':>8s} {'ctrl Hz':>7s} {'env st/s':>9s} "
        f"{'floor st/s':>10s} {'env/floor':>9s} {'reset ms':>8s}"
    )
    for r in rows:
        print(
            f"{r['physics']:10s} {r['controller']:6s} {r['substeps']:8d} {r['control_hz']:7.0f} "
            f"{r['env_steps_per_s']:9.1f} {r['floor_steps_per_s']:10.1f} {r['ratio_to_floor']:9.2f} "
            f"{r['reset_ms']:8.2f}"
        )
    speedup = fast["env_steps_per_s"] / ref["env_steps_per_s"]
    print(f"fast / reference (osc6d): {speedup:.1f}x")
    if args.json:
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps({"rows": rows, "fast_over_reference": speedup}, indent=2))
        os.replace(tmp, args.json)


if __name__ == "__main__":
    main()
