"""Training-loop throughput next to a bare update loop and a bare env loop, in the same run.

The training loop's time splits into env stepping, learning (sampling + gradient steps) and
everything else (the collector, policy inference, buffer writes, logging): that last share is the
loop's own overhead. The bare loops measure the first two alone: plain ``env.step`` on the
Gymnasium env and ``Trainer.update(buffer.sample())`` on the filled buffer.

    python benchmarks/bench_agents.py [--steps 2000] [--hidden 256 256] [--batch 256] [--utd 1]
    python benchmarks/bench_agents.py --recipe ground-curriculum --env-id OccludedGrasp-Ground-v1

With ``--recipe`` the loop runs that recipe's settings (curriculum, critics, updates per step),
the shape options overriding it only where given.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_agents.recipes import recipe_config
from occluded_grasp_agents.trainer import Trainer


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=2000, help="env steps measured after the warm-up")
    parser.add_argument("--recipe", help="time this named recipe instead of the base settings")
    parser.add_argument("--hidden", type=int, nargs="+", help="hidden sizes (base: 256 256)")
    parser.add_argument("--batch", type=int, help="batch size (base: 256)")
    parser.add_argument("--utd", type=float, help="updates per env step (base: 1)")
    parser.add_argument("--env-id", default="OccludedGrasp-Ground-v0")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    warmup = 400
    with tempfile.TemporaryDirectory() as tmp:
        given = {"hidden_sizes": args.hidden, "batch_size": args.batch, "updates_per_step": args.utd}
        shape = {name: value for name, value in given.items() if value is not None}
        loop: dict[str, Any] = {
            "total_steps": warmup + args.steps,
            "warmup_steps": warmup,
            "buffer_size": warmup + args.steps,
            "eval_interval": 0,
            "eval_episodes": 1,
            "checkpoint_minutes": 1e6,
            "progress": False,
            "threads": args.threads,
        }
        # The "base" recipe is TrainConfig's defaults (256 x 256, batch 256, one update per step).
        config = recipe_config(args.env_id, args.recipe or "base", **shape, **loop)
        trainer = Trainer(config, Path(tmp) / "run")
        start = time.perf_counter()
        progress = trainer.run()
        total = time.perf_counter() - start
        save_start = time.perf_counter()
        trainer.save()
        save_s = time.perf_counter() - save_start
        eval_s = float(progress.last_eval["eval_seconds"]) if progress.last_eval else 0.0
        loop_s = total - save_s - eval_s
        updates = progress.updates
        in_loop = {
            name: float(sum(float(line.split(",")[1]) for line in csv.read_text().splitlines()))
            for name in ("collect_seconds", "update_seconds")
            for csv in [Path(tmp) / "run" / "logs" / "csv" / "scalars" / "train" / f"{name}.csv"]
        }

        # Bare update loop: the same number of updates on the filled buffer.
        start = time.perf_counter()
        for _ in range(updates):
            trainer.update(trainer.buffer.sample())
        update_s = time.perf_counter() - start

    # Bare env loop: the same number of plain env steps, fixed action, resets every 40 steps.
    env = gymnasium.make(args.env_id, **config.env_kwargs)
    env.reset(seed=0)
    action = np.zeros_like(env.action_space.sample())
    start = time.perf_counter()
    for t in range(progress.env_steps):
        if t and t % 40 == 0:
            env.reset()
        env.step(action)
    env_s = time.perf_counter() - start

    overhead = loop_s - update_s - env_s
    result = {
        "torch_threads": torch.get_num_threads(),
        "recipe": args.recipe,
        "hidden": list(config.hidden_sizes),
        "batch": config.batch_size,
        "utd": config.updates_per_step,
        "env_steps": progress.env_steps,
        "updates": updates,
        "loop_seconds": loop_s,
        "bare_update_seconds": update_s,
        "bare_env_seconds": env_s,
        "loop_env_steps_per_s": progress.env_steps / loop_s,
        "loop_updates_per_s": updates / loop_s,
        "bare_updates_per_s": updates / update_s,
        "bare_env_steps_per_s": progress.env_steps / env_s,
        "overhead_share": overhead / loop_s,
        "in_loop_collect_seconds": in_loop["collect_seconds"],
        "in_loop_update_seconds": in_loop["update_seconds"],
    }
    print(
        f"{progress.env_steps} env steps, {updates} updates (recipe {args.recipe or 'base'}, "
        f"nets {result['hidden']}, batch {result['batch']}, UTD {result['utd']}, "
        f"{result['torch_threads']} torch threads)"
    )
    print(
        f"training loop : {loop_s:7.1f} s  {result['loop_env_steps_per_s']:7.1f} env steps/s  "
        f"{result['loop_updates_per_s']:6.1f} updates/s"
    )
    print(f"bare updates  : {update_s:7.1f} s  {result['bare_updates_per_s']:6.1f} updates/s")
    print(f"bare env      : {env_s:7.1f} s  {result['bare_env_steps_per_s']:7.1f} env steps/s")
    print(f"loop overhead : {overhead:7.1f} s  {100 * result['overhead_share']:.1f} % of the loop")
    print(
        f"inside the loop: collection {in_loop['collect_seconds']:.1f} s (bare env {env_s:.1f} s), "
        f"updates {in_loop['update_seconds']:.1f} s (bare {update_s:.1f} s), "
        f"bookkeeping {loop_s - in_loop['collect_seconds'] - in_loop['update_seconds']:.1f} s"
    )
    if args.json:
        write_json(args.json, {**result, "machine": describe_machine(), "args": vars(args) | {"json": None}})


if __name__ == "__main__":
    main()
