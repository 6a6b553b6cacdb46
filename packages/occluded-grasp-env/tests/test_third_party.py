"""Third-party learners train on the env unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import make


def test_stable_baselines3_sac_with_her_runs() -> None:
    from stable_baselines3 import SAC, HerReplayBuffer

    env = make("OccludedGrasp-Ground-v0")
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
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (6,) and np.all(np.abs(action) <= 1.0)


def test_torchrl_gym_env_passes_check_env_specs() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("OccludedGrasp-Side-v0")
    check_env_specs(env, seed=0)
    env.auto_register_info_dict()  # the info entries the HER reward needs become specced keys
    check_env_specs(env, seed=0)
    rollout = env.rollout(3)
    assert rollout["next", "achieved_goal"].shape == (3, 7)
    assert rollout["next", "object_pose"].shape == (3, 7)
