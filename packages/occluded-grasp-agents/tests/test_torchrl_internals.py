"""Every private TorchRL hook we use still exists and behaves as we rely on (see torchrl_internals)."""

from __future__ import annotations

import torch
import torchrl
from tensordict import TensorDict
from torch import nn
from torchrl.data import HERReplayBuffer, LazyTensorStorage
from torchrl.objectives import CrossQLoss, SACLoss

from occluded_grasp_agents.models import NetworkSpec, make_actor, make_critic
from occluded_grasp_agents.torchrl_internals import PRIVATE_HOOKS, TESTED_TORCHRL

SPEC = NetworkSpec(observation_dim=21, goal_dim=7, action_dim=6, hidden_sizes=(8,))


def test_torchrl_is_the_release_the_hooks_were_checked_against() -> None:
    assert torchrl.__version__.split("+")[0] == TESTED_TORCHRL, (
        f"TorchRL {torchrl.__version__} is installed; the private hooks in "
        f"occluded_grasp_agents/torchrl_internals.py were checked against {TESTED_TORCHRL}: "
        f"re-check {sorted(PRIVATE_HOOKS)} and raise TESTED_TORCHRL"
    )


def test_sacloss_builds_the_vmapped_critic_call_we_wrap() -> None:
    assert callable(getattr(SACLoss, "_make_vmap", None)), "SACLoss._make_vmap is gone"
    loss = SACLoss(actor_network=make_actor(SPEC), qvalue_network=make_critic(SPEC), num_qvalue_nets=2)
    assert callable(getattr(loss, "_vmap_qnetworkN0", None)), "SACLoss._vmap_qnetworkN0 is gone"


def test_her_buffer_cache_key_is_the_length_cursor_full_triple() -> None:
    storage = LazyTensorStorage(8)
    buffer = HERReplayBuffer(lambda td: td["next", "reward"], storage=storage, batch_size=2)
    buffer.extend(TensorDict({"x": torch.zeros(3), "next": {"reward": torch.zeros(3, 1)}}, batch_size=[3]))
    key = buffer._storage_cache_key(storage)
    assert isinstance(key, tuple) and len(key) == 3, key


def test_actor_and_critic_have_the_layout_the_direct_loss_reads() -> None:
    actor, critic = make_actor(SPEC), make_critic(SPEC)
    body = actor.module[0]
    assert isinstance(body.module[0].module, nn.Module)
    assert isinstance(body.module[1].module, nn.Module)
    assert isinstance(dict(actor.module[1].distribution_kwargs), dict)
    layers = dict(critic.module.named_children())
    assert any(isinstance(layer, nn.Linear) for layer in layers.values())


def test_the_losses_target_entropy_is_their_buffer_so_filling_it_moves_the_target() -> None:
    for loss_class in (SACLoss, CrossQLoss):
        loss = loss_class(
            actor_network=make_actor(SPEC),
            qvalue_network=make_critic(SPEC),
            num_qvalue_nets=2,
            target_entropy=-6.0,
        )
        loss.target_entropy.fill_(-9.0)
        assert float(loss.target_entropy) == -9.0, f"{loss_class.__name__}.target_entropy is a copy"
        assert float(loss.state_dict()["_target_entropy"]) == -9.0
