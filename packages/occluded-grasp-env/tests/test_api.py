"""Gymnasium / Stable-Baselines3 API conformance of every registered id."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from env_helpers import IDS, make
from gymnasium.utils.env_checker import check_env

from occluded_grasp_env import OccludedGraspEnv


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id: str) -> None:
    env = make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_passes_without_warnings(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_info_keys(env_id: str) -> None:
    env = make(env_id)
    obs, info = env.reset(seed=1)
    assert env.action_space.shape == (6,)
    assert obs["observation"].shape == (21,)
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (7,)
    np.testing.assert_allclose(obs["observation"][-7:], obs["achieved_goal"])
    _, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert not terminated and not truncated
    expected = {
        "is_success",
        "pos_diff_cm",
        "rot_diff_deg",
        "occlusion_penalty",
        "pose_reward",
        "object_pose",
        "floor_z",
        "wall_x",
        "wall_penalty",
        "object_size",
        "occlusion_type",
        "physics_error",
    }
    assert set(info) == expected
    assert all(type(v).__module__ == "numpy" for v in info.values()), {k: type(v) for k, v in info.items()}
    assert reward == pytest.approx(info["pose_reward"] + info["occlusion_penalty"])
    assert reward <= 0.0


def test_episode_truncates_after_40_steps_and_never_terminates() -> None:
    env = make()
    env.reset(seed=0)
    for t in range(1, 41):
        _, _, terminated, truncated, _ = env.step(np.zeros(6))
        assert not terminated
        assert truncated == (t == 40)


@pytest.mark.parametrize("env_id", ["OccludedGrasp-Ground-v1", "OccludedGrasp-Mixed-v1"])
def test_same_seed_same_rollout(env_id: str) -> None:
    def rollout(seed: int) -> list[np.ndarray]:
        env = make(env_id, randomization={"object_y": (-0.02, 0.02), "table_friction": (0.2, 0.4)})
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        out = [obs["observation"]]
        for _ in range(5):
            obs, reward, *_ = env.step(env.action_space.sample())
            out += [obs["observation"], np.array([reward])]
        return out

    first, second, other = rollout(3), rollout(3), rollout(4)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], other[0])


def test_reset_with_same_seed_restores_the_same_state() -> None:
    env = make()
    first, _ = env.reset(seed=11)
    env.step(np.ones(6))
    again, _ = env.reset(seed=11)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])


def test_observations_are_copies() -> None:
    env = make()
    obs, _ = env.reset(seed=0)
    obs["observation"][:] = 123.0
    obs2, *_ = env.step(np.zeros(6))
    assert not np.any(obs2["observation"] == 123.0)


def test_pickle_round_trip_continues_identically() -> None:
    env = make(render_mode="rgb_array", width=64, height=48)
    env.reset(seed=5)
    env.step(np.full(6, 0.3))
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(2):
        a, *_ = env.step(np.full(6, -0.2))
        b, *_ = clone.step(np.full(6, -0.2))
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert clone.render().shape == (48, 64, 3)


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
@pytest.mark.parametrize("camera", ["sideview", "frontview", "agentview", "birdview"])
def test_offscreen_render_modes(mode: str, camera: str) -> None:
    env = make(render_mode=mode, camera=camera, width=96, height=64)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape[:2] == (64, 96)
    if mode == "rgb_array":
        assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8
        assert frame.std() > 5.0  # a real picture, not a blank buffer
    else:
        assert np.all(np.isfinite(frame)) and frame.min() > 0.0
    env.close()


def test_rendering_does_not_change_the_simulation() -> None:
    """A rendered episode is the unrendered one: render() draws a copy of the state."""

    def rollout(**kwargs: object) -> tuple[list[float], np.ndarray]:
        env = make("OccludedGrasp-Side-v1", **kwargs)
        env.reset(seed=3)
        rewards = []
        for _ in range(15):
            _, reward, *_ = env.step(np.full(6, 0.6))
            rewards.append(float(reward))
            if kwargs:
                assert env.render().shape == (32, 32, 3)
        qpos = env.unwrapped.data.qpos.copy()
        env.close()
        return rewards, qpos

    plain_rewards, plain_qpos = rollout()
    drawn_rewards, drawn_qpos = rollout(render_mode="rgb_array", width=32, height=32)
    assert drawn_rewards == plain_rewards
    np.testing.assert_array_equal(drawn_qpos, plain_qpos)


def test_render_without_mode_explains() -> None:
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="render_mode"):
        env.unwrapped.render()


def test_async_vector_env_steps() -> None:
    envs = gymnasium.make_vec("OccludedGrasp-Side-v1", num_envs=2, vectorization_mode="async")
    try:
        obs, infos = envs.reset(seed=[0, 1])
        assert obs["observation"].shape == (2, 21)
        obs, rewards, terminated, _, infos = envs.step(envs.action_space.sample())
        assert rewards.shape == (2,) and not terminated.any()
        assert infos["object_pose"].shape == (2, 7)
    finally:
        envs.close()


def test_ids_resolve_without_explicit_import() -> None:
    code = (
        "import gymnasium, sys\n"
        "env = gymnasium.make('occluded_grasp_env:OccludedGrasp-Side-v1')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(type(env.unwrapped).__name__, obs['observation'].shape)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "OccludedGraspEnv (21,)"
    assert "Adroit" not in result.stderr


def test_unwrapped_exposes_mujoco_handles() -> None:
    u = make(physics="reference").unwrapped
    assert isinstance(u, OccludedGraspEnv)
    assert u.n_substeps == 500 and u.model.opt.timestep == 0.001
    assert make().unwrapped.n_substeps == 100
