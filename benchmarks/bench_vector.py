"""The batched vector env against its physics floor and against Gymnasium's vector envs.

For N worlds (default 16) on the fast preset, with contact-rich pushing actions:

* ``batched, 1 thread`` and ``batched, 2 threads``: ``OccludedGraspVectorEnv`` (``gymnasium.make_vec
  (..., vectorization_mode="vector_entry_point", num_threads=T)``);
* ``sync`` and ``async``: Gymnasium's ``SyncVectorEnv`` and ``AsyncVectorEnv`` over N single envs
  (the async one in N worker processes);
* the physics floor: every state the one-thread batched run stepped from, replayed with plain
  ``mj_step`` for the same substeps with its controls held (no controller, Python or
  observations), one thread: N × the bare physics.

Each case runs ``--repeats`` times, interleaved; medians are reported.

    python benchmarks/bench_vector.py [--num-envs 16] [--steps 80] [--repeats 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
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
from occluded_grasp_env.vector import OccludedGraspVectorEnv

ENV_ID = "OccludedGrasp-Ground-v1"
#: Grip-site waypoints of the push (box frame offsets): above the near end, down, into the box.
PUSH = [(-0.1, 0.0, 0.08), (-0.1, 0.0, 0.0), (0.08, 0.0, 0.0)]


def push_actions(obs: dict[str, np.ndarray], step: int, num_envs: int) -> np.ndarray:
    """Each world's grip site towards the box's near end, down, then through it (contact)."""
    waypoint = PUSH[0 if step % 40 < 10 else 1 if step % 40 < 16 else 2]
    actions = np.zeros((num_envs, 6))
    for i in range(num_envs):
        box = obs["observation"][i][7:10]
        actions[i] = move_towards(obs["observation"][i], box + np.array(waypoint))
    return actions


def run(env: Any, steps: int, num_envs: int, record: list[Any] | None = None) -> float:
    """Env steps per second over ``steps`` vector steps (all worlds), timing ``step`` only."""
    obs, _ = env.reset(seed=0)
    elapsed = 0.0
    for step in range(steps):
        actions = push_actions(obs, step, num_envs)
        if record is not None:
            starts = [(e.model, e.data.qpos.copy(), e.data.qvel.copy(), e.data.act.copy()) for e in env.envs]
        start = time.perf_counter()
        obs, *_ = env.step(actions)
        elapsed += time.perf_counter() - start
        if record is not None:  # each world's start state, with the controls its step ended on
            record.extend(
                (*s, e.n_substeps, e.data.ctrl.copy()) for s, e in zip(starts, env.envs, strict=True)
            )
    env.close()
    return steps * num_envs / elapsed


def floor(states: list[Any]) -> float:
    """Env steps per second of the bare physics from the recorded states, one thread."""
    elapsed = 0.0
    datas: dict[int, mujoco.MjData] = {}
    for model, qpos, qvel, act, substeps, ctrl in states:
        data = datas.setdefault(id(model), mujoco.MjData(model))
        data.qpos[:], data.qvel[:], data.act[:], data.ctrl[:] = qpos, qvel, act, ctrl
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=substeps)
        elapsed += time.perf_counter() - start
    return len(states) / elapsed


def batched(num_envs: int, threads: int) -> OccludedGraspVectorEnv:
    env = gymnasium.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=threads
    )
    assert isinstance(env, OccludedGraspVectorEnv)
    return env


def gymnasium_vector(num_envs: int, mode: str) -> Any:
    return gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--num-envs", type=int, default=16, help="worlds (>= 1)")
    parser.add_argument("--steps", type=int, default=80, help="vector steps per case and repeat (>= 1)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per case (>= 1); medians are shown")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    for name in ("num_envs", "steps", "repeats"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: must be >= 1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    n, steps = args.num_envs, args.steps
    samples: dict[str, list[float]] = {k: [] for k in ("batched_1", "batched_2", "sync", "async", "floor")}
    for _ in range(args.repeats):
        states: list[Any] = []
        samples["batched_1"].append(run(batched(n, 1), steps, n, record=states))
        samples["floor"].append(floor(states))
        samples["batched_2"].append(run(batched(n, 2), steps, n))
        samples["sync"].append(run(gymnasium_vector(n, "sync"), steps, n))
        samples["async"].append(run(gymnasium_vector(n, "async"), steps, n))
    medians = {k: float(np.median(v)) for k, v in samples.items()}
    ratios = {
        "batched_1_over_floor": float(np.median(np.array(samples["batched_1"]) / np.array(samples["floor"]))),
        "batched_2_over_batched_1": float(
            np.median(np.array(samples["batched_2"]) / np.array(samples["batched_1"]))
        ),
        "batched_1_over_sync": medians["batched_1"] / medians["sync"],
        "batched_2_over_async": medians["batched_2"] / medians["async"],
    }
    print(f"{n} worlds, {steps} vector steps per case, {args.repeats} repeats (medians), {ENV_ID}, pushing")
    for key, value in medians.items():
        print(f"  {key:10s} {value:8.1f} env steps/s")
    for key, value in ratios.items():
        print(f"  {key:26s} {value:6.2f}")
    if args.json:
        write_json(
            args.json,
            {
                "env_id": ENV_ID,
                "num_envs": n,
                "steps": steps,
                "repeats": args.repeats,
                "env_steps_per_s": medians,
                "samples": samples,
                "ratios": ratios,
                "machine": describe_machine(),
            },
        )


if __name__ == "__main__":
    main()
