"""Milliseconds per CrossQ update (the ``crossq`` recipe), and what its speed-ups bring.

Fills a buffer with 1,000 warm-up steps of the Ground env, then times ``Trainer.update`` on
pre-drawn batches of the ``crossq`` recipe's networks for three settings, each measured
``--repeats`` times in turn (the median is reported; this machine's noise is ±10–20 %):

- ``torchrl-vmap``: TorchRL's ``BatchRenorm1d`` and the twin critics under ``torch.vmap``
  (how the recipe ran before);
- ``torchrl-loop``: TorchRL's ``BatchRenorm1d``, the critics looped (``--no-vmap-critics``);
- ``fused-loop``: ``WarmupFusedBatchRenorm1d`` (one native batch-norm call during the warm-up,
  all of a 60k-step run), the critics looped: the recipe as it is.

The update alternates critic-only steps with actor turns (``policy_delay`` 3), as in training.

    python benchmarks/bench_crossq_update.py [--threads 1] [--updates 150] [--repeats 3]
        [--json docs/experiments/data/bench-crossq-update.json]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import torch
from torchrl.modules import BatchRenorm1d

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_agents.models import WarmupFusedBatchRenorm1d
from occluded_grasp_agents.recipes import recipe_config
from occluded_grasp_agents.trainer import Trainer

SETTINGS = ("torchrl-vmap", "torchrl-loop", "fused-loop")


def make_trainer(setting: str, threads: int, out: Path) -> Trainer:
    config = recipe_config(
        "OccludedGrasp-Ground-v1",
        "crossq",
        total_steps=1000,
        warmup_steps=1000,
        eval_interval=0,
        eval_episodes=1,
        checkpoint_minutes=1e6,
        progress=False,
        threads=threads,
        buffer_size=2000,
        logger="csv",
        vmap_critics=setting == "torchrl-vmap",
    )
    trainer = Trainer(config, out)
    if setting.startswith("torchrl"):
        # CrossQLoss keeps the critic module outside its registered children.
        swapped = 0
        for module in trainer.loss.qvalue_network.modules():
            if isinstance(module, WarmupFusedBatchRenorm1d):
                module.__class__ = BatchRenorm1d  # the same parameters and buffers
                swapped += 1
        if not swapped:
            raise RuntimeError("found no batch-renorm layer in the critic to swap")
    return trainer


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--updates", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        trainers = {s: make_trainer(s, args.threads, Path(tmp) / s) for s in SETTINGS}
        for trainer in trainers.values():
            trainer.run()  # the warm-up collection only
        torch.manual_seed(0)
        batches = [trainers["fused-loop"].buffer.sample() for _ in range(30)]
        times: dict[str, list[float]] = {s: [] for s in SETTINGS}
        for _ in range(args.repeats):
            for setting, trainer in trainers.items():
                for i in range(9):  # warm-up: three actor turns
                    trainer.update(batches[i % len(batches)])
                start = time.perf_counter()
                for i in range(args.updates):
                    trainer.update(batches[i % len(batches)])
                times[setting].append((time.perf_counter() - start) / args.updates * 1e3)
    result: dict[str, Any] = {
        "command": "python benchmarks/bench_crossq_update.py "
        f"--threads {args.threads} --updates {args.updates} --repeats {args.repeats}",
        "machine": describe_machine(),
        "threads": args.threads,
        "ms_per_update": {s: round(statistics.median(t), 2) for s, t in times.items()},
        "ms_per_update_all": {s: [round(x, 2) for x in t] for s, t in times.items()},
    }
    base = result["ms_per_update"]["torchrl-vmap"]
    for setting in SETTINGS:
        ms = result["ms_per_update"][setting]
        print(f"{setting:13s} {ms:6.2f} ms per update ({ms / base:.2f} of torchrl-vmap)")
    if args.json is not None:
        write_json(args.json, result)


if __name__ == "__main__":
    main()
