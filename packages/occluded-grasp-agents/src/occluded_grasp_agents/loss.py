"""SAC loss: TorchRL's ``SACLoss`` plus the original's clamp of the target Q at <= 0."""

from __future__ import annotations

from typing import Any

from tensordict import TensorDictBase
from torchrl.objectives import SACLoss


class ClampedTargetSACLoss(SACLoss):
    """``SACLoss`` whose bootstrap uses ``min(min_i Q'_i, 0)``, if ``clamp_target_q`` is set.

    All our rewards are <= 0, so the true Q is too; the clamp keeps over-estimated targets from
    feeding back (as the original code's customized rlkit SAC trainer does). TorchRL has no
    option for it, and its target computation is one long method; rather than copying that
    method we wrap the vmapped Q call and clamp its output when it is evaluated with the
    *target* parameters. The entropy term is subtracted after that call, exactly as in the
    original.
    """

    def __init__(self, *args: Any, clamp_target_q: bool = True, **kwargs: Any) -> None:
        self.clamp_target_q = clamp_target_q
        super().__init__(*args, **kwargs)

    def _make_vmap(self) -> None:
        # Private TorchRL hooks, listed and tested in torchrl_internals.
        super()._make_vmap()
        vmapped: Any = self._vmap_qnetworkN0  # type: ignore[has-type]

        def call(td: TensorDictBase, params: Any) -> TensorDictBase:
            out: TensorDictBase = vmapped(td, params)
            if self.clamp_target_q and params is self.target_qvalue_network_params:
                key = self.tensor_keys.state_action_value
                out.set(key, out.get(key).clamp(max=0.0))
            return out

        self._vmap_qnetworkN0 = call
