"""Fingerprint of a short training run's final networks, to compare torch thread counts.

Trains 1,400 Ground env steps (1,000 warm-up, then five updates per step: 2,000 updates of the
2 × 256 networks at batch 256) and prints a SHA-256 over the loss module's tensors. Two runs with
equal arguments print the same fingerprint; whether ``--threads 1`` and ``--threads 2`` do is
what this measures.

    python experiments/thread_fingerprint.py --threads 1 --seed 0 [--target-entropy-per-dim -1] \
        [--no-direct-loss]

``--gradients`` instead fills the buffer with the 1,000 warm-up steps, draws one batch, and
prints every loss and gradient that differs between one and two threads on that batch: where
the two thread counts part. ``MKL_CBWR=AUTO,STRICT`` in the environment makes MKL's matrix
products independent of the thread count.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
from pathlib import Path

import torch

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.trainer import Trainer

LOSS_KEYS = ("loss_actor", "loss_qvalue", "loss_alpha", "entropy")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--gradients", action="store_true", help="compare one batch's gradients at 1 and 2 threads"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target-entropy-per-dim", type=float, default=-1.0)
    parser.add_argument("--direct-loss", action=argparse.BooleanOptionalAction, default=True)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    config = TrainConfig(
        env_id="OccludedGrasp-Ground-v0",
        total_steps=1000 if args.gradients else 1400,
        warmup_steps=1000,
        updates_per_step=5,
        buffer_size=5000,
        vmap_critics=False,
        direct_loss=args.direct_loss,
        target_entropy_per_dim=args.target_entropy_per_dim,
        seed=args.seed,
        eval_interval=0,
        eval_episodes=1,
        checkpoint_minutes=1e6,
        progress=False,
        threads=args.threads,
    )
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, Path(tmp) / "run")
        trainer.run()
        if args.gradients:
            compare_gradients(trainer)
            return
        digest = hashlib.sha256()
        for _, tensor in sorted(trainer.loss.state_dict().items()):
            digest.update(tensor.detach().numpy().tobytes())
    print(
        f"threads={args.threads} seed={args.seed} target_entropy_per_dim={args.target_entropy_per_dim} "
        f"direct_loss={args.direct_loss} sha256={digest.hexdigest()[:16]}"
    )


def compare_gradients(trainer: Trainer) -> None:
    """Print the losses and gradients of one batch that differ between one and two threads."""
    sample = trainer.buffer.sample()
    named = [(name, p) for name, p in trainer.loss.named_parameters() if p.requires_grad]
    params = [p for _, p in named]
    results = {}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        torch.manual_seed(0)  # the same actor draws at both thread counts
        losses = trainer.loss_forward(sample.clone())
        total = losses["loss_actor"] + losses["loss_qvalue"] + losses["loss_alpha"]
        grads = torch.autograd.grad(total, params, allow_unused=True)
        results[threads] = ([losses[key].detach() for key in LOSS_KEYS], grads)
    (losses_1, grads_1), (losses_2, grads_2) = results[1], results[2]
    for key, one, two in zip(LOSS_KEYS, losses_1, losses_2, strict=True):
        print(f"{key}: max |1 thread - 2 threads| = {float((one - two).abs().max()):.3g}")
    for (name, _), one_g, two_g in zip(named, grads_1, grads_2, strict=True):
        if one_g is not None and two_g is not None and not torch.equal(one_g, two_g):
            gap = float((one_g - two_g).abs().max())
            print(f"gradient of {name} {tuple(one_g.shape)} differs: max {gap:.3g}")
    print("every other gradient is equal")


if __name__ == "__main__":
    main()
