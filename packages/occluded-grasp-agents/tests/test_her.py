"""HER relabelling: future goals from the same episode, rewards equal to the env's own."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import torch
from torchrl.envs.utils import RandomPolicy

from occluded_grasp_agents.envs import make_torchrl_env
from occluded_grasp_agents.her import make_replay_buffer, make_reward_fn, sample_minibatches
from occluded_grasp_agents.trainer import KEEP_KEYS
from occluded_grasp_env.reward import RewardWeights


def _filled_buffer(her_ratio: float, episodes: int = 3, env_id: str = "OccludedGrasp-Ground-v1"):  # type: ignore[no-untyped-def]
    torch.manual_seed(0)
    env = make_torchrl_env(env_id, {})
    rb = make_replay_buffer(1000, 256, her_ratio, RewardWeights())
    for i in range(episodes):
        env.set_seed(i)
        rollout = env.rollout(40, RandomPolicy(env.action_spec))
        rb.extend(rollout.select(*KEEP_KEYS))
    return rb


@pytest.mark.parametrize("env_id", ["OccludedGrasp-Ground-v1", "OccludedGrasp-Side-v1"])
def test_relabelled_rewards_equal_the_envs_compute_reward(env_id: str) -> None:
    """Side's wall term and Ground's lack of one both survive the buffer."""
    rb = _filled_buffer(her_ratio=1.0, env_id=env_id)
    batch = rb.sample()
    env = gymnasium.make(env_id).unwrapped
    info = {
        "object_pose": batch["next", "object_pose"].double().numpy(),
        "floor_z": batch["next", "floor_z"].double().numpy(),
        "wall_x": batch["next", "wall_x"].double().numpy(),
        "wall_penalty": batch["next", "wall_penalty"].numpy(),
    }
    assert (info["wall_penalty"] == (env_id == "OccludedGrasp-Side-v1")).all()
    expected = env.compute_reward(
        batch["next", "achieved_goal"].double().numpy(), batch["desired_goal"].double().numpy(), info
    )
    np.testing.assert_allclose(batch["next", "reward"].squeeze(-1).numpy(), expected, rtol=1e-4, atol=1e-3)
    assert not np.allclose(expected, expected[0])


def test_future_goals_come_from_the_same_episode_at_or_after_the_step() -> None:
    rb = _filled_buffer(her_ratio=0.6)
    storage = rb.storage[:]
    batch, info = rb.sample(return_info=True)
    index = info["index"]
    n_her = int(256 * 0.6)
    achieved = storage["next", "achieved_goal"]
    for row in range(256):
        i = int(index[row])
        goal = batch["desired_goal"][row]
        if row < n_her:
            episode_end = (i // 40) * 40 + 39
            matches = [j for j in range(i, episode_end + 1) if torch.equal(achieved[j], goal)]
            assert matches, f"relabelled goal of transition {i} is not a later achieved goal of its episode"
            assert torch.equal(batch["desired_goal"][row], batch["next", "desired_goal"][row])
        else:
            assert torch.equal(goal, storage["desired_goal"][i])  # 40 % keep the rollout goal
            assert torch.equal(batch["next", "reward"][row], storage["next", "reward"][i])


def test_sampling_keeps_working_after_the_storage_wraps() -> None:
    torch.manual_seed(0)
    env = make_torchrl_env("OccludedGrasp-Ground-v1", {})
    rb = make_replay_buffer(100, 32, 0.6, RewardWeights())  # 2.5 episodes of capacity
    for i in range(4):
        env.set_seed(i)
        rb.extend(env.rollout(40, RandomPolicy(env.action_spec)).select(*KEEP_KEYS))
        batch = rb.sample()
        assert batch.shape == (32,)
    assert len(rb) == 100


def test_minibatches_drawn_together_are_relabelled_like_single_samples() -> None:
    """Each of the minibatches has ``her_ratio`` of relabelled goals (up to one), placed first."""
    rb = _filled_buffer(her_ratio=0.6)
    storage = rb.storage[:]
    torch.manual_seed(1)
    minibatches = sample_minibatches(rb, batch_size=32, count=7)
    assert minibatches.batch_size == torch.Size([7, 32])
    fixed_goal = storage["desired_goal"][0]
    assert (storage["desired_goal"] == fixed_goal).all()  # the rollouts' goal: Ground's fixed grasp
    for minibatch in minibatches.unbind(0):
        relabelled = (minibatch["desired_goal"] != fixed_goal).any(-1)
        count = int(relabelled.sum())
        assert count in (int(32 * 0.6), int(32 * 0.6) + 1)
        assert relabelled[:count].all() and not relabelled[count:].any()  # relabelled ones first
        # the rewards follow the goals, as in a single sample
        np.testing.assert_allclose(
            make_reward_fn(RewardWeights())(minibatch).numpy(), minibatch["next", "reward"].numpy(), atol=1e-5
        )
    assert not torch.equal(minibatches[0]["action"], minibatches[1]["action"])


def test_sample_minibatches_rejects_empty_requests() -> None:
    rb = _filled_buffer(her_ratio=0.6, episodes=1)
    with pytest.raises(ValueError, match="count=0 must both be >= 1"):
        sample_minibatches(rb, batch_size=32, count=0)
