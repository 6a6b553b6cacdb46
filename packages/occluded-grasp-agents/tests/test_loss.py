"""The target-Q clamp (an option of our SACLoss subclass), with vmapped and looped critics."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import ValueEstimators

from occluded_grasp_agents.loss import ClampedTargetSACLoss
from occluded_grasp_agents.models import NetworkSpec, make_actor, make_critic

SPEC = NetworkSpec(observation_dim=4, goal_dim=2, action_dim=2, hidden_sizes=(8,))


pytestmark = pytest.mark.filterwarnings("ignore:No target network updater:UserWarning")


def _batch(n: int = 16) -> TensorDict:
    torch.manual_seed(0)
    obs = {"observation": torch.randn(n, 4), "desired_goal": torch.randn(n, 2)}
    return TensorDict(
        {
            **obs,
            "action": torch.rand(n, 2) * 2 - 1,
            "next": {
                **{k: v + 0.1 for k, v in obs.items()},
                "reward": -torch.rand(n, 1),
                "done": torch.zeros(n, 1, dtype=torch.bool),
                "terminated": torch.zeros(n, 1, dtype=torch.bool),
            },
        },
        batch_size=[n],
    )


def _targets(clamp: bool, vmap: bool = True) -> torch.Tensor:
    torch.manual_seed(1)
    critic = make_critic(SPEC)
    with torch.no_grad():
        critic.module[-1].bias.fill_(100.0)  # an over-estimating critic: Q ≈ +100
    loss = ClampedTargetSACLoss(
        make_actor(SPEC),
        critic,
        num_qvalue_nets=2,
        loss_function="l2",
        clamp_target_q=clamp,
        deactivate_vmap=not vmap,
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.99)
    torch.manual_seed(2)
    return loss._compute_target_v2(_batch())


@pytest.mark.parametrize("vmap", [True, False], ids=["vmap", "loop"])
def test_clamp_caps_the_bootstrapped_value_at_zero_minus_entropy(vmap: bool) -> None:
    clamped, raw = _targets(True, vmap), _targets(False, vmap)
    assert torch.all(raw > 50.0)
    assert torch.all(clamped < 5.0)  # r + γ (0 − α log π): only the entropy bonus remains
    assert torch.allclose(raw - clamped, torch.full_like(raw, 0.99 * 100.0), atol=2.0)


def test_losses_are_finite_and_differentiable() -> None:
    loss = ClampedTargetSACLoss(make_actor(SPEC), make_critic(SPEC), num_qvalue_nets=2, loss_function="l2")
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.99)
    out = loss(_batch())
    total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
    total.backward()
    assert torch.isfinite(total)
    assert loss.log_alpha.grad is not None


@pytest.mark.parametrize("clamp", [True, False])
def test_looped_critics_compute_the_vmapped_targets(clamp: bool) -> None:
    """``--no-vmap-critics`` is a speed option: the same targets up to float rounding."""
    vmapped, looped = _targets(clamp, vmap=True), _targets(clamp, vmap=False)
    assert torch.allclose(vmapped, looped, rtol=1e-5, atol=1e-5)
