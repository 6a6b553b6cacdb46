"""Randomization ranges: sampled per episode, editable on a live env, recompiling only for sizes."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import make

from occluded_grasp_env import Randomization, Range, grasp_pose
from occluded_grasp_env.rotations import quat_rotate


def test_live_changes_apply_at_next_reset_without_recompiling() -> None:
    env = make().unwrapped
    env.reset(seed=0)
    model = env.model
    env.randomization.set_range("table_friction", 0.7, 0.7)
    env.randomization.set_range("gripper_friction", 2.0, 2.0)
    env.randomization.set_range("table_offset_x", 0.52, 0.52)
    env.randomization.set_range("table_offset_z", 0.055, 0.055)
    env.randomization.set_range("object_density", 172.0, 172.0)
    _, info = env.reset(seed=1)
    assert env.model is model
    np.testing.assert_allclose(model.geom_friction[env.ids.bin_geoms, 0], 0.7)
    np.testing.assert_allclose(model.geom_friction[env.ids.gripper_geoms, 0], 2.0)
    assert info["floor_z"] == pytest.approx(0.055) and info["wall_x"] == pytest.approx(0.745)
    assert model.body_mass[env.ids.object_body] == pytest.approx(172.0 * 0.15 * 0.2 * 0.05)
    # the box rests on the moved floor, touching the moved wall
    np.testing.assert_allclose(info["object_pose"][:3], [0.745 - 0.075, 0.0, 0.055 + 0.025], atol=1e-9)


def test_size_change_recompiles_with_the_new_box() -> None:
    env = make().unwrapped
    env.reset(seed=0)
    model = env.model
    env.randomization.set_range("object_size_z", 0.06, 0.06)
    _, info = env.reset(seed=0)
    assert env.model is not model
    np.testing.assert_allclose(env.model.geom("object_collision").size, [0.075, 0.1, 0.03])
    np.testing.assert_allclose(info["object_size"], [0.15, 0.2, 0.06])
    same = env.model
    env.reset(seed=1)
    env.reset(seed=2)
    assert env.model is same  # same size again: no recompile


def test_ranges_are_sampled_within_bounds() -> None:
    env = make(
        object_size=((0.14, 0.16), 0.2, (0.04, 0.06)),
        wall_gap=(0.0, 0.02),
        randomization={"object_y": (-0.03, 0.03), "object_yaw": (-0.2, 0.2)},
    ).unwrapped
    seen = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        size = info["object_size"]
        assert 0.14 <= size[0] <= 0.16 and size[1] == pytest.approx(0.2) and 0.04 <= size[2] <= 0.06
        pos, quat = info["object_pose"][:3], info["object_pose"][3:]
        assert -0.03 <= pos[1] <= 0.03
        corners = np.array([[sx, sy, 0] for sx in (-1, 1) for sy in (-1, 1)]) * 0.5 * size
        far_x = (pos + quat_rotate(quat, corners))[:, 0].max()
        gap = info["wall_x"] - far_x
        assert -1e-9 <= gap <= 0.02 + 1e-9
        seen.append(size[0])
    assert len(set(seen)) == 6


def test_observation_noise_perturbs_only_the_observation() -> None:
    env = make(randomization={"object_pos_noise": 0.01, "object_ori_noise": 0.05}, joint_noise=0.0)
    clean = make(joint_noise=0.0)
    obs, info = env.reset(seed=0)
    ref, _ = clean.reset(seed=0)
    np.testing.assert_allclose(obs["achieved_goal"], ref["achieved_goal"], atol=1e-12)
    seen_box = obs["observation"][7:10]
    assert 0.0 < np.linalg.norm(seen_box - info["object_pose"][:3]) < 0.06
    assert np.linalg.norm(obs["observation"][10:14]) == pytest.approx(1.0)


def test_mixed_draws_every_type_and_options_pick_one() -> None:
    env = make("OccludedGrasp-Mixed-v1").unwrapped
    types = {int(env.reset(seed=s)[1]["occlusion_type"]) for s in range(12)}
    assert types == {0, 1, 2}
    _, info = env.reset(seed=0, options={"occlusion_type": "side"})
    assert env.occlusion_type == "side" and info["occlusion_type"] == 1
    np.testing.assert_allclose(info["object_size"], [0.06, 0.2, 0.06])


def test_wall_penalty_follows_the_episodes_occlusion_type_unless_set() -> None:
    """Ground charges only the floor (the paper's code), Side and None the wall too (DeepRob's)."""
    env = make("OccludedGrasp-Mixed-v1").unwrapped
    for kind, counts in (("ground", False), ("side", True), ("none", True), ("ground", False)):
        _, info = env.reset(seed=0, options={"occlusion_type": kind})
        assert info["wall_penalty"] == counts, kind
        _, _, _, _, info = env.step(np.zeros(6))
        assert info["wall_penalty"] == counts, kind
    forced = make("OccludedGrasp-Ground-v1", wall_penalty=True).unwrapped
    assert forced.reset(seed=0)[1]["wall_penalty"]
    assert not make("OccludedGrasp-Side-v1", wall_penalty=False).unwrapped.reset(seed=0)[1]["wall_penalty"]


@pytest.mark.parametrize(
    ("env_id", "goal_range", "bounds"),
    [
        ("OccludedGrasp-Ground-v1", "all", (0.0, 4.0)),
        ("OccludedGrasp-Ground-v1", "back", (3.0, 4.0)),
        ("OccludedGrasp-Side-v1", "all", (0.25, 2.75)),
        ("OccludedGrasp-Side-v1", (1.2, 1.8), (1.2, 1.8)),
    ],
)
def test_goal_ranges(env_id: str, goal_range: object, bounds: tuple[float, float]) -> None:
    env = make(env_id, goal_range=goal_range).unwrapped
    assert env.randomization.goal.as_tuple() == bounds
    desired = set()
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        u = env._episode["goal"]  # the goal drawn for this episode
        assert bounds[0] <= u <= bounds[1], (seed, u, bounds)
        expected = grasp_pose(u, 0.5 * env._object_size, env.occlusion_type)
        np.testing.assert_allclose(obs["desired_goal"], expected, rtol=0, atol=1e-12)
        desired.add(tuple(obs["desired_goal"].round(6)))
    assert len(desired) == 6  # a range, not one fixed goal


def test_randomization_round_trips_through_a_dict() -> None:
    rand = Randomization.from_dict({"table_friction": (0.1, 0.5), "object_density": 43})
    again = Randomization.from_dict(rand.to_dict())
    assert again == rand
    assert again.object_density == Range(43.0, 43.0)
    with pytest.raises(ValueError, match="unknown randomization 'friction'"):
        rand.set_range("friction", 0, 1)
    with pytest.raises(ValueError, match="finite"):
        Range(0.0, float("inf"))
