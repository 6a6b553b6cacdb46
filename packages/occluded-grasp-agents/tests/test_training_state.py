"""Training-state checkpoints: the grouped optimizer, and checkpoints of the three-optimizer layout."""

from __future__ import annotations

from pathlib import Path

import torch
from torchrl.objectives import group_optimizers

from occluded_grasp_agents.io import flatten_state
from occluded_grasp_agents.training_state import TrainingState, truncate_csv_logs


def _three_adams() -> tuple[list[torch.nn.Parameter], list[torch.optim.Adam]]:
    torch.manual_seed(0)
    params = [torch.nn.Parameter(torch.randn(3)) for _ in range(3)]
    adams = [torch.optim.Adam([p], lr=lr) for p, lr in zip(params, (1e-3, 5e-4, 1e-2), strict=True)]
    for _ in range(3):
        for adam in adams:
            adam.zero_grad()
        sum((p**2).sum() for p in params).backward()  # type: ignore[union-attr]
        for adam in adams:
            adam.step()
    return params, adams


def test_a_checkpoint_of_three_separate_optimizers_loads_into_the_grouped_one() -> None:
    params, adams = _three_adams()
    tensors: dict[str, torch.Tensor] = {}
    skeletons = {}
    for name, adam in zip(("actor", "critic", "alpha"), adams, strict=True):
        flat, skeleton = flatten_state(adam.state_dict(), prefix=name)
        tensors.update(flat)
        skeletons[name] = skeleton
    grouped = group_optimizers(*(torch.optim.Adam([p], lr=1.0) for p in params))
    state = TrainingState.__new__(TrainingState)
    state.optimizer = grouped
    state._load_optimizer(skeletons, tensors)
    for param, adam in zip(params, adams, strict=True):
        for key in ("exp_avg", "exp_avg_sq", "step"):
            assert torch.equal(grouped.state[param][key], adam.state[param][key]), key


def test_resume_drops_log_rows_after_the_checkpoint(tmp_path: Path) -> None:
    log = tmp_path / "scalars" / "train" / "loss.csv"
    log.parent.mkdir(parents=True)
    log.write_text("40,1.0\n80,2.0\n120,3.0\n")
    truncate_csv_logs(tmp_path, 80)
    assert log.read_text() == "40,1.0\n80,2.0\n"
