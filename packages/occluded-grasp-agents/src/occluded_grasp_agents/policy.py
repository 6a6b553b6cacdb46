"""Loading a trained policy for use without the trainer: ``load_policy(path_or_name)``."""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

import occluded_grasp_env  # noqa: F401  (registers the ids a loaded policy names)
from occluded_grasp_agents.checkpoint import CRITIC_FILE, load_state_checked, read_policy_checkpoint
from occluded_grasp_agents.devices import resolve_device
from occluded_grasp_agents.envelope import manifest_envelope
from occluded_grasp_agents.models import OBSERVATION_KEYS, make_actor, make_critic

PRETRAINED_DIR = "pretrained"


def pretrained_names() -> list[str]:
    """Names of the policies shipped inside this package."""
    root = resources.files("occluded_grasp_agents") / PRETRAINED_DIR
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "manifest.json").is_file())


class LoadedPolicy:
    """A trained policy: deterministic actions and the twin critics' Q-values.

    Its networks run on ``device`` (CPU by default; see ``devices.resolve_device``); actions
    and Q-values come back as numpy values and floats whatever the device.

    Attributes:
        env_id: the Gymnasium id it was trained on.
        env_kwargs: the env arguments it was trained with, so that
            ``gymnasium.make(p.env_id, **p.env_kwargs)`` builds its env.
        manifest: the checkpoint's whole manifest.
        envelope: the boxes it was measured to grasp (``envelope.GraspEnvelope``), if a grid
            evaluation recorded them (``occluded-grasp-eval --grid ... --record-envelope``).
    """

    def __init__(self, folder: Path, device: str = "cpu") -> None:
        self.device = resolve_device(device)
        checkpoint = read_policy_checkpoint(folder)
        self.folder = Path(folder)
        self.manifest: dict[str, Any] = checkpoint.manifest
        self.env_id: str = checkpoint.manifest["env_id"]
        self.env_kwargs: dict[str, Any] = dict(checkpoint.manifest["env_kwargs"])
        self.envelope = manifest_envelope(checkpoint.manifest)
        self.spec = checkpoint.spec
        self.actor = make_actor(self.spec)
        load_state_checked(self.actor, checkpoint.actor_state, self.folder / "actor.safetensors")
        self.critics = [make_critic(self.spec) for _ in range(2)]
        self.load_critics(checkpoint.critic_state, self.folder / CRITIC_FILE)
        self.actor.eval().to(self.device)

    def load_critics(self, critic_state: Mapping[str, torch.Tensor], source: Path) -> None:
        """Replace both critics' weights (``q0.*``/``q1.*`` entries), e.g. with re-fitted ones.

        ``source`` names where the weights came from, for the error a mismatch raises.
        """
        for i, critic in enumerate(self.critics):
            prefix = f"q{i}."
            state = {k[len(prefix) :]: v for k, v in critic_state.items() if k.startswith(prefix)}
            load_state_checked(critic, state, source)
            critic.eval().to(self.device)

    def reset(self, info: Mapping[str, Any] | None = None) -> None:
        """Nothing to reset: the policy is memoryless (part of the selector's Policy protocol)."""

    def _inputs(self, observation: Mapping[str, Any]) -> TensorDict:
        values = {}
        for key in OBSERVATION_KEYS:
            if key not in observation:
                raise ValueError(f"observation has no {key!r}; expected the env's Dict observation")
            value = torch.as_tensor(np.asarray(observation[key]), dtype=torch.float32)
            expected = self.spec.observation_dim if key == "observation" else self.spec.goal_dim
            if value.shape[-1:] != (expected,):
                raise ValueError(
                    f"observation[{key!r}] has shape {tuple(value.shape)}, this policy expects "
                    f"(..., {expected}) (trained on {self.env_id} with {self.env_kwargs})"
                )
            values[key] = value
        return TensorDict(values, batch_size=values["observation"].shape[:-1]).to(self.device)

    @torch.no_grad()
    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Deterministic action ``tanh(mean)`` for one observation (or a batch)."""
        td = self._inputs(observation)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            action: np.ndarray = self.actor(td)["action"].cpu().numpy().astype(np.float64)
        return action

    @torch.no_grad()
    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        """min(Q1, Q2) of one observation and action, the value SAC bootstraps with."""
        td = self._inputs(observation)
        td["action"] = torch.as_tensor(np.asarray(action), dtype=torch.float32, device=self.device)
        if self.spec.critic_batch_renorm and td.batch_dims == 0:
            td = td.unsqueeze(0)  # batch renormalisation takes batches only, even in eval mode
        values = [critic(td.clone())["state_action_value"] for critic in self.critics]
        return float(torch.minimum(*values).reshape(-1)[0])


def load_policy(path_or_name: str | Path, device: str = "cpu") -> LoadedPolicy:
    """A checkpoint folder, or the name of a pretrained policy shipped with the package.

    ``device``: where its networks run (``cpu``, ``cuda``, ``cuda:N`` or ``auto``); checkpoints
    hold CPU tensors, so one trained on any device loads on any other.
    """
    path = Path(path_or_name)
    if path.is_dir():
        return LoadedPolicy(path, device)
    names = pretrained_names()
    if str(path_or_name) in names:
        root = resources.files("occluded_grasp_agents") / PRETRAINED_DIR / str(path_or_name)
        with resources.as_file(root) as folder:
            return LoadedPolicy(Path(folder), device)
    raise FileNotFoundError(
        f"{path_or_name!s}: neither a checkpoint folder nor a pretrained policy; pretrained: {names}"
    )
