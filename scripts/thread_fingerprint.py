"""Fingerprint of a short training run's final networks, to compare torch thread counts.

Trains 1,400 Ground env steps (1,000 warm-up, then five updates per step: 2,000 updates of the
2 × 256 networks at batch 256) and prints a SHA-256 over the loss module's tensors. Two runs with
equal arguments print the same fingerprint; whether ``--threads 1`` and ``--threads 2`` do is
what this measures.

    python scripts/thread_fingerprint.py --threads 1 --seed 0 [--target-entropy-per-dim -1] [--no-direct-loss]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
from pathlib import Path

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.trainer import Trainer


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target-entropy-per-dim", type=float, default=-1.0)
    parser.add_argument("--direct-loss", action=argparse.BooleanOptionalAction, default=True)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    config = TrainConfig(
        env_id="OccludedGrasp-Ground-v0",
        total_steps=1400,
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
        digest = hashlib.sha256()
        for _, tensor in sorted(trainer.loss.state_dict().items()):
            digest.update(tensor.detach().numpy().tobytes())
    print(
        f"threads={args.threads} seed={args.seed} target_entropy_per_dim={args.target_entropy_per_dim} "
        f"direct_loss={args.direct_loss} sha256={digest.hexdigest()[:16]}"
    )


if __name__ == "__main__":
    main()
