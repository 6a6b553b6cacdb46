"""Env throughput per physics preset and controller, next to the physics floor measured in the same run.

The floor replays the states the env visited: from each, plain ``mj_step`` runs the same number of
substeps with the control held, with no controller, Python loop or observation around it. The
ratio env/floor says how much of the physics speed the env keeps. Reset is timed without a box
size change (no recompile).

Two action sources: ``random`` (uniform actions; the arm mostly moves in free space) and ``push``
(a scripted gripper that presses the ground box against the far wall, the contact-rich states
that training spends most of its time in).

The machine is noisy, so every case runs ``--repeats`` times, interleaved with the other cases,
and the table gives medians.

    python benchmarks/bench_env.py [--steps 200] [--repeats 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_env.scripted import move_towards

CASES = [
    ("fast", "osc6d", "random"),
    ("fast", "xz", "random"),
    ("reference", "osc6d", "random"),
    ("reference", "xz", "random"),
    ("fast", "osc6d", "push"),
    ("reference", "osc6d", "push"),
]
#: Grip-site waypoints of the push: in front of the box's near face, then into it towards the wall.
PUSH_PATH = [(0.55, 0.0, 0.16), (0.55, 0.0, 0.1), (0.62, 0.0, 0.1), (0.76, 0.0, 0.09)]


def push_action(obs: dict[str, np.ndarray], t: int) -> np.ndarray:
    return move_towards(obs["observation"], PUSH_PATH[min(t // 4, len(PUSH_PATH) - 1)])


def bench_case(physics: str, controller: str, policy: str, steps: int, seed: int = 0) -> dict[str, Any]:
    env = gymnasium.make("OccludedGrasp-Ground-v0", physics=physics, controller=controller)
    u: Any = env.unwrapped
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    states, elapsed = [], 0.0
    for t in range(steps):
        if t and t % 40 == 0:
            obs, _ = env.reset()
        action = env.action_space.sample() if policy == "random" else push_action(obs, t % 40)
        states.append((u.data.qpos.copy(), u.data.qvel.copy(), u.data.ctrl.copy(), u.data.act.copy()))
        start = time.perf_counter()
        obs, *_ = env.step(action)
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
        "actions": policy,
        "substeps": u.n_substeps,
        "control_hz": u.control_freq,
        "env_steps_per_s": steps / elapsed,
        "floor_steps_per_s": steps / floor,
        "ratio_to_floor": floor / elapsed,
        "reset_ms": 1e3 * float(np.median(resets)),
    }


def median_row(repeats: list[dict[str, Any]]) -> dict[str, Any]:
    row = dict(repeats[0])
    for key in ("env_steps_per_s", "floor_steps_per_s", "ratio_to_floor", "reset_ms"):
        row[key] = float(np.median([r[key] for r in repeats]))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=200, help="env steps per case and repeat (>= 40)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per case (>= 1); medians are shown")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    if args.steps < 40:
        parser.error(f"--steps {args.steps}: must be >= 40")
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: must be >= 1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    runs = [[bench_case(p, c, a, args.steps) for p, c, a in CASES] for _ in range(args.repeats)]
    rows = [median_row([run[i] for run in runs]) for i in range(len(CASES))]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; one process")
    print(
        f"{'preset':10s} {'ctrl':6s} {'actions':7s} {'substeps':>8s} {'ctrl Hz':>7s} {'env st/s':>9s} "
        f"{'floor st/s':>10s} {'env/floor':>9s} {'reset ms':>8s}"
    )
    for r in rows:
        print(
            f"{r['physics']:10s} {r['controller']:6s} {r['actions']:7s} "
            f"{r['substeps']:8d} {r['control_hz']:7.0f} "
            f"{r['env_steps_per_s']:9.1f} {r['floor_steps_per_s']:10.1f} {r['ratio_to_floor']:9.2f} "
            f"{r['reset_ms']:8.2f}"
        )
    speedup = {}
    for actions in ("random", "push"):
        by = {r["physics"]: r for r in rows if r["controller"] == "osc6d" and r["actions"] == actions}
        speedup[actions] = by["fast"]["env_steps_per_s"] / by["reference"]["env_steps_per_s"]
        print(f"fast / reference (osc6d, {actions} actions): {speedup[actions]:.1f}x")
    if args.json:
        write_json(args.json, {"rows": rows, "fast_over_reference": speedup, "machine": describe_machine()})


if __name__ == "__main__":
    main()
