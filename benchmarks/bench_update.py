"""Milliseconds per SAC update, as shipped and with the speed-ups TorchRL and torch offer.

Fills a buffer with 400 warm-up steps of the Ground env, then times ``Trainer.update`` on
pre-drawn batches for each variant in turn (each applied on top of the previous ones):

- ``base``: the shipped loss and optimizers;
- ``foreach``: Adam's multi-tensor (``foreach``) implementation;
- ``novmap``: ``SACLoss`` with ``deactivate_vmap=True`` (a loop over the twin critics);
- ``direct``: ``--direct-loss``, the same arithmetic without TorchRL's per-call overhead (needs
  ``novmap`` before it);
- ``compile``: ``torch.compile`` of the loss (the module, or the direct loss after ``direct``;
  the compilation time is printed too).

Before those, it times drawing the minibatches themselves: one ``buffer.sample()`` per update
against ``sample_minibatches`` (all of a collection's minibatches in one call, as
``--batched-sampling`` does).

    python benchmarks/bench_update.py [--threads 1] [--updates 300]
        [--variants base foreach novmap direct compile] [--hidden-sizes 256 256] [--batch-size 256]

``--hidden-sizes`` and ``--batch-size`` time other networks and minibatches (an update's cost
is mostly its matrix products at the shipped width, mostly per-call overhead at half of it).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import torch

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.direct_loss import DirectSACLoss
from occluded_grasp_agents.her import sample_minibatches
from occluded_grasp_agents.trainer import Trainer

VARIANTS = ("base", "foreach", "novmap", "direct", "compile")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--hidden-sizes", type=int, nargs="+", default=TrainConfig().hidden_sizes)
    parser.add_argument("--batch-size", type=int, default=TrainConfig().batch_size)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory() as tmp:
        config = TrainConfig(
            env_id="OccludedGrasp-Ground-v0",
            total_steps=400,
            warmup_steps=400,
            eval_interval=0,
            eval_episodes=1,
            checkpoint_minutes=1e6,
            progress=False,
            threads=args.threads,
            buffer_size=1000,
            hidden_sizes=args.hidden_sizes,
            batch_size=args.batch_size,
        )
        trainer = Trainer(config, Path(tmp) / "run")
        trainer.run()
        batches = [trainer.buffer.sample() for _ in range(50)]

        start = time.perf_counter()
        for _ in range(args.updates):
            trainer.buffer.sample()
        one_by_one = (time.perf_counter() - start) / args.updates * 1e3
        start = time.perf_counter()
        sample_minibatches(trainer.buffer, config.batch_size, args.updates).unbind(0)
        together = (time.perf_counter() - start) / args.updates * 1e3
        print(f"sampling {one_by_one:6.2f} ms per minibatch one by one, {together:.2f} ms drawn together")

        def ms_per_update() -> float:
            for i in range(20):  # warm-up
                trainer.update(batches[i % len(batches)])
            start = time.perf_counter()
            for i in range(args.updates):
                trainer.update(batches[i % len(batches)])
            return float((time.perf_counter() - start) / args.updates * 1e3)

        for variant in args.variants:
            if variant == "foreach":
                for group in trainer.optimizer.param_groups:
                    group["foreach"] = True
            elif variant == "novmap":
                trainer.loss.deactivate_vmap = True
                trainer.loss._make_vmap()
            elif variant == "direct":
                trainer.loss_forward = DirectSACLoss(trainer.loss)
            elif variant == "compile":
                trainer.loss_forward = torch.compile(trainer.loss_forward)
                start = time.perf_counter()
                trainer.update(batches[0])
                print(f"compile: {time.perf_counter() - start:.1f} s for the first update")
            width = "x".join(map(str, args.hidden_sizes))
            print(
                f"{variant:8s} {ms_per_update():6.2f} ms per update ({args.threads} threads, "
                f"hidden {width}, batch {args.batch_size})",
                flush=True,
            )


if __name__ == "__main__":
    main()
