"""Hindsight relabelling on TorchRL's ``HERReplayBuffer`` with the env's own torch reward."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import HERReplayBuffer, LazyTensorStorage

from occluded_grasp_env.reward import GEOMETRY_KEYS as INFO_GEOMETRY_KEYS
from occluded_grasp_env.reward import RewardWeights
from occluded_grasp_env.reward_torch import reward_terms_torch

#: Where the relabelled reward finds the transition's geometry (TorchRL's GymEnv puts the env's
#: info entries next to the observation once ``auto_register_info_dict()`` is called).
ACHIEVED_GOAL_KEY = ("next", "achieved_goal")
GEOMETRY_KEYS = tuple(("next", key) for key in INFO_GEOMETRY_KEYS)


def make_reward_fn(weights: RewardWeights) -> Callable[[TensorDictBase], torch.Tensor]:
    """The env's reward, recomputed from each relabelled transition's stored data."""

    def reward_fn(td: TensorDictBase) -> torch.Tensor:
        pose, floor_z, wall_x, wall_counts = (td.get(key) for key in GEOMETRY_KEYS)
        achieved, desired = td.get(ACHIEVED_GOAL_KEY), td.get("desired_goal")
        terms = reward_terms_torch(achieved, desired, pose, floor_z, wall_x, wall_counts, weights=weights)
        return terms["reward"].unsqueeze(-1)

    return reward_fn


class _WrapSafeHERReplayBuffer(HERReplayBuffer):
    """``HERReplayBuffer`` that keeps working once its storage is full.

    TorchRL 0.15 caches episode boundaries under a key that holds the storage's write cursor;
    after the storage wraps, that cursor is a tensor and comparing keys raises "Boolean value of
    Tensor with more than one value is ambiguous". The key only needs to change when the cursor
    does, so we use the cursor's values.
    """

    def _storage_cache_key(self, storage: Any) -> tuple[Any, ...]:
        # A private TorchRL hook, listed and tested in torchrl_internals.
        length, cursor, full = super()._storage_cache_key(storage)
        if isinstance(cursor, torch.Tensor):
            cursor = tuple(cursor.reshape(-1).tolist())
        return (length, cursor, full)


def make_replay_buffer(
    capacity: int,
    batch_size: int,
    her_ratio: float,
    weights: RewardWeights,
    device: torch.device | str = "cpu",
) -> HERReplayBuffer:
    """A "future"-strategy HER buffer; the first ``her_ratio`` of each batch is relabelled.

    ``achieved_goal_key=("next", "achieved_goal")``: the reward of a transition depends on the
    state it leads to, and TorchRL's default would draw the goal one step early. The storage
    (and so the relabelling) lives on ``device``, the learner's.
    """
    return _WrapSafeHERReplayBuffer(
        make_reward_fn(weights),
        her_ratio=her_ratio,
        strategy="future",
        achieved_goal_key=ACHIEVED_GOAL_KEY,
        storage=LazyTensorStorage(capacity, device=device),
        batch_size=batch_size,
    )


def sample_minibatches(buffer: HERReplayBuffer, batch_size: int, count: int) -> TensorDictBase:
    """``count`` minibatches of ``batch_size`` from one buffer call, shaped ``[count, batch_size]``.

    Between two collections the buffer does not change, so the minibatches of all the updates
    that follow a collection can be drawn at once: one call to TorchRL's sampler (indices, future
    goals, relabelled rewards) instead of ``count`` (one call costs 1.0–1.2 ms on CPU, against
    0.2–0.8 ms per minibatch drawn together: ``benchmarks/bench_update.py``). The buffer
    relabels the *first* ``her_ratio`` of what it returns, so minibatch ``k`` takes every
    ``count``-th transition starting at ``k``: each keeps the relabelled transitions first, as a
    single ``buffer.sample()`` does, with the same number of them up to one.
    """
    if batch_size < 1 or count < 1:
        raise ValueError(f"batch_size={batch_size} and count={count} must both be >= 1")
    with warnings.catch_warnings():  # the buffer's own batch size is the per-update one
        warnings.filterwarnings("ignore", message="Got conflicting batch_sizes", category=UserWarning)
        drawn: TensorDictBase = buffer.sample(batch_size=batch_size * count)
    order = torch.arange(batch_size * count).reshape(batch_size, count).T.reshape(-1)
    return drawn[order].reshape(count, batch_size)
