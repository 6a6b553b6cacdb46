"""Scale-out on this machine: collection in worker processes, the training loop with them, sweeps.

Three measurements, each through the trainer or the sweep command a user runs:

- ``collection``: env steps/s of collection alone (no updates: the warm-up never ends) in the
  trainer's process, with K = 1 and 2 worker processes (TorchRL's ``MultiSyncCollector`` /
  ``MultiAsyncCollector``) and K = 2 Ray collectors on a local Ray;
- ``loop``: the training loop at the Ground recipe's five updates per env step, one process
  against K = 2 workers, env steps/s and updates/s after the warm-up;
- ``sweep``: wall time of a four-seed sweep of a short recipe, serial, ``--parallel 2`` and as
  Ray tasks on a local Ray.

    python benchmarks/bench_scaleout.py [--parts collection loop sweep] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_agents.recipes import recipe_config
from occluded_grasp_agents.trainer import Trainer

ENV_ID = "OccludedGrasp-Ground-v1"
#: (label, collectors, collector_mode, ray_address)
COLLECTION_SETUPS = [
    ("in the trainer's process", 1, "sync", ""),
    ("2 workers, sync", 2, "sync", ""),
    ("2 workers, async", 2, "async", ""),
    ("2 Ray collectors (local Ray), sync", 2, "sync", "local"),
]
LOOP_SETUPS = COLLECTION_SETUPS[:3]
#: A short recipe for the sweep timing: Side's, 1,200 env steps, two 5-episode evaluations.
SWEEP_ARGS = [
    *("--env-id", "OccludedGrasp-Side-v1", "--total-steps", "1200", "--warmup-steps", "400"),
    *("--eval-interval", "600", "--eval-episodes", "5", "--threads", "1", "--no-progress"),
    *("--logger", "csv"),
]


def _csv_column(run: Path, name: str) -> list[float]:
    path = run / "logs" / "csv" / "scalars" / "train" / f"{name}.csv"
    return [float(line.split(",")[1]) for line in path.read_text().splitlines() if line]


def _frames(run: Path) -> list[float]:
    """Env steps of each batch (the logs' step column is the running total)."""
    path = run / "logs" / "csv" / "scalars" / "train" / "collect_seconds.csv"
    steps = [int(line.split(",")[0]) for line in path.read_text().splitlines() if line]
    return [float(b - a) for a, b in zip([0, *steps[:-1]], steps, strict=True)]


def _train(out: Path, **overrides: Any) -> Trainer:
    config = recipe_config(
        ENV_ID,
        eval_interval=0,
        eval_episodes=1,
        checkpoint_minutes=1e6,
        progress=False,
        logger="csv",
        **overrides,
    )
    trainer = Trainer(config, out)
    trainer.run()
    return trainer


def collection(steps: int) -> list[dict[str, Any]]:
    """Collection alone: the warm-up outlasts the run, so no update ever runs."""
    rows = []
    for label, collectors, mode, ray in COLLECTION_SETUPS:
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            _train(
                run,
                total_steps=steps,
                warmup_steps=10 * steps,
                collectors=collectors,
                collector_mode=mode,
                ray_address=ray,
                threads=1,
            )
            frames, seconds = _frames(run), _csv_column(run, "collect_seconds")
        # The first batch of every setup starts the workers (and Ray); leave it out.
        rate = sum(frames[1:]) / sum(seconds[1:])
        rows.append({"setup": label, "collectors": collectors, "env_steps_per_s": rate})
        print(f"collection, {label:38s}: {rate:7.1f} env steps/s", flush=True)
    return rows


def loop(steps: int, warmup: int) -> list[dict[str, Any]]:
    """The Ground recipe's loop (five updates per env step, one torch thread for the learner)."""
    rows = []
    for label, collectors, mode, ray in LOOP_SETUPS:
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            start = time.perf_counter()
            trainer = _train(
                run,
                total_steps=warmup + steps,
                warmup_steps=warmup,
                collectors=collectors,
                collector_mode=mode,
                ray_address=ray,
                threads=1,
            )
            wall = time.perf_counter() - start
            frames = _frames(run)
            collect, update = _csv_column(run, "collect_seconds"), _csv_column(run, "update_seconds")
            updates = _csv_column(run, "updates")
        learning = [i for i, n in enumerate(updates) if n > 0]  # the batches after the warm-up
        seconds = sum(collect[i] + update[i] for i in learning)
        row: dict[str, Any] = {
            "setup": label,
            "collectors": collectors,
            "env_steps_per_s": sum(frames[i] for i in learning) / seconds,
            "updates_per_s": sum(updates[i] for i in learning) / seconds,
            "collect_share": sum(collect[i] for i in learning) / seconds,
            "updates": trainer.progress.updates,
            "wall_seconds": wall,
        }
        rows.append(row)
        print(
            f"loop, {label:26s}: {row['env_steps_per_s']:6.1f} env steps/s, "
            f"{row['updates_per_s']:6.1f} updates/s, "
            f"waiting on collection {100 * row['collect_share']:.0f} %",
            flush=True,
        )
    return rows


def sweep(seeds: str) -> list[dict[str, Any]]:
    """Wall time of one short four-seed sweep, three ways (each in a fresh sweep folder)."""
    rows = []
    for label, options in [
        ("serial", ["--parallel", "1"]),
        ("--parallel 2", ["--parallel", "2"]),
        ("Ray tasks, local Ray", ["--ray-address", "local"]),
    ]:
        with tempfile.TemporaryDirectory() as tmp:
            command = [
                *(sys.executable, "-m", "occluded_grasp_agents.cli", "sweep"),
                *("--out", str(Path(tmp) / "sweep"), "--seeds", seeds, *options, "--", *SWEEP_ARGS),
            ]
            start = time.perf_counter()
            subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - start
        rows.append({"setup": label, "wall_seconds": wall})
        print(f"sweep of seeds {seeds}, {label:22s}: {wall:6.1f} s", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--parts", nargs="+", default=["collection", "loop", "sweep"])
    parser.add_argument("--collection-steps", type=int, default=3200)
    parser.add_argument("--loop-steps", type=int, default=800, help="env steps measured after the warm-up")
    parser.add_argument("--loop-warmup", type=int, default=400)
    parser.add_argument("--seeds", default="0-3")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    result: dict[str, Any] = {"env_id": ENV_ID, "machine": describe_machine()}
    if "collection" in args.parts:
        result["collection"] = collection(args.collection_steps)
    if "loop" in args.parts:
        result["loop"] = loop(args.loop_steps, args.loop_warmup)
    if "sweep" in args.parts:
        result["sweep"] = {"seeds": args.seeds, "train_args": SWEEP_ARGS, "runs": sweep(args.seeds)}
    if args.json:
        write_json(args.json, {**result, "args": {k: v for k, v in vars(args).items() if k != "json"}})


if __name__ == "__main__":
    main()
