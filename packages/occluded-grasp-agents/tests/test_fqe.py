"""Fitted Q evaluation: rollouts of the fixed actor, and critics re-fitted to its TD fixed point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.fqe import (
    FQEConfig,
    collect_rollouts,
    deterministic_actor,
    discounted_returns,
    fit_critics,
)
from occluded_grasp_agents.models import OBSERVATION_KEYS

SHORT = {"max_episode_steps": 5}  # gymnasium.make's time limit


def _q(policy, td: TensorDict) -> np.ndarray:  # type: ignore[no-untyped-def]
    rows = td.unbind(0)
    return np.array(
        [policy.q_value({k: r[k].numpy() for k in OBSERVATION_KEYS}, r["action"].numpy()) for r in rows]
    )


def test_rollouts_are_consecutive_deterministic_transitions() -> None:
    policy = load_policy("side")
    data = collect_rollouts(policy, "OccludedGrasp-Side-v1", 2, seed_base=7, env_kwargs=SHORT)
    assert data.batch_size == torch.Size([10])
    assert data["step"].tolist() == [0, 1, 2, 3, 4] * 2
    assert data["episode"].tolist() == [0] * 5 + [1] * 5
    done = data["next", "done"].reshape(-1)
    assert done.tolist() == [False, False, False, False, True] * 2
    assert not data["next", "terminated"].any()  # the time limit truncates, nothing terminates
    for key in OBSERVATION_KEYS:  # the next observation is the following row's observation
        torch.testing.assert_close(data["next", key][:4], data[key][1:5])
    first = {k: data[k][0].numpy() for k in OBSERVATION_KEYS}
    np.testing.assert_allclose(data["action"][0].numpy(), policy.act(first), atol=1e-6)
    again = collect_rollouts(policy, "OccludedGrasp-Side-v1", 2, seed_base=7, env_kwargs=SHORT)
    torch.testing.assert_close(again["next", "reward"], data["next", "reward"])


def test_deterministic_actor_writes_the_policys_action() -> None:
    policy = load_policy("ground")
    data = collect_rollouts(policy, "OccludedGrasp-Ground-v1", 1, seed_base=3, env_kwargs=SHORT)
    actor = deterministic_actor(policy)
    for row in range(len(data)):  # one observation at a time, as the rollout computed it: exact
        out = actor(data[row : row + 1].select(*OBSERVATION_KEYS).clone())
        torch.testing.assert_close(out["action"].detach(), data["action"][row : row + 1], atol=0, rtol=0)
    # A batch goes through other matmul kernels: float32 rounding only (1.3e-6 seen).
    out = actor(data.select(*OBSERVATION_KEYS).clone())
    torch.testing.assert_close(out["action"].detach(), data["action"], atol=1e-5, rtol=0)


def test_discounted_returns_restart_at_each_episode() -> None:
    reward = torch.tensor([[-1.0], [-2.0], [-4.0], [-1.0], [-1.0]])
    data = TensorDict(
        {"episode": torch.tensor([0, 0, 0, 1, 1]), "next": TensorDict({"reward": reward}, [5])}, [5]
    )
    out = discounted_returns(data, 0.5)
    torch.testing.assert_close(out, torch.tensor([-1 - 1 - 1.0, -2 - 2.0, -4.0, -1.5, -1.0]))


def test_fit_reaches_the_td_fixed_point_of_the_fixed_actor() -> None:
    """Constant reward −1 on a closed loop of states: the value is −1 / (1 − γ) on every one.

    Each episode's last transition is pointed back at its first state, so every next state
    (and the actor's action there) is in the data and the fixed point is pinned everywhere.
    The Ground policy's LayerNorm critics reach it to 1e-3 in this budget; the Side policy's
    plain ones only to about ±0.4 per state (the mean within 0.01).
    """
    policy = load_policy("ground")
    data = collect_rollouts(policy, "OccludedGrasp-Side-v1", 2, seed_base=11, env_kwargs=SHORT)
    data["next", "reward"] = -torch.ones_like(data["next", "reward"])
    for last, first in ((4, 0), (9, 5)):
        for key in OBSERVATION_KEYS:
            data["next", key][last] = data[key][first]
    before = _q(policy, data)
    result = fit_critics(policy, data, FQEConfig(updates=2500, batch_size=10, lr=1e-3, tau=0.5, gamma=0.5))
    assert result.gamma == 0.5
    assert len(result.loss_trace) == 20 and result.loss_trace[-1] < 1e-3 * result.loss_trace[0]
    policy.load_critics(result.critic_state, Path("fit"))
    after = _q(policy, data)
    assert np.abs(before + 2.0).min() > 10.0  # the trained critic was nowhere near
    np.testing.assert_allclose(after, -2.0, atol=0.01)
    assert abs(after.mean() + 2.0) < 0.01


def test_fit_uses_the_policys_training_gamma_by_default() -> None:
    policy = load_policy("side")
    data = collect_rollouts(policy, "OccludedGrasp-Side-v1", 1, seed_base=0, env_kwargs=SHORT)
    result = fit_critics(policy, data, FQEConfig(updates=2, batch_size=4))
    assert result.gamma == policy.manifest["train_config"]["gamma"] == 0.95  # side-curriculum's
    assert set(result.critic_state) == {f"q{i}.{k}" for i in (0, 1) for k in policy.critics[0].state_dict()}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"updates": 0}, "updates=0 must be >= 1"),
        ({"batch_size": 0}, "batch_size=0 must be >= 1"),
        ({"tau": 0.0}, r"tau=0.0 must be in \(0, 1\]"),
        ({"lr": -1.0}, "lr=-1.0 must be > 0"),
        ({"gamma": 1.0}, r"gamma=1.0 must be in \[0, 1\)"),
    ],
)
def test_bad_fqe_settings_are_refused(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        FQEConfig(**kwargs)  # type: ignore[arg-type]


def test_rollouts_need_an_episode() -> None:
    with pytest.raises(ValueError, match="episodes=0 must be >= 1"):
        collect_rollouts(load_policy("side"), "OccludedGrasp-Side-v1", 0, seed_base=0)


def test_critics_of_another_shape_are_refused_by_name() -> None:
    policy = load_policy("side")
    state = {k: v for k, v in load_policy("ground").critics[0].state_dict().items()}
    with pytest.raises(ValueError, match="somewhere: weights do not match"):
        policy.load_critics({f"q0.{k}": v for k, v in state.items()}, Path("somewhere"))
