"""The batched vector env against its physics floor and against Gymnasium's vector envs.

For N worlds (default 16) on the fast preset, with contact-rich pushing actions:

* ``batched, 1 thread`` and ``batched, 2 threads``: ``OccludedGraspVectorEnv`` (``gymnasium.make_vec
  (..., vectorization_mode="vector_entry_point", num_threads=T)``);
* ``sync`` and ``async``: Gymnasium's ``SyncVectorEnv`` and ``AsyncVectorEnv`` over N single envs
  (the async one in N worker processes);
* ``processes, 2``: the one-thread batched env in two processes, half of the worlds each, started
  together: what two cores give on the same work without sharing a process (the yardstick for
  ``batched, 2 threads``);
* the physics floor: the one-thread batched run replayed with plain ``mj_step`` (two substeps
  per torque update, one world at a time, one thread), from each world's recorded start state with
  the torques the controller applied at every update: the same physics as the run, without the
  controller, Python or observations. The replay must reproduce the run's final states bit for
  bit, or the benchmark stops (a floor of other physics would be no floor).

Each case runs ``--repeats`` times, interleaved; medians are reported.

    python benchmarks/bench_vector.py [--num-envs 16] [--steps 80] [--repeats 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from pathlib import Path
from typing import Any
from unittest import mock

import gymnasium
import mujoco
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_env import control_loop
from occluded_grasp_env.env import MAX_EPISODE_STEPS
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


def run(env: Any, steps: int, num_envs: int, seed: int = 0, start: Any = None) -> float:
    """Env steps per second over ``steps`` vector steps (all worlds), timing ``step`` only.
    ``start``: a barrier to wait at once warmed up (runs in other processes start together)."""
    obs, _ = env.reset(seed=seed)
    # Untimed: the first step loads the compiled control loop (in each of AsyncVectorEnv's processes).
    obs, *_ = env.step(push_actions(obs, 0, num_envs))
    if start is not None:
        start.wait()
    elapsed = 0.0
    for step in range(steps):
        actions = push_actions(obs, step, num_envs)
        start = time.perf_counter()
        obs, *_ = env.step(actions)
        elapsed += time.perf_counter() - start
    env.close()
    return steps * num_envs / elapsed


def _recording_loop(log: dict[int, list[np.ndarray]]) -> Any:
    """Stands in for the env's compiled control loop while a run is recorded: every torque
    update of a world logs that world's controls (keyed by its MjData), then the loop runs."""
    real_loop = control_loop.run_impedance_ticks

    def loop(
        model: mujoco.MjModel,
        data: mujoco.MjData,
        ids: Any,
        controller: Any,
        goals: np.ndarray,
        substeps: int,
        current: bool,
        torque_log: np.ndarray | None = None,
    ) -> None:
        torques = np.empty((len(goals), len(ids.arm_ctrl)))
        before = data.ctrl.copy()
        real_loop(model, data, ids, controller, goals, substeps, current, torques)
        for row in torques:
            ctrl = before.copy()
            ctrl[ids.arm_ctrl] = row
            log.setdefault(id(data), []).append(ctrl)

    return loop


_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
#: What the replay must reproduce: the dynamic state (the env moves the cosmetic target's mocap
#: body between steps, so the full integration state differs there by design).
_CHECK = mujoco.mjtState.mjSTATE_PHYSICS | mujoco.mjtState.mjSTATE_WARMSTART
#: Per world and env step: its model, start state, the controls of every torque update, end state.
World = tuple[mujoco.MjModel, np.ndarray, list[np.ndarray], np.ndarray]


def record(num_envs: int, steps: int) -> list[World]:
    """``run``'s one-thread batched run again, untimed, without autoreset (so that each
    episode's last state stays readable) but with the same resets; per world and env step:
    model, start state, the controls of every torque update, and the state it ended in."""
    env = gymnasium.make_vec(
        ENV_ID,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        num_threads=1,
        autoreset_mode="disabled",
    )
    vec = env.unwrapped
    assert isinstance(vec, OccludedGraspVectorEnv)
    worlds: list[World] = []
    for step in range(steps):
        if step % MAX_EPISODE_STEPS == 0:  # as run's autoreset: the seed once, then each world's stream
            obs, _ = env.reset(seed=0 if step == 0 else None)
        log: dict[int, list[np.ndarray]] = {}
        starts = [_state(e.model, e.data) for e in vec.envs]
        with mock.patch("occluded_grasp_env.env.run_impedance_ticks", _recording_loop(log)):
            obs, _, terminated, _, info = env.step(push_actions(obs, step, num_envs))
        if np.any(info.get("physics_error", False)) or np.any(terminated):
            raise RuntimeError(f"a world blew up or terminated at step {step}")
        for e, start in zip(vec.envs, starts, strict=True):
            worlds.append((e.model, start, log[id(e.data)], _state(e.model, e.data, _CHECK)))
    env.close()
    return worlds


