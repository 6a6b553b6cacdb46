"""The smoke subset, also run on each other supported Python (``nox -s smoke``): every env id
makes, resets and steps, the pretrained policies load and act, and one selector episode runs."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import occluded_grasp_env
from occluded_grasp_agents import load_policy
from policy_selector import from_pretrained
from policy_selector.evaluate import run_scenario


@pytest.mark.parametrize("env_id", sorted(occluded_grasp_env.ENV_IDS))
def test_every_env_makes_resets_and_steps(env_id: str) -> None:
    env = gymnasium.make(env_id)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert np.isfinite(reward) and reward <= 0.0 and not terminated and not truncated
    assert not info["physics_error"]


@pytest.mark.parametrize("name", ["ground", "side"])
def test_pretrained_policies_load_and_act(name: str) -> None:
    policy = load_policy(name)
    env = gymnasium.make(policy.env_id, **policy.env_kwargs)
    obs, _ = env.reset(seed=0)
    action = policy.act(obs)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)


def test_one_selector_episode() -> None:
    (episode,) = run_scenario(from_pretrained("size"), "ground", 1)
    assert episode.chosen == episode.expected == "ground"
    assert not episode.physics_error
