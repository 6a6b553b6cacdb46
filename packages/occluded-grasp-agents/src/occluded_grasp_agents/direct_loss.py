"""SACLoss's forward pass computed directly from its parameters, bit for bit, with less overhead.

Why this exists: on this project's 2-core CPU one SAC update at 2 × 256 and batch 256 costs
about 9 ms of tensor arithmetic, and TorchRL's ``SACLoss.forward`` (tensordicts, parameter
swaps into the modules, the value estimator's bookkeeping) adds about 3.5 ms on top
(``benchmarks/bench_update.py``). In a whole five-update Ground run that was 10 % of the update
time, 16 % at equal machine speed (docs/results.md).

``DirectSACLoss`` does the arithmetic of ``ClampedTargetSACLoss`` with
``deactivate_vmap=True`` in the same order, on the same parameters (the loss module's own
stacked critic parameters, its actor, its temperature), drawing the same random numbers through
TorchRL's own ``TanhNormal``. Its results, gradients and therefore whole training runs are
identical to the last bit (``tests/test_direct_loss.py``); checkpoints, optimizers and the soft
target update are untouched. It supports exactly the configuration the trainer builds and
refuses any other, naming the setting.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import Tensor, nn
from torch.nn import functional
from torchrl.modules import TanhNormal
from torchrl.objectives.common import AUTO_LOSS_MASK_KEYS
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value import TD0Estimator

from occluded_grasp_agents.loss import ClampedTargetSACLoss

#: The five entries of ``SACLoss``'s output, in its order.
LOSS_KEYS = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")


class DirectSACLoss:
    """Callable like ``loss(sample)``; returns ``SACLoss``'s five outputs as a dict of tensors."""

    def __init__(self, loss: ClampedTargetSACLoss) -> None:
        problems = _unsupported(loss)
        if problems:
            raise ValueError(
                "the direct loss reproduces ClampedTargetSACLoss only with deactivate_vmap=True, "
                "reduction='mean', a TD(0) value estimator, a TanhNormal actor and an MLP critic; "
                f"got {', '.join(problems)}"
            )
        self.loss = loss
        # TorchRL's module layout, listed and tested in torchrl_internals.
        actor_net = loss.actor_network.module[0]
        self._actor_mlp: nn.Module = actor_net.module[0].module
        self._param_extractor: nn.Module = actor_net.module[1].module
        self._distribution_kwargs = dict(loss.actor_network.module[1].distribution_kwargs)
        self._critic_layers = list(loss.qvalue_network.module.named_children())
        value_estimator = loss.value_estimator
        assert isinstance(value_estimator, TD0Estimator)  # checked by _unsupported
        self._gamma: Tensor = value_estimator.gamma
        mask_key = loss.loss_mask_key
        masks = AUTO_LOSS_MASK_KEYS if mask_key == "auto" else () if mask_key is None else (mask_key,)
        #: Entries that would make SACLoss mask or weight the losses, which this class does not do.
        self._refused_keys = (*masks, loss.tensor_keys.priority_weight)

    def __call__(self, sample: TensorDictBase) -> dict[str, Tensor]:
        loss = self.loss
        for key in self._refused_keys:
            if key in sample.keys(include_nested=True):
                raise ValueError(
                    f"sample has {key!r}, which SACLoss would use to mask or weight the losses; "
                    "the direct loss supports unweighted, unmasked minibatches only"
                )
        obs, goal = sample["observation"], sample["desired_goal"]
        # The critic loss first, as SACLoss.forward does: the order fixes the random stream.
        with torch.no_grad():
            alpha = loss.log_alpha.exp()
            next_obs, next_goal = sample["next", "observation"], sample["next", "desired_goal"]
            next_action, next_log_prob = self._policy(next_obs, next_goal)
            target_q = self._critics(loss.target_qvalue_network_params, (next_obs, next_goal, next_action))
            if loss.clamp_target_q:
                target_q = target_q.clamp(max=0.0)
            next_value = (target_q - alpha * next_log_prob.unsqueeze(-1)).min(0)[0]
            not_terminated = (~sample["next", "terminated"]).int()
            target = (sample["next", "reward"] + self._gamma * not_terminated * next_value).squeeze(-1)
        predicted = self._critics(loss.qvalue_network_params, (obs, goal, sample["action"])).squeeze(-1)
        loss_qvalue = distance_loss(
            predicted, target.expand_as(predicted), loss_function=loss.loss_function
        ).sum(0)

        action, log_prob = self._policy(obs, goal)
        q = self._critics(loss.qvalue_network_params, (obs, goal, action), detach=True)
        loss_actor = alpha * log_prob - q.min(0)[0].squeeze(-1)
        log_prob = log_prob.detach()
        loss_alpha = -loss.log_alpha * (log_prob + loss.target_entropy)
        return {
            "loss_actor": loss_actor.mean(),
            "loss_qvalue": loss_qvalue.mean(),
            "loss_alpha": loss_alpha.mean(),
            "alpha": alpha,
            "entropy": (-log_prob).mean(),
        }

    def _policy(self, obs: Tensor, goal: Tensor) -> tuple[Tensor, Tensor]:
        """A reparametrised action and its log-probability, through TorchRL's TanhNormal."""
        loc, scale = self._param_extractor(self._actor_mlp(obs, goal))
        distribution = TanhNormal(loc=loc, scale=scale, **self._distribution_kwargs)
        action, log_prob = distribution.rsample_and_log_prob()
        return action, log_prob

    def _critics(self, params: TensorDictBase, inputs: Sequence[Tensor], detach: bool = False) -> Tensor:
        """Every critic on the same inputs, one after the other, stacked: ``[critics, batch, 1]``.

        The loop, the per-critic concatenation and the unbinding of the stacked parameters are
        those of TorchRL's pseudo-vmap, so the gradients accumulate in the same order.
        """
        layers: list[tuple[nn.Module, Sequence[Tensor], Sequence[Tensor]] | nn.Module] = []
        for name, module in self._critic_layers:
            if isinstance(module, (nn.Linear, nn.LayerNorm)):
                weight, bias = params.get(("module", name, "weight")), params.get(("module", name, "bias"))
                if detach:
                    weight, bias = weight.detach(), bias.detach()
                layers.append((module, weight.unbind(0), bias.unbind(0)))
            else:
                layers.append(module)
        outputs = []
        for index in range(self.loss.num_qvalue_nets):
            x = torch.cat(list(inputs), -1)
            for layer in layers:
                if not isinstance(layer, tuple):
                    x = layer(x)
                elif isinstance(layer[0], nn.LayerNorm):
                    norm = layer[0]
                    x = functional.layer_norm(
                        x, norm.normalized_shape, layer[1][index], layer[2][index], norm.eps
                    )
                else:
                    x = functional.linear(x, layer[1][index], layer[2][index])
            outputs.append(x)
        return torch.stack(outputs, 0)


