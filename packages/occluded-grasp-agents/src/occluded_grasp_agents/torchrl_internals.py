"""The TorchRL internals this package relies on, listed in one place.

Each entry is a private attribute (or module layout) that TorchRL offers no public API for; the
module that uses it says why. ``tests/test_torchrl_internals.py`` checks every entry against the
installed TorchRL and fails, naming the entry, when an upgrade moves one; it also fails on any
TorchRL other than ``TESTED_TORCHRL``, so an upgrade is a deliberate step: re-check the entries,
then raise the version here.
"""

from __future__ import annotations

from typing import Final

#: The TorchRL release these entries were checked against.
TESTED_TORCHRL: Final = "0.15.0"

#: entry → (the module of ours that uses it, what for).
PRIVATE_HOOKS: Final[dict[str, tuple[str, str]]] = {
    "torchrl.objectives.SACLoss._make_vmap": (
        "loss",
        "re-wrap the vmapped critic call after TorchRL builds it, to clamp the target Q at <= 0",
    ),
    "torchrl.objectives.SACLoss._vmap_qnetworkN0": (
        "loss",
        "the vmapped critic call that SACLoss's value and actor losses go through",
    ),
    "torchrl.data.HERReplayBuffer._storage_cache_key": (
        "her",
        "replace the episode-boundary cache key, which breaks once the storage wraps (TorchRL bug)",
    ),
    "ProbabilisticActor.module[0].module[0].module, .module[1].module, .module[1].distribution_kwargs": (
        "direct_loss",
        "the actor's MLP, parameter extractor and TanhNormal settings, to redo SACLoss's forward pass",
    ),
    "SACLoss.target_entropy, CrossQLoss.target_entropy (the loss's ``_target_entropy`` buffer)": (
        "trainer",
        "move the temperature's target in place for --target-entropy-anneal-steps; the losses take "
        "a fixed target at construction",
    ),
    "ValueOperator.module.named_children()": (
        "direct_loss",
        "the critic MLP's layers, applied directly to SACLoss's stacked critic parameters",
    ),
}
