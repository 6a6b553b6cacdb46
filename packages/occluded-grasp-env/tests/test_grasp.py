"""Grasp and lift: the fingers really close and hold the box."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import make, move_grip_site


def _reach_top_grasp(env) -> None:  # type: ignore[no-untyped-def]
    _, info = env.reset(seed=0)
    box = info["object_pose"][:3]
    move_grip_site(env, [box[0], 0.0, 0.17], 6)
    move_grip_site(env, [box[0], 0.0, box[2] + 0.01], 6)


@pytest.mark.parametrize("physics", ["fast", "reference"])
def test_top_grasp_lifts_a_free_box(physics: str) -> None:
    env = make("OccludedGrasp-None-v1", physics=physics, joint_noise=0.0)
    _reach_top_grasp(env)
    u = env.unwrapped
    z0 = u.data.xpos[u.ids.object_body, 2]
    assert u.grasp_and_lift()
    assert u.data.xpos[u.ids.object_body, 2] - z0 >= 0.11
    fingers = u.data.qpos[u.ids.finger_qpos]
    assert fingers[0] == pytest.approx(0.03, abs=0.004)  # stopped by the 6 cm box, not closed
    assert fingers[1] == pytest.approx(-0.03, abs=0.004)


def test_lift_fails_without_the_box_between_the_fingers() -> None:
    env = make("OccludedGrasp-None-v1", joint_noise=0.0)
    env.reset(seed=0)
    assert not env.unwrapped.grasp_and_lift()
    u = env.unwrapped
    assert np.all(np.abs(u.data.qpos[u.ids.finger_qpos]) < 0.002)  # closed on nothing


def test_lift_at_end_reports_lift_success_on_the_last_step() -> None:
    env = make("OccludedGrasp-None-v1", joint_noise=0.0, lift_at_end=True, horizon=12)
    _, info = env.reset(seed=0)
    box = info["object_pose"][:3]
    info = move_grip_site(env, [box[0], 0.0, 0.17], 6)
    assert not info["lift_success"]
    info = move_grip_site(env, [box[0], 0.0, box[2] + 0.01], 6)
    assert info["lift_success"]


def test_a_short_horizon_lifts_once_and_reports_it_from_then_on(monkeypatch: pytest.MonkeyPatch) -> None:
    env = make("OccludedGrasp-None-v1", joint_noise=0.0, lift_at_end=True, horizon=12)
    _, info = env.reset(seed=0)
    u = env.unwrapped
    lifts = []
    lift = u._grasp_and_lift
    monkeypatch.setattr(u, "_grasp_and_lift", lambda: lifts.append(1) or lift())
    box = info["object_pose"][:3]
    move_grip_site(env, [box[0], 0.0, 0.17], 6)
    info = move_grip_site(env, [box[0], 0.0, box[2] + 0.01], 6)  # step 12: the lift
    assert info["lift_success"] and len(lifts) == 1
    info = move_grip_site(env, [box[0], 0.0, 0.3], 3)  # later steps of the 40 the time limit allows
    assert info["lift_success"] and len(lifts) == 1


def test_the_controller_needs_a_scene() -> None:
    from occluded_grasp_env import Gains, OperationalSpaceController

    controller = OperationalSpaceController("osc6d", "impedance", Gains())
    with pytest.raises(RuntimeError, match=r"bind\(model, data, ids\) must come first"):
        controller.torques()
