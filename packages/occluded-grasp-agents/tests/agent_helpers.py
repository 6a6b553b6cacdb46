"""Helpers shared by the agents tests."""

from __future__ import annotations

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
