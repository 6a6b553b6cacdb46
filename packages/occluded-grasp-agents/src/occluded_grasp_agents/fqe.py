"""Fitted Q evaluation: re-fit a trained policy's critics to the returns its actor really gets.

A SAC critic is only right where its own actor's training data went. On another task's states
it can be wildly optimistic: the pretrained Ground critic rates its action on a Side box at
about −50, while the Side critic rates its own (successful) action there at about −150. Comparing
critics across tasks, as the Q-value selector does, needs critics fitted on the states it will
compare them on, with the actor held fixed: policy evaluation, not control.

The data are rollouts of the deterministic actor, so each next action the target needs,
π(s'), is the action the rollout took at s': the fit never queries the critic off its data
except at the time limit's bootstrap. TorchRL's ``TD3Loss`` value loss with zero target-policy
noise is exactly this TD(0) update (the clipped double-Q target r + γ min_i Q'_i(s', π(s'))),
so we use it and step the critics' optimizer only. The critics start from the trained ones.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.objectives import SoftUpdate, TD3Loss, ValueEstimators
from torchrl.objectives.value.functional import reward2go

from occluded_grasp_agents.checkpoint import critic_state_dict
from occluded_grasp_agents.models import OBSERVATION_KEYS
from occluded_grasp_agents.policy import LoadedPolicy
from occluded_grasp_agents.rollout import Transition, run_episode


@dataclass(frozen=True)
class FQEConfig:
    """How the critics are re-fitted; γ defaults to the policy's training γ."""

    updates: int = 20_000
    batch_size: int = 256
    lr: float = 3e-4
    #: Polyak rate of the target critics; larger than SAC's 0.005 because nothing else moves:
    #: the TD fixed point is reached in fewer target "iterations".
    tau: float = 0.05
    gamma: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("updates", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)} must be >= 1")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"tau={self.tau} must be in (0, 1]")
        if self.lr <= 0.0:
            raise ValueError(f"lr={self.lr} must be > 0")
        if self.gamma is not None and not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"gamma={self.gamma} must be in [0, 1)")

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def collect_rollouts(
    policy: LoadedPolicy,
    env_id: str,
    episodes: int,
    *,
    seed_base: int,
    env_kwargs: Mapping[str, Any] | None = None,
) -> TensorDict:
    """Transitions of ``episodes`` deterministic episodes (reset seeds ``seed_base + i``).

    Keys: the observation keys and ``action`` at the top, and ``("next", ·)`` for the next
    observation keys, ``reward``, ``done`` and ``terminated``; ``episode`` and ``step`` index
    each transition. The policy's own env arguments apply unless ``env_kwargs`` overrides them.
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    env = gymnasium.make(env_id, **{**policy.env_kwargs, **(env_kwargs or {})})
    rows: dict[str, list[np.ndarray]] = {}

    def add(key: str, value: Any) -> None:
        rows.setdefault(key, []).append(np.asarray(value, dtype=np.float32))

    def record(episode: int) -> Callable[[Transition], None]:
        def on_step(t: Transition) -> None:
            for key in OBSERVATION_KEYS:
                add(key, t.observation[key])
                add(f"next_{key}", t.next_observation[key])
            add("action", t.action)
            add("reward", [t.reward])
            add("done", [t.terminated or t.truncated])
            add("terminated", [t.terminated])
            add("episode", episode)
            add("step", t.step)

        return on_step

    try:
        for episode in range(episodes):
            run_episode(env, policy.act, seed_base + episode, on_step=record(episode))
    finally:
        env.close()
    data = {key: torch.from_numpy(np.stack(values)) for key, values in rows.items()}
    n = data["action"].shape[0]
    return TensorDict(
        {
            **{key: data[key] for key in OBSERVATION_KEYS},
            "action": data["action"],
            "episode": data["episode"].long(),
            "step": data["step"].long(),
            "next": TensorDict(
                {
                    **{key: data[f"next_{key}"] for key in OBSERVATION_KEYS},
                    "reward": data["reward"],
                    "done": data["done"].bool(),
                    "terminated": data["terminated"].bool(),
                },
                batch_size=[n],
            ),
        },
        batch_size=[n],
    )


def deterministic_actor(policy: LoadedPolicy) -> TensorDictSequential:
    """The policy's actor as a module writing ``action = tanh(loc)``, its deterministic action."""
    body = policy.actor[0]  # observation keys -> (loc, scale)
    return TensorDictSequential(body, TensorDictModule(torch.tanh, in_keys=["loc"], out_keys=["action"]))


@dataclass(frozen=True)
class FQEResult:
    """The re-fitted critics as ``q0.*``/``q1.*`` state-dict entries, and the fit's trace."""

    critic_state: dict[str, torch.Tensor]
    gamma: float
    #: mean TD loss over each block of ``updates // len(loss_trace)`` updates.
    loss_trace: list[float]


def fit_critics(policy: LoadedPolicy, transitions: TensorDictBase, config: FQEConfig) -> FQEResult:
    """Re-fit ``policy``'s twin critics to its actor's value on ``transitions`` (see module doc)."""
    gamma = config.gamma if config.gamma is not None else float(policy.manifest["train_config"]["gamma"])
    torch.manual_seed(config.seed)
    actor = deterministic_actor(policy)
    for parameter in actor.parameters():
        parameter.requires_grad_(False)
    loss = TD3Loss(
        actor_network=actor,
        qvalue_network=policy.critics[0],
        action_spec=policy.actor.spec,
        num_qvalue_nets=len(policy.critics),
        policy_noise=0.0,
        noise_clip=0.0,
        loss_function="l2",
        delay_actor=False,
        delay_qvalue=True,
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
    target_update = SoftUpdate(loss, tau=config.tau)
    trained = torch.stack([TensorDict.from_module(critic).data for critic in policy.critics])
    loss.qvalue_network_params.data.update_(trained)
    loss.target_qvalue_network_params.data.update_(trained)
    optimizer = torch.optim.Adam(loss.qvalue_network_params.values(True, True), lr=config.lr)

    data = transitions.exclude("episode", "step")
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(data.shape[0]), batch_size=config.batch_size)
    buffer.extend(data)
    blocks = min(20, config.updates)
    block_losses: list[float] = []
    trace: list[float] = []
    for update in range(config.updates):
        value_loss, _ = loss.value_loss(buffer.sample())
        optimizer.zero_grad(set_to_none=True)
        value_loss.backward()
        optimizer.step()
        target_update.step()
        block_losses.append(float(value_loss.detach()))
        if (update + 1) % max(1, config.updates // blocks) == 0:
            trace.append(float(np.mean(block_losses)))
            block_losses = []
    state = {k: v.clone() for k, v in critic_state_dict(loss.qvalue_network_params).items()}
    return FQEResult(critic_state=state, gamma=gamma, loss_trace=trace)


def discounted_returns(transitions: TensorDictBase, gamma: float) -> torch.Tensor:
    """Per transition, the discounted sum of the rewards to the end of its episode (no bootstrap).

    Episodes are told apart by their ``episode`` index (each ends where the next begins), so a
    rollout's own ``done`` flags need not mark every end.
    """
    reward = transitions["next", "reward"].reshape(-1, 1)
    episode = transitions["episode"].reshape(-1)
    last = torch.ones_like(episode, dtype=torch.bool)
    last[:-1] = episode[1:] != episode[:-1]
    returns: torch.Tensor = reward2go(reward, last.unsqueeze(-1), gamma, time_dim=-2)
    return returns.reshape(-1)
