"""The batched vector env: world i seeded s is a single env seeded s, bit for bit."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from occluded_grasp_env.scripted import move_towards
from occluded_grasp_env.vector import OccludedGraspVectorEnv

FLOAT_INFO = ("pos_diff_cm", "rot_diff_deg", "object_pose")
FLAG_INFO = ("is_success", "physics_error")


def make_vec(env_id: str, num_envs: int, **kwargs: Any) -> OccludedGraspVectorEnv:
    env = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(env, OccludedGraspVectorEnv)
    return env


def pushing_actions(obs: dict[str, np.ndarray], infos: dict[str, Any], step: int) -> np.ndarray:
    """Down behind each world's box, then through it: contact, where chaos shows any difference."""
    worlds = len(obs["observation"])
    if obs["observation"].shape[1] == 9:  # the planar xz controller: forward, down, some pitch
        return np.array([[0.6, -0.5 * np.cos(0.3 * step), 0.3 * np.sin(step + i)] for i in range(worlds)])
    actions = []
    for i in range(worlds):
        box = infos["object_pose"][i][:3]
        offset = (
            (-0.1, 0.0, 0.08) if step % 40 < 10 else (-0.1, 0.0, 0.0) if step % 40 < 16 else (0.08, 0.0, 0.0)
        )
        action = move_towards(obs["observation"][i], box + np.array(offset))
        action[3:] = 0.3 * np.sin(step + i)  # some rotation too
        actions.append(action)
    return np.array(actions)


def assert_same_step(single: tuple[Any, ...], batched: tuple[Any, ...], i: int, ended: bool) -> None:
    s_obs, s_reward, s_term, s_trunc, s_info = single
    b_obs, b_reward, b_term, b_trunc, b_info = batched
    obs = b_info["final_obs"][i] if ended else {k: v[i] for k, v in b_obs.items()}
    info = b_info["final_info"][i] if ended else {k: b_info[k][i] for k in s_info if k in b_info}
    # Exact equality, not a tolerance: the batched torque law, observation and reward do the
    # single env's floating-point operations, and contact amplifies any last-bit difference.
    for key in s_obs:
        np.testing.assert_array_equal(obs[key], s_obs[key], err_msg=f"world {i} {key}")
    assert b_reward[i] == s_reward
    assert (bool(b_term[i]), bool(b_trunc[i])) == (s_term, s_trunc)
    for key in FLOAT_INFO:
        np.testing.assert_array_equal(info[key], s_info[key], err_msg=f"world {i} {key}")
    for key in FLAG_INFO:
        assert bool(info.get(key, False)) == bool(s_info.get(key, False)), f"world {i} {key}"


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("OccludedGrasp-None-v1", {}),
        ("OccludedGrasp-Mixed-v1", {}),
        ("OccludedGrasp-Ground-v1", {"object_size": [(0.13, 0.17), (0.18, 0.24), (0.04, 0.07)]}),
        ("OccludedGrasp-Ground-v0", {}),
        (
            "OccludedGrasp-Side-v1",
            {"randomization": {"object_pos_noise": 0.005, "object_ori_noise": 0.05}, "controller": "xz"},
        ),
    ],
    ids=["none", "mixed-types", "mixed-sizes", "v0-kinematics", "noisy-planar"],
)
def test_each_world_is_a_single_env_with_its_seed_across_an_autoreset(
    env_id: str, kwargs: dict[str, Any]
) -> None:
    seeds = [7, 3, 11]
    vec = make_vec(env_id, len(seeds), num_threads=2, **kwargs)
    singles = [gymnasium.make(env_id, **kwargs) for _ in seeds]
    obs, infos = vec.reset(seed=seeds)
    single_resets = [env.reset(seed=s) for env, s in zip(singles, seeds, strict=True)]
    for i, (s_obs, _) in enumerate(single_resets):
        np.testing.assert_array_equal(obs["observation"][i], s_obs["observation"])
    sizes = {tuple(env._object_size) for env in vec.envs}
    assert len(sizes) >= (2 if "object_size" in kwargs or "Mixed" in env_id else 1)  # several box models
    for step in range(44):  # past the 40-step truncation: the worlds reset themselves
        actions = pushing_actions(obs, infos, step)
        batched = vec.step(actions)
        for i, env in enumerate(singles):
            single = env.step(actions[i])
            ended = single[2] or single[3]
            assert_same_step(single, batched, i, ended)
            if ended:
                s_obs, _ = env.reset()  # unseeded: the world's stream goes on, as the vector env's
                np.testing.assert_array_equal(batched[0]["observation"][i], s_obs["observation"])
        obs, infos = batched[0], batched[4]
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    moved = [np.linalg.norm(infos["object_pose"][i][:2]) for i in range(len(seeds))]
    assert all(np.isfinite(moved))