def _state(model: mujoco.MjModel, data: mujoco.MjData, spec: int = _STATE) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def floor(worlds: list[World], substeps: int, ticks_per_step: int, num_envs: int) -> float:
    """Env steps per second of the bare physics of the recorded run, one thread, each world
    through its whole env step in turn."""
    elapsed = 0.0
    updates = 0
    for first in range(0, len(worlds), num_envs):  # the worlds of one env step
        group = worlds[first : first + num_envs]
        datas = []
        for model, start, _, _ in group:
            datas.append(mujoco.MjData(model))
            mujoco.mj_setState(model, datas[-1], start, _STATE)
        begin = time.perf_counter()
        for (model, _, controls, _), data in zip(group, datas, strict=True):
            for ctrl in controls:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data, substeps)
        elapsed += time.perf_counter() - begin
        updates += sum(len(controls) for _, _, controls, _ in group)
        for (model, _, _, final), data in zip(group, datas, strict=True):
            if not np.array_equal(_state(model, data, _CHECK), final):
                raise RuntimeError(
                    "the replay did not reproduce the recorded run: the floor would be other physics"
                )
    return updates / ticks_per_step / elapsed


def batched(num_envs: int, threads: int) -> OccludedGraspVectorEnv:
    env = gymnasium.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=threads
    )
    assert isinstance(env, OccludedGraspVectorEnv)
    return env


def _half(num_envs: int, seed: int, steps: int, start: Any, rates: Any) -> None:
    rates.put(run(batched(num_envs, 1), steps, num_envs, seed=seed, start=start))


def two_processes(num_envs: int, steps: int) -> float:
    """Env steps per second of two one-thread batched envs in two processes (worlds 0 … n/2 − 1
    and n/2 … n − 1: the same worlds as one batched env of ``num_envs``), timed together."""
    context = multiprocessing.get_context("spawn")
    start, rates = context.Barrier(2), context.Queue()
    half = num_envs // 2
    halves = [(half, 0), (num_envs - half, half)]
    workers = [context.Process(target=_half, args=(n, seed, steps, start, rates)) for n, seed in halves]
    for worker in workers:
        worker.start()
    total = sum(rates.get() for _ in workers)
    for worker in workers:
        worker.join()
    return float(total)


def gymnasium_vector(num_envs: int, mode: str) -> Any:
    return gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--num-envs", type=int, default=16, help="worlds (>= 2)")
    parser.add_argument("--steps", type=int, default=80, help="vector steps per case and repeat (>= 1)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per case (>= 1); medians are shown")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    for name in ("num_envs", "steps", "repeats"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: must be >= 1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    n, steps = args.num_envs, args.steps
    if n < 2:
        parser.error(f"--num-envs {n}: must be >= 2 (two processes take half of the worlds each)")
    cases = ("batched_1", "batched_2", "processes_2", "sync", "async", "floor")
    samples: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeats):
        worlds = record(n, steps)
        probe = batched(1, 1).envs[0]
        substeps, ticks = probe.control_substeps, probe.ticks_per_step
        samples["floor"].append(floor(worlds, substeps, ticks, n))
        samples["batched_1"].append(run(batched(n, 1), steps, n))
        samples["batched_2"].append(run(batched(n, 2), steps, n))
        samples["processes_2"].append(two_processes(n, steps))
        samples["sync"].append(run(gymnasium_vector(n, "sync"), steps, n))
        samples["async"].append(run(gymnasium_vector(n, "async"), steps, n))
    medians = {k: float(np.median(v)) for k, v in samples.items()}
    ratios = {
        "batched_1_over_floor": float(np.median(np.array(samples["batched_1"]) / np.array(samples["floor"]))),
        "batched_2_over_batched_1": float(
            np.median(np.array(samples["batched_2"]) / np.array(samples["batched_1"]))
        ),
        "processes_2_over_batched_1": float(
            np.median(np.array(samples["processes_2"]) / np.array(samples["batched_1"]))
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
