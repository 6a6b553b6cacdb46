"""HER relabelling: future goals from the same episode, rewards equal to the env's own."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import torch
from torchrl.envs.utils import RandomPolicy

from occluded_grasp_agents.envs import make_torchrl_env
from occluded_grasp_agents.her import make_replay_buffer
from occluded_grasp_agents.trainer import KEEP_KEYS
from occluded_grasp_env.reward import RewardWeights


def _filled_buffer(her_ratio: float, episodes: int = 3, env_id: str = "OccludedGrasp-Ground-v0"):  # type: ignore[no-untyped-def]
    torch.manual_seed(0)
    env = make_torchrl_env(env_id, {})
    rb = make_replay_buffer(1000, 256, her_ratio, RewardWeights())
    for i in range(episodes):
        env.set_seed(i)
        rollout = env.rollout(40, RandomPolicy(env.action_spec))
        rb.extend(rollout.select(*KEEP_KEYS))
    return rb


@pytest.mark.parametrize("env_id", ["OccludedGrasp-Ground-v0", "OccludedGrasp-Side-v0"])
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
    assert (info["wall_penalty"] == (env_id == "OccludedGrasp-Side-v0")).all()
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
    env = make_torchrl_env("OccludedGrasp-Ground-v0", {})
    rb = make_replay_buffer(100, 32, 0.6, RewardWeights())  # 2.5 episodes of capacity
    for i in range(4):
        env.set_seed(i)
        rb.extend(env.rollout(40, RandomPolicy(env.action_spec)).select(*KEEP_KEYS))
        batch = rb.sample()
        assert batch.shape == (32,)
    assert len(rb) == 100
