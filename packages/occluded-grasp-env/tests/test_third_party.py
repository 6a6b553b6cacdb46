"""Third-party learners train on the env unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import make


def test_stable_baselines3_sac_with_her_runs() -> None:
    from stable_baselines3 import SAC, HerReplayBuffer

    env = make("OccludedGrasp-Ground-v1")
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={
            "n_sampled_goal": 4,
            "goal_selection_strategy": "future",
            "copy_info_dict": True,
        },
        learning_starts=80,
        batch_size=32,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=200)
    assert model.num_timesteps == 200
    buffer = model.replay_buffer
    assert buffer.size() > 0
    obs, info = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (6,) and np.all(np.abs(action) <= 1.0)

    # SB3 relabels with the env's compute_reward; recompute it from the sampled transitions. The
    # next observation holds the box pose that the transition's info recorded (no observation
    # noise by default), and this task has fixed floor and wall geometry.
    batch = buffer.sample(256, env=model.get_vec_normalize_env())
    desired = batch.observations["desired_goal"].numpy()
    achieved = batch.next_observations["achieved_goal"].numpy()
    n = len(desired)
    geometry = {
        "object_pose": batch.next_observations["observation"].numpy()[:, 7:14],
        "floor_z": np.full(n, info["floor_z"]),
        "wall_x": np.full(n, info["wall_x"]),
        "wall_penalty": np.full(n, info["wall_penalty"]),
    }
    expected = env.unwrapped.compute_reward(achieved, desired, geometry)
    np.testing.assert_allclose(batch.rewards.numpy().reshape(-1), expected, rtol=1e-6, atol=1e-6)
    relabelled = ~np.all(np.isclose(desired, obs["desired_goal"]), axis=1)
    assert relabelled.mean() > 0.5  # most of the batch carries future achieved goals


def test_torchrl_gym_env_passes_check_env_specs() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("OccludedGrasp-Side-v1")
    check_env_specs(env, seed=0)
    env.auto_register_info_dict()  # the info entries the HER reward needs become specced keys
    check_env_specs(env, seed=0)
    rollout = env.rollout(3)
    assert rollout["next", "achieved_goal"].shape == (3, 7)
    assert rollout["next", "object_pose"].shape == (3, 7)
