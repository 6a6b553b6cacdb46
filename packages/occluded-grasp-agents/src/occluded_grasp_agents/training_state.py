"""A run's training state on disk: what ``--resume`` and ``--warm-start`` continue from.

``state/`` holds the loss module (actor, critics, target critics, temperature) and the optimizer
state as safetensors, the torch RNG state, the replay buffer (TorchRL's ``dumps``), and the
config, the loop's counters and the ADR state as JSON. It is rewritten atomically, so a crash
leaves the previous checkpoint. Nothing in it is pickled.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
from torch.optim.swa_utils import AveragedModel
from torchrl.data import ReplayBuffer
from torchrl.objectives import LossModule

from occluded_grasp_agents.adr import ADR
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.io import (
    flatten_state,
    load_tensors,
    read_json,
    save_tensors,
    unflatten_state,
    write_folder_atomically,
    write_json,
    write_text,
)
from occluded_grasp_env.curriculum import RestartFromVisited, VectorRestartFromVisited

STATE_DIR = "state"
LOG_DIR = "logs"
STATE_FILE = "trainer.json"
CURRICULUM_FILE = "start_states.json"
AVERAGED_ACTOR_FILE = "averaged_actor.safetensors"
#: The optimizer's name in ``trainer.json``. Checkpoints written before the three Adam optimizers
#: were grouped into one name them ``actor``, ``critic`` and ``alpha``; both load.
OPTIMIZER = "optimizer"
_SEPARATE_OPTIMIZERS = ("actor", "critic", "alpha")


@dataclass
class Progress:
    """The loop's counters; JSON in every checkpoint."""

    env_steps: int = 0
    updates: int = 0
    batches: int = 0
    update_debt: float = 0.0
    resets: int = 0  #: network resets done (``reset_interval``)
    next_eval: int = 0
    wall_seconds: float = 0.0
    last_eval: dict[str, Any] | None = None
    #: the running ADR round (see ``adr.Rounds``): its trial's boundary, episodes left, successes
    trial: dict[str, Any] | None = None
    best_eval: dict[str, Any] | None = None  #: the evaluation kept in ``best_policy/``
    history: list[dict[str, Any]] = field(default_factory=list)  #: one row per evaluation


@dataclass
class TrainingState:
    """The live objects a checkpoint saves and restores."""

    config: TrainConfig
    loss: LossModule
    optimizer: torch.optim.Optimizer
    buffer: ReplayBuffer
    adr: ADR | None
    progress: Progress
    #: the start-state curriculum's archive (``--restart-prob``), if the run has one
    curriculum: RestartFromVisited | VectorRestartFromVisited | None = None
    #: the averaged actor (``actor_ema``), if the run has one
    averaged_actor: AveragedModel | None = None

    def save(self, folder: Path) -> None:
        """Write ``folder`` atomically (beside it, then renamed)."""
        write_folder_atomically(folder, self._write)

    def _write(self, folder: Path) -> None:
        save_tensors(folder / "loss.safetensors", self.loss.state_dict())
        tensors, skeleton = flatten_state(self.optimizer.state_dict(), prefix=OPTIMIZER)
        save_tensors(folder / "optimizers.safetensors", tensors)
        save_tensors(folder / "rng.safetensors", {"torch": torch.get_rng_state()})
        self.buffer.dumps(str(folder / "buffer"))
        if self.curriculum is not None:
            write_json(folder / CURRICULUM_FILE, self.curriculum.state_dict())
        if self.averaged_actor is not None:
            save_tensors(folder / AVERAGED_ACTOR_FILE, self.averaged_actor.state_dict())
        write_json(
            folder / STATE_FILE,
            {
                "config": self.config.to_json(),
                "progress": self.progress.__dict__,
                "optimizers": {OPTIMIZER: skeleton},
                "adr": self.adr.state_dict() if self.adr is not None else None,
            },
        )

    def load(self, folder: Path, may_change: tuple[str, ...], flag: str = "--resume") -> None:
        """Restore from ``folder``; the saved config may differ from this one only in ``may_change``.

        A different ADR config starts its curriculum afresh (the running round is dropped).
        """
        if not (folder / STATE_FILE).is_file():
            raise FileNotFoundError(
                f"{folder}: no training state to continue (expected {folder / STATE_FILE})"
            )
        meta = read_json(folder / STATE_FILE)
        saved = TrainConfig.from_json(meta["config"])
        changed = {
            k: (v, getattr(self.config, k))
            for k, v in saved.to_json().items()
            if k not in may_change and v != getattr(self.config, k)
        }
        if changed:
            raise ValueError(
                f"{flag} {folder.parent}: the run was started with other settings: {changed}; "
                f"only {list(may_change)} may differ"
            )
        self.loss.load_state_dict(load_tensors(folder / "loss.safetensors"))
        self._load_optimizer(meta["optimizers"], load_tensors(folder / "optimizers.safetensors"))
        self.buffer.loads(str(folder / "buffer"))
        same_adr = saved.adr == self.config.adr
        if self.adr is not None and same_adr:
            self.adr.load_state_dict(meta["adr"])
        # In place: whoever holds the counters (the trainer, its ADR rounds) sees the restored ones.
        restored = Progress(**meta["progress"])
        for name in (f.name for f in fields(Progress)):
            setattr(self.progress, name, getattr(restored, name))
        if not same_adr:
            self.progress.trial = None
        torch.set_rng_state(load_tensors(folder / "rng.safetensors")["torch"])
        if self.averaged_actor is not None:
            self.averaged_actor.load_state_dict(load_tensors(folder / AVERAGED_ACTOR_FILE))
        if self.curriculum is not None:
            if not (folder / CURRICULUM_FILE).is_file():
                raise FileNotFoundError(
                    f"{folder}: no start-state archive ({CURRICULUM_FILE}) to continue from"
                )
            self.curriculum.load_state_dict(read_json(folder / CURRICULUM_FILE))

    def _load_optimizer(self, skeletons: dict[str, Any], tensors: dict[str, torch.Tensor]) -> None:
        if OPTIMIZER in skeletons:
            self.optimizer.load_state_dict(unflatten_state(skeletons[OPTIMIZER], tensors))
            return
        # An older checkpoint: one Adam per parameter group, in the grouped optimizer's order.
        groups = self.optimizer.param_groups
        if set(skeletons) != set(_SEPARATE_OPTIMIZERS) or len(groups) != len(_SEPARATE_OPTIMIZERS):
            raise ValueError(f"optimizer state {sorted(skeletons)}: expected {[OPTIMIZER]}")
        for name, group in zip(_SEPARATE_OPTIMIZERS, groups, strict=True):
            single = torch.optim.Adam([group])
            single.load_state_dict(unflatten_state(skeletons[name], tensors))
            self.optimizer.state.update(single.state)


def copy_logs(source_run: Path, run: Path) -> None:
    """Take over another run's CSV logs (a warm start's curves run on from its source's)."""
    logs = source_run / LOG_DIR / "csv"
    if logs.is_dir():
        shutil.copytree(logs, run / LOG_DIR / "csv", dirs_exist_ok=True)


def truncate_csv_logs(folder: Path, last_step: int) -> None:
    """Drop log rows written after the checkpoint a run resumes from (they are redone)."""
    if not folder.is_dir():
        return
    for path in folder.rglob("*.csv"):
        rows = [
            line for line in path.read_text().splitlines() if line and int(line.split(",")[0]) <= last_step
        ]
        write_text(path, "".join(f"{row}\n" for row in rows))
