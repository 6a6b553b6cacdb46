"""A sweep's runs as Ray tasks: one run per task, retried from its checkpoint if its worker is lost.

Each task starts (or resumes) one seed's ``occluded-grasp-train`` in its own process on whichever
node Ray picks, exactly as the local sweep does, and returns what the run left. When a worker or
its node dies, Ray runs the task again (up to ``retries`` times); the new attempt finds the run's
last checkpoint and resumes from it, provided the sweep folder is on a filesystem every node
shares. On per-node disks a retried run that lands on another node starts over, and the
results are gathered from what the tasks return.
"""

from __future__ import annotations

import ctypes
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any, Final, TypeVar

from occluded_grasp_agents.ray_support import ray_connection

T = TypeVar("T")
#: ``prctl`` option: the signal the kernel sends a process when the thread that started it exits.
_PR_SET_PDEATHSIG: Final = 1


def kill_with_parent() -> None:
    """In the training process, before it starts: die when the Ray worker that started it dies.

    Without it a run outlives a killed worker, and the retried task would start a second run
    in the same folder. Linux only (``prctl``); elsewhere a lost worker's run is left running.
    """
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _task(run: Callable[..., T], seed: int) -> T:
    return run(seed, log=lambda line: print(line, flush=True), child_setup=kill_with_parent)


def run_on_ray(
    run: Callable[..., T],
    seeds: Sequence[int],
    *,
    address: str,
    retries: int,
    cpus_per_run: int,
    log: Callable[[str], None] = print,
) -> list[T]:
    """``run(seed, log=..., child_setup=...)`` for every seed as a Ray task; results in seed order.

    Each task asks for ``cpus_per_run`` CPUs and no GPU, and gets a fresh worker process
    (``max_calls=1``: no torch threads or env state carried from one run into the next).
    """
    with ray_connection(address) as ray:
        remote: Any = ray.remote(num_cpus=cpus_per_run, num_gpus=0, max_retries=retries, max_calls=1)(_task)
        by_ref = {remote.remote(run, seed): seed for seed in seeds}
        cpus = ray.cluster_resources().get("CPU", 0)
        log(f"{len(by_ref)} runs sent to Ray ({cpus:.0f} CPUs in the cluster, {cpus_per_run} per run)")
        results: dict[int, T] = {}
        pending = list(by_ref)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            seed = by_ref[done[0]]
            try:
                results[seed] = ray.get(done[0])
            except ray.exceptions.RayError as err:
                for ref in pending:
                    ray.cancel(ref, force=True)
                first_line = str(err).strip().splitlines()[0] if str(err).strip() else ""
                raise RuntimeError(
                    f"seed {seed}: its Ray task failed ({type(err).__name__}: {first_line}) after "
                    f"{retries} retries; rerun the sweep to resume the unfinished runs"
                ) from err
            log(f"seed {seed}: returned from Ray")
        return [results[seed] for seed in seeds]