def _unsupported(loss: ClampedTargetSACLoss) -> list[str]:
    """The settings of ``loss`` that the direct computation would get wrong."""
    problems = []
    if not loss.deactivate_vmap:
        problems.append("deactivate_vmap=False (pass --no-vmap-critics)")
    if loss.reduction != "mean":
        problems.append(f"reduction={loss.reduction!r}")
    if "loss_value" in loss.out_keys:
        problems.append("a value network (SAC v1)")
    if loss.skip_done_states:
        problems.append("skip_done_states=True")
    if loss.min_log_alpha is not None or loss.max_log_alpha is not None:
        problems.append("bounds on alpha")
    distribution = getattr(loss.actor_network.module[-1], "distribution_class", None)
    if distribution is not TanhNormal:
        problems.append(f"actor distribution {getattr(distribution, '__name__', distribution)}")
    if not isinstance(loss.value_estimator, TD0Estimator) or loss.value_estimator.average_rewards:
        problems.append(f"value estimator {type(loss.value_estimator).__name__}")
    allowed = (nn.Linear, nn.LayerNorm, nn.ReLU, nn.Tanh, nn.ELU)
    critic = loss.qvalue_network.module
    if not isinstance(critic, nn.Sequential) or not all(isinstance(m, allowed) for m in critic):
        problems.append(f"critic {type(critic).__name__} (needs Linear, LayerNorm and activation layers)")
    return problems
