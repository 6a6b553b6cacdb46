"""The direct loss is TorchRL's SACLoss to the last bit: outputs, gradients, whole runs."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path

import pytest
import torch
from agent_helpers import train
from safetensors.torch import load_file
from tensordict import TensorDict
from torchrl.objectives import ValueEstimators

from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.direct_loss import LOSS_KEYS, DirectSACLoss
from occluded_grasp_agents.loss import ClampedTargetSACLoss
from occluded_grasp_agents.models import NetworkSpec, make_actor, make_critic

SPEC = NetworkSpec(observation_dim=5, goal_dim=3, action_dim=2, hidden_sizes=(16, 8))

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater:UserWarning")


def _batch(n: int = 32) -> TensorDict:
    generator = torch.Generator().manual_seed(0)
    obs = {
        "observation": torch.randn(n, 5, generator=generator),
        "desired_goal": torch.randn(n, 3, generator=generator),
    }
    terminated = torch.zeros(n, 1, dtype=torch.bool)
    terminated[::4] = True  # the bootstrap must be cut for these
    return TensorDict(
        {
            **obs,
            "action": torch.rand(n, 2, generator=generator) * 2 - 1,
            "next": {
                **{k: v + 0.1 for k, v in obs.items()},
                "reward": -torch.rand(n, 1, generator=generator),
                "done": terminated.clone(),
                "terminated": terminated,
            },
        },
        batch_size=[n],
    )


def _loss(
    clamp: bool, loss_function: str, vmap: bool = False, layer_norm: bool = False
) -> ClampedTargetSACLoss:
    torch.manual_seed(1)
    critic = make_critic(dataclasses.replace(SPEC, critic_layer_norm=layer_norm))
    with torch.no_grad():
        critic.module[-1].bias.fill_(0.5)  # some target Q-values above 0, so the clamp matters
    loss = ClampedTargetSACLoss(
        make_actor(SPEC),
        critic,
        num_qvalue_nets=2,
        loss_function=loss_function,
        target_entropy="auto",
        delay_qvalue=True,
        clamp_target_q=clamp,
        deactivate_vmap=not vmap,
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.99)
    return loss


Forward = Callable[[TensorDict], Mapping[str, torch.Tensor]]


def _outputs_and_gradients(
    loss: ClampedTargetSACLoss, forward: Forward
) -> tuple[dict[str, torch.Tensor], list[torch.Tensor | None]]:
    torch.manual_seed(7)  # the same random draws for both
    out = forward(_batch())
    for parameter in loss.parameters():
        parameter.grad = None
    (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    grads = [p.grad.clone() if p.grad is not None else None for p in loss.parameters()]
    return {key: out[key].detach().clone() for key in LOSS_KEYS}, grads


@pytest.mark.parametrize("loss_function", ["l2", "smooth_l1"])
@pytest.mark.parametrize("clamp", [True, False], ids=["clamp", "no-clamp"])
@pytest.mark.parametrize("layer_norm", [False, True], ids=["plain", "layer-norm"])
def test_outputs_and_gradients_equal_sacloss_bit_for_bit(
    clamp: bool, loss_function: str, layer_norm: bool
) -> None:
    loss = _loss(clamp, loss_function, layer_norm=layer_norm)
    norms = [m for m in loss.qvalue_network.module if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == (len(SPEC.hidden_sizes) if layer_norm else 0)
    expected, expected_grads = _outputs_and_gradients(loss, loss)
    actual, actual_grads = _outputs_and_gradients(loss, DirectSACLoss(loss))
    for key in LOSS_KEYS:
        assert torch.equal(actual[key], expected[key]), f"{key}: {actual[key]} != {expected[key]}"
    assert expected["loss_qvalue"] > 0 and expected["entropy"] != 0  # not a degenerate comparison
    assert sum(g is not None for g in expected_grads) > 0
    for a, b in zip(actual_grads, expected_grads, strict=True):
        assert (a is None) == (b is None)
        assert a is None or torch.equal(a, b)


def test_the_clamp_is_applied() -> None:
    with_clamp, _ = _outputs_and_gradients(loss := _loss(True, "l2"), DirectSACLoss(loss))
    without, _ = _outputs_and_gradients(loss := _loss(False, "l2"), DirectSACLoss(loss))
    assert not torch.equal(with_clamp["loss_qvalue"], without["loss_qvalue"])


def test_refuses_what_it_does_not_reproduce() -> None:
    with pytest.raises(ValueError, match=r"deactivate_vmap=False \(pass --no-vmap-critics\)"):
        DirectSACLoss(_loss(True, "l2", vmap=True))
    other_actor = _loss(True, "l2")
    other_actor.actor_network.module[-1].distribution_class = torch.distributions.Normal
    with pytest.raises(ValueError, match="got actor distribution Normal"):
        DirectSACLoss(other_actor)
    batch = _batch()
    batch["priority_weight"] = torch.ones(batch.shape[0])
    with pytest.raises(ValueError, match="sample has 'priority_weight'"):
        DirectSACLoss(_loss(True, "l2"))(batch)


def test_config_needs_the_looped_critics() -> None:
    with pytest.raises(ValueError, match=r"direct_loss=True needs vmap_critics=False"):
        TrainConfig(direct_loss=True).validate()
    TrainConfig(direct_loss=True, vmap_critics=False).validate()


def test_a_training_run_is_the_same_to_the_last_bit(tmp_path: Path) -> None:
    settings = {"total_steps": 240, "updates_per_step": 2.0, "vmap_critics": False}
    torchrl = train(tmp_path / "torchrl", **settings)
    direct = train(tmp_path / "direct", direct_loss=True, **settings)
    assert isinstance(direct.loss_forward, DirectSACLoss) and torchrl.loss_forward is torchrl.loss
    assert direct.progress.updates == torchrl.progress.updates == 320  # 4 collections × 40 × 2
    for name in ("policy/actor.safetensors", "policy/critic.safetensors", "state/loss.safetensors"):
        a, b = load_file(str(tmp_path / "torchrl" / name)), load_file(str(tmp_path / "direct" / name))
        assert a.keys() == b.keys()
        for key in a:
            assert torch.equal(a[key], b[key]), f"{name}:{key}"
