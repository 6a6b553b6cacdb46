"""Where two threads of the batched vector env lose against two processes.

Runs ``benchmarks/bench_vector.py``'s pushing episodes (16 worlds, Ground -v1, fast preset) as:

* ``1 thread``: the vector env on one thread;
* ``2 threads``: the vector env as shipped (two threads take worlds from a shared queue);
* ``2 threads, fixed halves``: each thread always steps the same half of the worlds;
* ``2 threads, fixed halves, pinned``: the same, each thread pinned to its own core (Linux);
* ``2 processes``: one one-thread vector env of half of the worlds in each of two processes.

For the in-process cases it also prints how long a call of the compiled control loop takes, in
wall time (the loop plus the wait to take the GIL back after it) and in the calling thread's CPU
time (``time.thread_time``: the loop's own work, without the wait). Their difference is time lost
to the GIL hand-over; a CPU time that grows with the thread count is the loop itself running
slower. On Linux it also counts the machine's TLB shootdowns during each case (from
``/proc/interrupts``): a thread that unmaps memory interrupts every other core running the same
process, which two processes would not suffer.

    python experiments/thread_scaling.py [--repeats 4] [--steps 60]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env import control_loop
from occluded_grasp_env.vector_physics import WorldStepper

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_vector import ENV_ID, run, two_processes

NUM_ENVS = 16
_compiled_loop = control_loop._impedance_ticks
_loop_seconds: list[tuple[float, float]] = []  # (wall, thread CPU) per call


def _timed_loop(*args: Any) -> None:
    start, cpu = time.perf_counter(), time.thread_time()
    _compiled_loop(*args)
    _loop_seconds.append((time.perf_counter() - start, time.thread_time() - cpu))


def _fixed_halves(pin: bool) -> Callable[..., list[Any]]:
    """A ``WorldStepper._map`` that gives the first half of the worlds to the calling thread and
    the second to one pool thread, every step (optionally each pinned to its own core)."""

    def map_halves(self: WorldStepper, work: Callable[[Any], Any], envs: list[Any]) -> list[Any]:
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1)
            if pin:
                self._pool.submit(os.sched_setaffinity, 0, {1}).result()
                os.sched_setaffinity(0, {0})
        half = len(envs) // 2
        results: list[Any] = [None] * len(envs)

        def block(first: int, last: int) -> None:
            for i in range(first, last):
                results[i] = work(envs[i])

        other = self._pool.submit(block, half, len(envs))
        block(0, half)
        other.result()
        return results

    return map_halves


Timing = tuple[float, float, float]  # env steps/s, ms per loop call (wall), ms (thread CPU)


def tlb_shootdowns() -> int | None:
    """The machine's TLB shootdowns so far, over all cores (Linux; None elsewhere)."""
    try:
        with open("/proc/interrupts") as interrupts:
            for line in interrupts:
                name, *counts = line.split()
                if name == "TLB:":
                    return sum(int(count) for count in counts if count.isdigit())
    except OSError:
        pass
    return None


def in_process(threads: int, steps: int, stepper_map: Callable[..., list[Any]] | None) -> Timing:
    """Env steps/s and the mean milliseconds per compiled-loop call, wall and thread CPU."""
    shipped = WorldStepper._map
    if stepper_map is not None:
        WorldStepper._map = stepper_map  # type: ignore[method-assign]
    _loop_seconds.clear()
    try:
        env = gymnasium.make_vec(
            ENV_ID, num_envs=NUM_ENVS, vectorization_mode="vector_entry_point", num_threads=threads
        )
        rate = run(env, steps, NUM_ENVS)
    finally:
        WorldStepper._map = shipped  # type: ignore[method-assign]
        if hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(0, range(os.cpu_count() or 1))
    wall, cpu = 1e3 * np.mean(np.array(_loop_seconds), axis=0)
    return rate, float(wall), float(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=4, help="interleaved repeats (>= 1)")
    parser.add_argument("--steps", type=int, default=60, help="vector steps per case and repeat (>= 1)")
    args = parser.parse_args()
    if args.repeats < 1 or args.steps < 1:
        parser.error(f"--repeats {args.repeats}, --steps {args.steps}: both must be >= 1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    control_loop._impedance_ticks = _timed_loop  # type: ignore[assignment]
    cases: dict[str, Callable[[], Timing]] = {
        "1 thread": lambda: in_process(1, args.steps, None),
        "2 threads": lambda: in_process(2, args.steps, None),
        "2 threads, fixed halves": lambda: in_process(2, args.steps, _fixed_halves(pin=False)),
        "2 processes": lambda: (two_processes(NUM_ENVS, args.steps), float("nan"), float("nan")),
    }
    if hasattr(os, "sched_setaffinity") and (os.cpu_count() or 1) >= 2:
        cases["2 threads, fixed halves, pinned"] = lambda: in_process(2, args.steps, _fixed_halves(pin=True))
    in_process(1, 1, None)  # loads the compiled loop, so that no case's timing includes it
    rates: dict[str, list[float]] = {name: [] for name in cases}
    loop_ms: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    shootdowns: dict[str, int] = dict.fromkeys(cases, 0)
    counts_tlb = tlb_shootdowns() is not None
    for repeat in range(args.repeats):
        for name, case in cases.items():
            before = tlb_shootdowns()
            rate, wall, cpu = case()
            if counts_tlb:
                shootdowns[name] += (tlb_shootdowns() or 0) - (before or 0)
            rates[name].append(rate)
            loop_ms[name].append((wall, cpu))
        one = rates["1 thread"][-1]
        ratios = ", ".join(f"{name} {r[-1] / one:.2f}x" for name, r in rates.items())
        print(f"repeat {repeat}: {ratios}", flush=True)
    baseline = np.array(rates["1 thread"])
    print(f"{NUM_ENVS} worlds, {args.steps} vector steps, {args.repeats} repeats (medians over repeats)")
    for name in cases:
        ratio = float(np.median(np.array(rates[name]) / baseline))
        wall, cpu = np.median(np.array(loop_ms[name]), axis=0)
        loop = "" if np.isnan(wall) else f", compiled loop {wall:.2f} ms per call ({cpu:.2f} ms thread CPU)"
        tlb = f", {shootdowns[name]} TLB shootdowns in all" if counts_tlb else ""
        print(f"  {name:32s} {np.median(rates[name]):6.0f} env steps/s, {ratio:.2f}x one thread{loop}{tlb}")


if __name__ == "__main__":
    main()
