"""Helpers shared by the agents tests."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from occluded_grasp_agents.config import TrainConfig

TINY: dict[str, Any] = {
    "total_steps": 240,
    "warmup_steps": 120,
    "hidden_sizes": [16, 16],
    "batch_size": 32,
    "buffer_size": 1000,
    "eval_interval": 120,
    "eval_episodes": 2,
    "progress": False,
    "threads": 1,
}


def tiny_config(**overrides: Any) -> TrainConfig:
    return TrainConfig(**{**TINY, **overrides})


def train(out: Path, resume: bool = False, **overrides: Any) -> Any:
    from occluded_grasp_agents.trainer import Trainer

    trainer = Trainer(tiny_config(**overrides), out)
    trainer.run(resume=resume)
    return trainer


def wilson_by_inversion(hits: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson interval as the set of p0 the score test accepts, found by bisection.

    Independent of the package's closed form, so a test can hold one against the other.
    """
    p_hat = hits / n

    def accepted(p0: float) -> bool:
        return abs(p_hat - p0) <= z * math.sqrt(p0 * (1 - p0) / n)

    def edge(outside: float) -> float:
        inside = p_hat
        if accepted(outside):
            return outside
        for _ in range(200):
            middle = 0.5 * (inside + outside)
            inside, outside = (middle, outside) if accepted(middle) else (inside, middle)
        return inside

    return edge(0.0), edge(1.0)


def pushed_box_archive(env_id: str = "OccludedGrasp-None-v1") -> dict[str, Any]:
    """A start-state archive (``RestartFromVisited.state_dict()``) of one scripted push of the box.

    Tiny runs never touch the box, so their own archive stays empty; tests seed it with this.
    """
    import gymnasium
    import numpy as np

    from occluded_grasp_env.curriculum import RestartFromVisited
    from occluded_grasp_env.scripted import move_towards

    env = RestartFromVisited(gymnasium.make(env_id), 0.5, shift_bins=6)
    obs, info = env.reset(seed=0)
    start = np.array(info["object_pose"][:3])
    for k in range(20):
        offset = (-0.06, 0.0, 0.06) if k < 8 else (-0.06, 0.0, 0.0) if k < 14 else (0.05, 0.0, 0.0)
        obs, _, _, _, info = env.step(move_towards(obs["observation"], start + np.array(offset)))
    env.close()
    return env.state_dict()


def logged(run: Path, name: str) -> list[float]:
    """The values of one CSV scalar log of a run (``name`` like ``"train/train_success"``)."""
    group, scalar = name.split("/")
    path = run / "logs" / "csv" / "scalars" / group / f"{scalar}.csv"
    return [float(line.split(",")[1]) for line in path.read_text().split()]
