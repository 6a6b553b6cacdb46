"""The operational-space controller: goals, both torque laws, the xz mapping, limits."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import grip_site, make, move_grip_site

from occluded_grasp_env.controllers import (
    POSITION_HIGH,
    POSITION_LOW,
    Gains,
    orientation_error,
    rotation_about_y,
    rotation_from_vector,
)


def test_orientation_error_equals_the_column_cross_sum() -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        goal = rotation_from_vector(rng.normal(size=3))
        cur = rotation_from_vector(rng.normal(size=3))
        expected = 0.5 * sum(np.cross(cur[:, i], goal[:, i]) for i in range(3))
        np.testing.assert_allclose(orientation_error(goal, cur), expected, atol=1e-12)


def test_rotation_from_vector_matches_rotation_about_y() -> None:
    np.testing.assert_allclose(rotation_from_vector(np.array([0, 0.3, 0])), rotation_about_y(0.3), atol=1e-12)
    np.testing.assert_array_equal(rotation_from_vector(np.zeros(3)), np.eye(3))


@pytest.mark.parametrize("law", ["impedance", "operational"])
@pytest.mark.parametrize("physics", ["fast", "reference"])
def test_both_laws_track_a_position_goal(law: str, physics: str) -> None:
    env = make(osc_law=law, physics=physics, joint_noise=0.0)
    env.reset(seed=0)
    target = np.array([0.52, 0.05, 0.2])
    move_grip_site(env, target, 8)
    assert np.linalg.norm(grip_site(env) - target) < 0.01


@pytest.mark.parametrize("law", ["impedance", "operational"])
def test_a_single_step_moves_by_the_step_size(law: str) -> None:
    env = make(osc_law=law, joint_noise=0.0)
    env.reset(seed=0)
    start = grip_site(env)
    env.step(np.array([0, 0, 1.0, 0, 0, 0]))
    moved = grip_site(env) - start
    assert 0.02 < moved[2] <= 0.031  # 0.03 m per unit action, tracked within 0.5 s
    assert np.linalg.norm(moved[:2]) < 0.005


def test_rotation_action_turns_the_hand_about_world_z() -> None:
    env = make(joint_noise=0.0)
    env.reset(seed=0)
    u = env.unwrapped
    before = u.data.site_xmat[u.ids.grip_site].reshape(3, 3).copy()
    for _ in range(3):
        env.step(np.array([0, 0, 0, 0, 0, 1.0]))
    after = u.data.site_xmat[u.ids.grip_site].reshape(3, 3)
    turn = after @ before.T
    angle = np.arctan2(turn[1, 0], turn[0, 0])
    commanded = 3 * 0.2 / np.sqrt(3)  # each goal is relative to the pose reached, so lag adds up
    assert 0.5 * commanded < angle <= commanded + 0.01


def test_goal_is_clipped_to_the_workspace() -> None:
    env = make(joint_noise=0.0)
    env.reset(seed=0)
    for _ in range(12):
        env.step(np.array([0, 0, 1.0, 0, 0, 0]))
    ctrl = env.unwrapped.controller
    assert ctrl.goal_pos[2] == pytest.approx(POSITION_HIGH[2])
    assert np.all(ctrl.goal_pos >= POSITION_LOW) and np.all(ctrl.goal_pos <= POSITION_HIGH)
    assert grip_site(env)[2] == pytest.approx(POSITION_HIGH[2], abs=0.01)


def test_infeasible_goals_are_rejected_and_the_old_goal_kept() -> None:
    import mujoco

    env = make(joint_noise=0.0)
    env.reset(seed=0)
    u = env.unwrapped
    ctrl = u.controller
    held = ctrl.goal_pos.copy()
    u.data.qpos[6] = u.ids.arm_joint_high[6] - 0.05  # inside the 0.1 rad margin
    mujoco.mj_forward(u.model, u.data)
    assert not ctrl.set_action(np.array([0.5, 0, 0, 0, 0, 0]), 0.03, 0.2)
    assert ctrl.rejected_goals == 1
    np.testing.assert_array_equal(ctrl.goal_pos, held)
    u.data.qpos[6] = 0.0
    mujoco.mj_forward(u.model, u.data)
    assert ctrl.set_action(np.array([0.5, 0, 0, 0, 0, 0]), 0.03, 0.2)
    assert not np.array_equal(ctrl.goal_pos, held)


def test_joint_limit_margin_sets_how_close_a_goal_may_come_to_a_limit() -> None:
    import mujoco

    for margin, accepted in ((0.1, False), (0.02, True)):
        env = make(joint_noise=0.0, joint_limit_margin=margin)
        env.reset(seed=0)
        u = env.unwrapped
        u.data.qpos[6] = u.ids.arm_joint_high[6] - 0.05
        mujoco.mj_forward(u.model, u.data)
        action = np.array([0.5, 0, 0, 0, 0, 0])
        assert u.controller.set_action(action, 0.03, 0.2) is accepted


@pytest.mark.parametrize("mode", ["reject", "clamp"])
def test_joint_limit_mode_decides_what_is_left_of_a_command_at_a_limit(mode: str) -> None:
    env = make(joint_noise=0.0, joint_limit_mode=mode)
    env.reset(seed=0)
    u = env.unwrapped
    limit = u.ids.arm_joint_low[6] + u.controller.joint_limit_margin
    roll = np.array([0, 0, 0, 0, 0, 1.0])  # turns joint 7 towards its lower limit
    for _ in range(32):
        env.step(roll)
    assert u.data.qpos[6] == pytest.approx(limit, abs=0.1)
    rejected = u.controller.rejected_goals
    before = grip_site(env).copy()
    env.step(np.array([0.5, 0, 0, 0, 0, 1.0]))  # the roll is infeasible, the push is not
    moved = grip_site(env) - before
    assert u.controller.rejected_goals == rejected + 1
    assert u.data.qpos[6] > limit - 0.02  # never driven past the margin
    if mode == "reject":
        assert np.linalg.norm(moved) < 1e-3  # the whole goal dropped: the arm stands still
    else:
        assert moved[0] > 3e-3  # the push goes through


def test_joint_limit_mode_unknown_is_refused() -> None:
    with pytest.raises(ValueError, match=r"joint_limit_mode='soft'; allowed: \['reject', 'clamp'\]"):
        make(joint_limit_mode="soft")


@pytest.mark.parametrize("margin", [-0.01, 0.6, float("nan")])
def test_joint_limit_margin_out_of_range_is_refused(margin: float) -> None:
    with pytest.raises(ValueError, match="joint_limit_margin"):
        make(joint_limit_margin=margin)


def test_xz_controller_has_3d_actions_and_9d_observations() -> None:
    env = make(controller="xz", joint_noise=0.0)
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (3,)
    assert obs["observation"].shape == (9,)
    hand_x, hand_z, hand_pitch = obs["observation"][:3]
    assert (hand_x, hand_z) == pytest.approx((0.4915, 0.2450), abs=3e-3)
    assert hand_pitch == pytest.approx(0.0, abs=0.05)  # pointing down
    assert obs["observation"][5] == pytest.approx(-np.pi / 2, abs=1e-6)  # flat box
    start_y = grip_site(env)[1]
    for _ in range(4):
        obs, *_ = env.step(np.array([1.0, -0.5, 1.0]))
    assert grip_site(env)[1] == pytest.approx(start_y, abs=2e-3)  # stays in the x-z plane
    assert 0.3 < obs["observation"][2] <= 4 * 0.2 + 0.02  # pitched about +y, with tracking lag


def test_gains_validate_and_derive_critical_damping() -> None:
    gains = Gains()
    assert gains.kd_position == pytest.approx(2 * np.sqrt(300))
    assert gains.kd_orientation == pytest.approx(2 * np.sqrt(30))
    with pytest.raises(ValueError, match="damping_ratio"):
        Gains(damping_ratio=-1.0)


def test_torques_respect_actuator_limits() -> None:
    env = make(kp_position=1e5, kp_orientation=1e4, joint_noise=0.0)
    env.reset(seed=0)
    u = env.unwrapped
    env.step(np.ones(6))
    tau = u.controller.torques()
    assert np.all(np.abs(tau[:5]) <= 80.0) and np.all(np.abs(tau[5:]) <= 12.0)


@pytest.mark.parametrize(("version", "kinematics"), [("v1", "current"), ("v0", "previous_step")])
def test_each_version_registers_its_torque_law_timing(version: str, kinematics: str) -> None:
    assert make(f"OccludedGrasp-Ground-{version}").unwrapped.osc_kinematics == kinematics


def _grip_site_lag(version: str, monkeypatch: pytest.MonkeyPatch) -> tuple[float, float]:
    """The largest distance, over one moving step, between the grip site the torque law read and
    the one the state it acted on has (in the Python loop, whose torques the compiled loop
    reproduces: tests/test_control_loop.py); and the same for the observation after the step."""
    import mujoco

    env = make(f"OccludedGrasp-Ground-{version}", joint_noise=0.0)
    action = np.array([1.0, 0.0, -1.0, 0.0, 0.0, 0.0])  # a fast move: the lag shows
    u = env.unwrapped
    fresh = mujoco.MjData(u.model)
    env.reset(seed=0)
    obs, *_ = env.step(action)
    mujoco.mj_copyData(fresh, u.model, u.data)
    mujoco.mj_forward(u.model, fresh)
    seen = float(np.linalg.norm(obs["observation"][:3] - fresh.xpos[u.ids.hand_body]))

    env.reset(seed=0)
    lags: list[float] = []
    torques = u.controller.torques

    def checked_torques() -> np.ndarray:
        mujoco.mj_copyData(fresh, u.model, u.data)
        mujoco.mj_forward(u.model, fresh)
        lags.append(
            float(np.linalg.norm(u.data.site_xpos[u.ids.grip_site] - fresh.site_xpos[u.ids.grip_site]))
        )
        return torques()

    monkeypatch.setattr(u.controller, "torques", checked_torques)
    u._begin_step(action)
    u._simulate_in_python(u.ticks_per_step, None)
    return max(lags), seen


def test_v1_reads_the_kinematics_of_the_state_it_acts_on(monkeypatch: pytest.MonkeyPatch) -> None:
    torque_lag, observation_lag = _grip_site_lag("v1", monkeypatch)
    assert torque_lag < 1e-12 and observation_lag < 1e-12


def test_v0_keeps_the_one_step_lag_its_policies_were_trained_with(monkeypatch: pytest.MonkeyPatch) -> None:
    torque_lag, observation_lag = _grip_site_lag("v0", monkeypatch)
    assert torque_lag > 1e-5 and observation_lag > 1e-5  # millimetres at this speed, 5 ms behind


def test_osc_kinematics_is_checked() -> None:
    with pytest.raises(ValueError, match=r"osc_kinematics='late'; allowed: \['current', 'previous_step'\]"):
        make(osc_kinematics="late")
