"""compute_reward: batched == loop == torch twin; info in every form SB3 and TorchRL pass."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from env_helpers import make
from hypothesis import given, settings
from hypothesis import strategies as st

from occluded_grasp_env import REWARD_ARGUMENTS, OccludedGraspEnv
from occluded_grasp_env.goals import grasp_pose
from occluded_grasp_env.reward import RewardWeights, reward_terms
from occluded_grasp_env.rotations import axis_angle_quat, quat_mul


def _random_transitions(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, list[dict[str, np.ndarray]]]:
    rng = np.random.default_rng(seed)

    def poses(scale: float) -> np.ndarray:
        quat = rng.normal(size=(n, 4))
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        return np.concatenate((rng.normal(scale=scale, size=(n, 3)), quat), axis=1)

    achieved, desired, objects = poses(0.1), poses(0.1), poses(0.05)
    objects[:, :3] += [0.65, 0.0, 0.09]
    infos = [
        {
            "object_pose": objects[i],
            "floor_z": np.float64(0.065 + 0.01 * rng.normal()),
            "wall_x": np.float64(0.725),
            "wall_penalty": np.bool_(i % 2),
        }
        for i in range(n)
    ]
    return achieved, desired, infos


def test_batched_equals_loop_for_every_info_form() -> None:
    env = make().unwrapped
    achieved, desired, infos = _random_transitions(64, 0)
    loop = np.array([env.compute_reward(a, d, i) for a, d, i in zip(achieved, desired, infos, strict=True)])
    as_list = env.compute_reward(achieved, desired, infos)
    as_object_array = env.compute_reward(achieved, desired, np.array(infos, dtype=object))
    as_dict = env.compute_reward(achieved, desired, {k: np.stack([i[k] for i in infos]) for k in infos[0]})
    assert as_list.shape == (64,)
    np.testing.assert_allclose(as_list, loop, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(as_list, as_object_array)
    np.testing.assert_array_equal(as_list, as_dict)
    assert np.any(loop < -5.0) and np.all(loop <= 0.0)


def test_leading_dimensions_are_kept() -> None:
    env = make().unwrapped
    achieved, desired, infos = _random_transitions(12, 1)
    info = {k: np.stack([i[k] for i in infos]).reshape(3, 4, *np.shape(infos[0][k])) for k in infos[0]}
    out = env.compute_reward(achieved.reshape(3, 4, 7), desired.reshape(3, 4, 7), info)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out.reshape(-1), env.compute_reward(achieved, desired, infos))


def test_torch_twin_matches_numpy() -> None:
    torch = pytest.importorskip("torch")
    from occluded_grasp_env.reward_torch import reward_terms_torch

    achieved, desired, infos = _random_transitions(256, 2)
    obj = np.stack([i["object_pose"] for i in infos])
    floor = np.array([i["floor_z"] for i in infos])
    wall = np.array([i["wall_x"] for i in infos])
    counts = np.array([i["wall_penalty"] for i in infos])
    achieved[:8] = desired[:8]  # some successes, so that the miss penalty is 0 somewhere
    weights = RewardWeights(miss_penalty=1.5)
    ref = reward_terms(achieved, desired, obj, floor, wall, counts, weights)
    assert 0 < ref["is_success"].sum() < len(achieved)
    for dtype, tol in ((torch.float64, 1e-10), (torch.float32, 1e-4)):
        out = reward_terms_torch(
            *(torch.as_tensor(x, dtype=dtype) for x in (achieved, desired, obj, floor, wall)),
            torch.as_tensor(counts),
            weights=weights,
        )
        assert out["miss_penalty"].dtype == dtype
        keys = ("reward", "pose_reward", "occlusion_penalty", "miss_penalty", "pos_diff_m", "rot_diff_rad")
        for key in keys:
            np.testing.assert_allclose(
                out[key].numpy(), ref[key], atol=tol * max(1.0, np.abs(ref[key]).max())
            )
        if dtype == torch.float64:
            np.testing.assert_array_equal(out["is_success"].numpy(), ref["is_success"])


def test_step_reward_is_compute_reward_of_the_step() -> None:
    env = make("OccludedGrasp-Side-v1")
    env.reset(seed=3)
    for _ in range(3):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert reward == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)


def test_geometry_comes_from_info_not_env_state() -> None:
    """Quirk Q9: a relabelled transition keeps the floor height it was collected with."""
    env = make().unwrapped
    obs, info = env.reset(seed=0)
    before = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    env.randomization.set_range("table_offset_z", 0.055, 0.055)
    env.reset(seed=1)
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == before
    lower = dict(info, floor_z=np.float64(0.0))
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], lower) > before


def test_quaternion_sign_does_not_change_the_rotation_distance() -> None:
    """Quirk Q6: q and −q are the same rotation."""
    goal = grasp_pose(1.5, np.array([0.075, 0.1, 0.025]), "ground")
    flipped = goal.copy()
    flipped[3:] *= -1.0
    terms = reward_terms(flipped, goal, [0.65, 0, 0.09, 1, 0, 0, 0], 0.065, 0.725, True)
    assert terms["rot_diff_rad"] == pytest.approx(0.0, abs=1e-6)


def test_success_needs_position_rotation_and_no_penalty() -> None:
    goal = grasp_pose(1.5, np.array([0.075, 0.1, 0.025]), "ground")
    tipped = np.concatenate(([0.6, 0, 0.2], axis_angle_quat((0, 1, 0), np.pi / 2)))
    flat = np.array([0.65, 0, 0.09, 1, 0, 0, 0])
    assert reward_terms(goal, goal, tipped, 0.065, 0.725, True)["is_success"]
    assert not reward_terms(goal, goal, flat, 0.065, 0.725, True)["is_success"]  # blocked by the floor
    near = goal.copy()
    near[0] += 0.025
    assert reward_terms(near, goal, tipped, 0.065, 0.725, True)["is_success"]
    near[0] += 0.01
    assert not reward_terms(near, goal, tipped, 0.065, 0.725, True)["is_success"]
    turned = goal.copy()
    turned[3:] = quat_mul(axis_angle_quat((0, 0, 1), np.radians(11)), goal[3:])
    assert not reward_terms(turned, goal, tipped, 0.065, 0.725, True)["is_success"]


def test_wall_term_counts_only_where_the_transition_says() -> None:
    """A box tipped up to stand against the wall: the Ground grasp has one finger over the wall."""
    goal = grasp_pose(1.5, np.array([0.075, 0.1, 0.025]), "ground")
    standing = np.concatenate(([0.70, 0, 0.14], axis_angle_quat((0, 1, 0), np.pi / 2)))
    free = reward_terms(goal, goal, standing, 0.065, 0.725, False)
    assert free["is_success"] and free["occlusion_penalty"] == 0.0
    charged = reward_terms(goal, goal, standing, 0.065, 0.725, True)
    # Finger base and tip 1.5 cm beyond the wall, the hand's end 6.5 cm: beta * mean over six points.
    assert charged["occlusion_penalty"] == pytest.approx(-200 * (0.015 + 0.015 + 0.065) / 6, abs=1e-6)
    assert not charged["is_success"]
    batched = reward_terms([goal, goal], [goal, goal], standing, 0.065, 0.725, [False, True])
    np.testing.assert_array_equal(batched["is_success"], [True, False])


def test_batched_transitions_differ_where_the_wall_counts() -> None:
    env = make().unwrapped
    achieved, desired, infos = _random_transitions(64, 0)
    with_flag = env.compute_reward(achieved, desired, infos)
    all_on = env.compute_reward(achieved, desired, [dict(i, wall_penalty=np.bool_(True)) for i in infos])
    counted = np.array([bool(i["wall_penalty"]) for i in infos])
    np.testing.assert_array_equal(with_flag[counted], all_on[counted])
    assert np.all(all_on <= with_flag) and np.any(all_on[~counted] < with_flag[~counted])


def test_reward_weights_are_used() -> None:
    env = make(alpha1=0.0, alpha2=0.0, beta=1.0, joint_noise=0.0)
    _, info = env.reset(seed=0)
    assert info["pose_reward"] == 0.0
    assert info["occlusion_penalty"] == pytest.approx(-3.167 / 200, abs=1e-3)
    with pytest.raises(ValueError, match="beta"):
        RewardWeights(beta=-1.0)


def test_miss_penalty_charges_exactly_the_steps_that_miss() -> None:
    achieved, desired, infos = _random_transitions(64, 3)
    achieved[:8] = desired[:8]
    geometry = {k: np.stack([i[k] for i in infos]) for k in infos[0]}
    plain = reward_terms(achieved, desired, **geometry)
    charged = reward_terms(achieved, desired, **geometry, weights=RewardWeights(miss_penalty=1.5))
    success = plain["is_success"]
    assert 0 < success.sum() < len(success)
    np.testing.assert_array_equal(charged["is_success"], success)
    np.testing.assert_array_equal(charged["miss_penalty"], np.where(success, 0.0, -1.5))
    np.testing.assert_allclose(charged["reward"], plain["reward"] + np.where(success, 0.0, -1.5))
    np.testing.assert_array_equal(plain["miss_penalty"], 0.0)
    env = make(miss_penalty=1.5).unwrapped
    assert env.weights.miss_penalty == 1.5
    np.testing.assert_allclose(env.compute_reward(achieved, desired, infos), charged["reward"], atol=1e-12)
    with pytest.raises(ValueError, match=r"miss_penalty=-1\.0"):
        RewardWeights(miss_penalty=-1.0)


def test_missing_geometry_names_the_fix() -> None:
    env = make().unwrapped
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="copy_info_dict"):
        env.compute_reward(obs["achieved_goal"][None], obs["desired_goal"][None], [{}])
    with pytest.raises(ValueError, match=r"\(\.\.\., 7\)"):
        env.compute_reward(np.zeros(6), np.zeros(6), {})


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.floats(0.0, 4.0, exclude_max=True), st.sampled_from(["ground", "side"]))
def test_every_goal_is_a_unit_quaternion_at_grip_depth(u: float, occlusion: str) -> None:
    half = np.array([0.075, 0.1, 0.025]) if occlusion == "ground" else np.array([0.03, 0.1, 0.03])
    goal = grasp_pose(u, half, occlusion)  # type: ignore[arg-type]
    assert np.linalg.norm(goal[3:]) == pytest.approx(1.0)
    site = goal[:3] + quat_mul(quat_mul(goal[3:], [0, 0, 0, 0.097]), goal[3:] * [1, -1, -1, -1])[1:]
    assert np.all(np.abs(site) <= half + 1e-9)  # the grip site stays within the box


def test_the_reward_arguments_change_the_reward_and_nothing_else() -> None:
    """What a selector relies on when it runs policies trained with other reward weights in one env."""
    assert set(REWARD_ARGUMENTS) <= set(inspect.signature(OccludedGraspEnv).parameters)
    plain = make("OccludedGrasp-Side-v1")
    weighted = make(
        "OccludedGrasp-Side-v1", alpha1=20.0, alpha2=8.6, beta=50.0, miss_penalty=1.5, wall_penalty=False
    )
    rng = np.random.default_rng(3)
    a, _ = plain.reset(seed=11)
    b, _ = weighted.reset(seed=11)
    rewards = []
    for _ in range(6):
        action = rng.uniform(-1, 1, plain.action_space.shape)
        a, ra, *_, info_a = plain.step(action)
        b, rb, *_, info_b = weighted.step(action)
        assert all(np.array_equal(a[k], b[k]) for k in a)
        assert info_a.keys() == info_b.keys()
        terms = {"pose_reward", "occlusion_penalty", "miss_penalty", "wall_penalty"}  # the reward's own
        assert [k for k in info_a.keys() - terms if not np.array_equal(info_a[k], info_b[k])] == []
        rewards.append((ra, rb))
    assert any(ra != rb for ra, rb in rewards)