def test_grasp_and_lift_is_batched_and_matches_each_single_env_with_staggered_episodes() -> None:
    """World 1 starts three steps late, so worlds 0 and 2 lift together and world 1 alone."""
    seeds = [4, 9, 2]
    kwargs = {"lift_at_end": True}
    vec = make_vec("OccludedGrasp-Ground-v1", 3, num_threads=2, autoreset_mode="disabled", **kwargs)
    singles = [gymnasium.make("OccludedGrasp-Ground-v1", **kwargs) for _ in seeds]
    obs, infos = vec.reset(seed=seeds)
    for env, seed in zip(singles, seeds, strict=True):
        env.reset(seed=seed)
    lifted_at: dict[int, list[int]] = {}
    for step in range(46):
        if step == 3:  # world 1 starts again, unseeded: its stream goes on, as the single env's
            obs, infos = vec.reset(options={"reset_mask": np.array([False, True, False])})
            singles[1].reset()
        actions = pushing_actions(obs, infos, step)
        obs, _, terminated, truncated, infos = vec.step(actions)
        ended = terminated | truncated
        for i, env in enumerate(singles):
            _, _, s_term, s_trunc, s_info = env.step(actions[i])
            assert bool(ended[i]) == (s_term or s_trunc)
            if ended[i]:
                lifted_at.setdefault(step, []).append(i)
                assert bool(infos["lift_success"][i]) == bool(s_info["lift_success"])
                single_data = env.unwrapped.data  # type: ignore[attr-defined]
                np.testing.assert_array_equal(vec.envs[i].data.qpos, single_data.qpos, err_msg=f"world {i}")
                np.testing.assert_array_equal(vec.envs[i].data.qvel, single_data.qvel, err_msg=f"world {i}")
        if ended.any():
            obs, infos = vec.reset(options={"reset_mask": ended})
            for i in np.flatnonzero(ended):
                singles[i].reset()
    assert lifted_at == {39: [0, 2], 42: [1]}


def test_one_and_two_threads_give_the_same_worlds() -> None:
    results = []
    for threads in (1, 2):
        vec = make_vec("OccludedGrasp-None-v1", 4, num_threads=threads)
        obs, infos = vec.reset(seed=0)
        for step in range(12):
            obs, _, _, _, infos = vec.step(pushing_actions(obs, infos, step))
        results.append(obs["observation"])
        vec.close()
    np.testing.assert_array_equal(results[0], results[1])


def test_spaces_are_batched_and_the_operational_law_is_supported() -> None:
    vec = make_vec("OccludedGrasp-Side-v1", 2, osc_law="operational")
    assert vec.action_space.shape == (2, 6)
    assert vec.observation_space["observation"].shape == (2, 21)  # type: ignore[index]
    single = gymnasium.make("OccludedGrasp-Side-v1", osc_law="operational")
    vec.reset(seed=[5, 6])
    single.reset(seed=6)
    action = np.full((2, 6), 0.4)
    for _ in range(3):
        obs, *_ = vec.step(action)
        s_obs, *_ = single.step(action[1])
    np.testing.assert_array_equal(obs["observation"][1], s_obs["observation"])


def test_a_nan_action_names_its_world_and_steps_nothing() -> None:
    vec = make_vec("OccludedGrasp-Ground-v1", 3, num_threads=1)
    vec.reset(seed=0)
    actions = np.zeros((3, 6))
    actions[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"actions\[2\] \(world 2\) contains NaN or inf"):
        vec.step(actions)
    assert all(env._steps == 0 for env in vec.envs)
    with pytest.raises(ValueError, match=r"actions have shape \(3, 5\), expected \(3, 6\)"):
        vec.step(np.zeros((3, 5)))


def test_a_blow_up_truncates_that_world_only() -> None:
    vec = make_vec("OccludedGrasp-Ground-v1", 3, num_threads=1)
    single = gymnasium.make("OccludedGrasp-Ground-v1")
    vec.reset(seed=[1, 2, 3])
    single.reset(seed=3)
    vec.envs[1].data.qvel[:] = 1e12  # world 1's physics diverges
    actions = np.full((3, 6), 0.2)
    obs, _, terminations, truncations, infos = vec.step(actions)
    assert truncations.tolist() == [False, True, False] and not terminations.any()
    assert infos["final_info"][1]["physics_error"] and not infos["final_info"][1]["is_success"]
    assert not infos["_final_info"][0] and not infos["_final_info"][2]
    s_obs, *_ = single.step(actions[2])
    np.testing.assert_array_equal(obs["observation"][2], s_obs["observation"])  # world 2 unaffected
    assert vec.envs[1]._steps == 0  # world 1 was reset and goes on


def test_reset_mask_resets_only_those_worlds() -> None:
    vec = make_vec("OccludedGrasp-Ground-v1", 3, num_threads=1)
    vec.reset(seed=0)
    vec.step(np.full((3, 6), 0.5))
    before = [env._steps for env in vec.envs]
    vec.reset(seed=[None, 9, None], options={"reset_mask": np.array([False, True, False])})
    assert [env._steps for env in vec.envs] == [before[0], 0, before[2]]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_envs": 0}, "num_envs=0 must be an int >= 1"),
        ({"num_envs": 2, "num_threads": 0}, "num_threads=0 must be an int >= 1"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, "does not render"),
        ({"num_envs": 2, "friction": 1.0}, "unexpected keyword argument 'friction'"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises((ValueError, TypeError), match=message):
        OccludedGraspVectorEnv(**kwargs)


def test_seeds_must_match_the_worlds() -> None:
    vec = make_vec("OccludedGrasp-Ground-v1", 2)
    with pytest.raises(ValueError, match=r"seed has 3 entries, expected one per world \(2\)"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(RuntimeError, match="reset"):
        make_vec("OccludedGrasp-Ground-v1", 2).step(np.zeros((2, 6)))
