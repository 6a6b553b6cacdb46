"""Policy checkpoints: a folder of safetensors weights and a JSON manifest (no pickle)."""

from __future__ import annotations

import platform
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import torch
from torch import nn

from occluded_grasp_agents.io import (
    load_tensors,
    read_json,
    save_tensors,
    sha256,
    write_folder_atomically,
    write_json,
)
from occluded_grasp_agents.models import NetworkSpec

FORMAT = "occluded-grasp-policy"
FORMAT_VERSION = 1
ACTOR_FILE = "actor.safetensors"
CRITIC_FILE = "critic.safetensors"
MANIFEST_FILE = "manifest.json"
_VERSIONED = (
    "occluded-grasp-env",
    "occluded-grasp-agents",
    "torch",
    "torchrl",
    "tensordict",
    "mujoco",
    "gymnasium",
)


@dataclass(frozen=True)
class PolicyCheckpoint:
    """The contents of a checkpoint folder, validated."""

    manifest: dict[str, Any]
    actor_state: dict[str, torch.Tensor]
    critic_state: dict[str, torch.Tensor]

    @property
    def spec(self) -> NetworkSpec:
        return NetworkSpec.from_json(self.manifest["network"])


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def critic_state_dict(stacked_params: Any) -> dict[str, torch.Tensor]:
    """The twin critics' stacked (vmapped) parameters as the checkpoint's ``q0.*``/``q1.*`` entries."""
    params = stacked_params.detach()
    out: dict[str, torch.Tensor] = {}
    for i in range(params.batch_size[0]):
        flat = params[i].flatten_keys(".")
        out.update({f"q{i}.{k}": v for k, v in flat.items()})
    return out


def save_policy_checkpoint(
    folder: Path,
    *,
    actor: nn.Module,
    critic_params: dict[str, torch.Tensor],
    spec: NetworkSpec,
    env_id: str,
    env_kwargs: dict[str, Any],
    env_steps: int,
    last_eval: dict[str, Any] | None,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write ``folder`` atomically: weights, then a manifest with their SHA-256 sums."""

    def fill(tmp: Path) -> None:
        save_tensors(tmp / ACTOR_FILE, actor.state_dict())
        save_tensors(tmp / CRITIC_FILE, critic_params)
        manifest = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "observation_layout": {
                "policy_input": ["observation", "desired_goal"],
                "observation": spec.observation_dim,
                "desired_goal": spec.goal_dim,
                "action": spec.action_dim,
            },
            "network": spec.to_json(),
            "versions": package_versions(),
            "env_steps": int(env_steps),
            "last_eval": last_eval,
            "files": {name: sha256(tmp / name) for name in (ACTOR_FILE, CRITIC_FILE)},
            **(extra or {}),
        }
        write_json(tmp / MANIFEST_FILE, manifest)

    write_folder_atomically(Path(folder), fill)


def read_policy_checkpoint(folder: Path) -> PolicyCheckpoint:
    """Read and check a checkpoint folder.

    Raises:
        FileNotFoundError: the folder or one of its files is missing (named).
        ValueError: a file is truncated, corrupt, of another format, or does not match the
            manifest (the mismatch is named).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such checkpoint folder")
    manifest = read_json(folder / MANIFEST_FILE)
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ValueError(f"{folder / MANIFEST_FILE}: not an {FORMAT} manifest")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{folder / MANIFEST_FILE}: format_version {manifest.get('format_version')}, "
            f"this package reads {FORMAT_VERSION}"
        )
    for key in ("env_id", "env_kwargs", "network", "files"):
        if key not in manifest:
            raise ValueError(f"{folder / MANIFEST_FILE}: missing {key!r}")
    for name, digest in manifest["files"].items():
        path = folder / name
        if not path.is_file():
            raise FileNotFoundError(f"{path}: missing (listed in {MANIFEST_FILE})")
        if sha256(path) != digest:
            raise ValueError(f"{path}: SHA-256 differs from {MANIFEST_FILE} (truncated or replaced)")
    return PolicyCheckpoint(
        manifest=manifest,
        actor_state=load_tensors(folder / ACTOR_FILE),
        critic_state=load_tensors(folder / CRITIC_FILE),
    )


def load_state_checked(module: nn.Module, state: dict[str, torch.Tensor], source: Path) -> None:
    """``load_state_dict`` with an error that names the file and the mismatching entries."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    shapes = [
        f"{k}: file {tuple(state[k].shape)} vs network {tuple(v.shape)}"
        for k, v in own.items()
        if k in state and state[k].shape != v.shape
    ]
    if missing or unexpected or shapes:
        raise ValueError(
            f"{source}: weights do not match the manifest's network; "
            f"missing {missing[:5]}, unexpected {unexpected[:5]}, shapes {shapes[:5]}"
        )
    module.load_state_dict(state)
