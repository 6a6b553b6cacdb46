"""The compiled control loop against the readable one (``OperationalSpaceController.torques`` in
the Python loop): the same torques and physics up to rounding, for both kinematics timings."""

from __future__ import annotations

from typing import Any

import gymnasium
import mujoco
import numpy as np
import pytest

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env.control_loop import run_impedance_ticks


def _moving_env(version: str) -> Any:
    """A Ground env two pushing steps into an episode, with the goal of a third set."""
    env = gymnasium.make(f"OccludedGrasp-Ground-{version}").unwrapped
    env.reset(seed=3)
    for action in ([1.0, 0.0, -1.0, 0.0, 0.0, 0.0], [0.5, 0.2, -1.0, 0.1, 0.0, 0.0]):
        env.step(np.array(action))
    env._begin_step(np.array([1.0, 0.0, -0.5, 0.0, 0.3, 0.0]))
    return env


def _copy(env: Any) -> mujoco.MjData:
    """The whole MjData: the ``-v0`` law reads derived fields a state vector does not hold."""
    saved = mujoco.MjData(env.model)
    mujoco.mj_copyData(saved, env.model, env.data)
    return saved


def _compiled(env: Any, ticks: int) -> np.ndarray:
    torques = np.empty((ticks, 7))
    goals = np.tile(env.controller.goal_pos, (ticks, 1))
    current = env.osc_kinematics == "current"
    run_impedance_ticks(
        env.model, env.data, env.ids, env.controller, goals, env.control_substeps, current, torques
    )
    return torques


def _python(env: Any, ticks: int, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    torques: list[np.ndarray] = []
    law = env.controller.torques

    def logged() -> np.ndarray:
        torques.append(law().copy())
        return torques[-1]

    monkeypatch.setattr(env.controller, "torques", logged)
    env._simulate_in_python(ticks, None)
    monkeypatch.undo()
    return np.array(torques)


@pytest.mark.parametrize("version", ["v1", "v0"])
def test_the_compiled_loop_is_the_python_loop_up_to_rounding(
    version: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    env = _moving_env(version)
    ticks = env.ticks_per_step
    start = _copy(env)
    compiled = _compiled(env, ticks)
    compiled_qpos, compiled_qvel = env.data.qpos.copy(), env.data.qvel.copy()
    mujoco.mj_copyData(env.data, env.model, start)
    reference = _python(env, ticks, monkeypatch)
    # The first update reads the same state: only the order of the sums differs.
    np.testing.assert_allclose(compiled[0], reference[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-9)
    np.testing.assert_allclose(compiled_qpos, env.data.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled_qvel, env.data.qvel, rtol=0, atol=1e-9)
    assert np.abs(reference).max() > 1.0  # torques that move the arm, not a resting case


@pytest.mark.parametrize("version", ["v1", "v0"])
def test_one_call_equals_one_call_per_tick_bit_for_bit(version: str) -> None:
    env = _moving_env(version)
    start = _copy(env)
    whole = _compiled(env, 6)
    after_whole = _copy(env)
    mujoco.mj_copyData(env.data, env.model, start)
    one_by_one = np.concatenate([_compiled(env, 1) for _ in range(6)])
    np.testing.assert_array_equal(whole, one_by_one)
    np.testing.assert_array_equal(env.data.qpos, after_whole.qpos)
    np.testing.assert_array_equal(env.data.site_xpos, after_whole.site_xpos)


def test_the_torques_respect_the_actuator_ranges() -> None:
    env = _moving_env("v1")
    env.controller.goal_pos = env.controller.goal_pos + np.array([3.0, 0.0, -3.0])  # far: saturates
    torques = _compiled(env, env.ticks_per_step)
    assert np.all(torques >= env.ids.arm_ctrl_low) and np.all(torques <= env.ids.arm_ctrl_high)
    assert np.any(torques == env.ids.arm_ctrl_high) or np.any(torques == env.ids.arm_ctrl_low)


def test_a_goal_schedule_leaves_its_last_goal_held() -> None:
    env = _moving_env("v1")
    start = env.controller.goal_pos.copy()
    env._simulate(4, lambda tick: start + np.array([0.0, 0.0, 0.01 * (tick + 1)]))
    np.testing.assert_array_equal(env.controller.goal_pos, start + np.array([0.0, 0.0, 0.04]))


def test_a_torque_log_of_the_wrong_length_is_refused() -> None:
    env = _moving_env("v1")
    goals = np.tile(env.controller.goal_pos, (5, 1))
    with pytest.raises(ValueError, match="torque_log has 3 rows, expected 5"):
        run_impedance_ticks(env.model, env.data, env.ids, env.controller, goals, 2, True, np.empty((3, 7)))
