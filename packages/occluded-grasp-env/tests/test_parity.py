"""Numbers of the original code (Wenxuan-Zhou/ungraspable, its robosuite fork) our scene must reproduce."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import grip_site, make

from occluded_grasp_env.goals import grasp_pose


@pytest.mark.parametrize("physics", ["fast", "reference"])
def test_initial_end_effector_pose(physics: str) -> None:
    env = make(joint_noise=0.0, physics=physics)
    env.reset(seed=0)
    u = env.unwrapped
    np.testing.assert_allclose(grip_site(env), [0.4944, 0.0, 0.1480], atol=3e-3)
    np.testing.assert_allclose(u.data.xpos[u.ids.hand_body], [0.4915, 0.0, 0.2450], atol=3e-3)


def test_fixed_ground_goal() -> None:
    goal = grasp_pose(1.5, np.array([0.075, 0.1, 0.025]), "ground")
    np.testing.assert_allclose(goal, [-0.152, 0, 0, 0.70710678, 0, 0.70710678, 0], atol=1e-6)


def test_fixed_side_goal() -> None:
    goal = grasp_pose(1.5, np.array([0.03, 0.1, 0.03]), "side")
    np.testing.assert_allclose(goal, [0, 0, 0.107, 0, 0, 1, 0], atol=1e-6)


def test_initial_ground_reward_and_penalty() -> None:
    env = make(joint_noise=0.0)
    obs, info = env.reset(seed=0)
    assert info["occlusion_penalty"] == pytest.approx(-3.167, abs=0.05)
    reward = env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    assert reward == pytest.approx(-12.05, abs=0.3)
    np.testing.assert_allclose(info["object_pose"][:3], [0.65, 0.0, 0.09], atol=1e-6)


def test_initial_side_penalty() -> None:
    _, info = make("OccludedGrasp-Side-v1", joint_noise=0.0).reset(seed=0)
    assert info["occlusion_penalty"] == pytest.approx(-2.667, abs=0.05)


def test_unoccluded_goal_has_no_penalty() -> None:
    _, info = make("OccludedGrasp-None-v1", joint_noise=0.0).reset(seed=0)
    assert info["occlusion_penalty"] == 0.0
    gap = info["wall_x"] - (info["object_pose"][0] + 0.5 * info["object_size"][0])
    assert 0.05 <= gap <= 0.10


def test_ground_box_rests_in_place(ground_env) -> None:  # type: ignore[no-untyped-def]
    ground_env.reset(seed=0)
    for _ in range(10):
        _, _, _, _, info = ground_env.step(np.zeros(6))
    np.testing.assert_allclose(info["object_pose"][:3], [0.65, 0.0, 0.09], atol=2e-3)
