"""The "fast" preset behaves like "reference" in the checks that justify it (docs: Environments)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from env_helpers import make, move_grip_site

from occluded_grasp_env.rotations import planar_pitch


@pytest.mark.parametrize("physics", ["fast", "reference"])
def test_pushed_box_slides_to_the_wall(physics: str) -> None:
    env = make("OccludedGrasp-None-v1", physics=physics, wall_gap=0.1, joint_noise=0.0)
    _, info = env.reset(seed=0)
    x = info["object_pose"][0]
    move_grip_site(env, [x - 0.08, 0.0, 0.08], 8)
    info = move_grip_site(env, [x + 0.1, 0.0, 0.08], 12)
    assert info["object_pose"][0] - x == pytest.approx(0.1, abs=0.005)  # stopped by the wall
    assert abs(math.degrees(planar_pitch(info["object_pose"][3:]))) < 5.0


@pytest.mark.parametrize("physics", ["fast", "reference"])
def test_box_pushed_high_tips_over_against_the_wall(physics: str) -> None:
    env = make(
        "OccludedGrasp-None-v1",
        physics=physics,
        wall_gap=0.05,
        joint_noise=0.0,
        randomization={"table_friction": 1.0},
    )
    _, info = env.reset(seed=0)
    x = info["object_pose"][0]
    move_grip_site(env, [x - 0.07, 0.0, 0.16], 8)
    move_grip_site(env, [x - 0.07, 0.0, 0.12], 3)
    info = move_grip_site(env, [x + 0.12, 0.0, 0.12], 12)
    assert math.degrees(planar_pitch(info["object_pose"][3:])) > 75.0


def test_fast_preset_is_cheaper_than_reference() -> None:
    fast, ref = make().unwrapped, make(physics="reference").unwrapped
    assert fast.n_substeps == 100 and ref.n_substeps == 500
    assert fast.model.opt.noslip_iterations < ref.model.opt.noslip_iterations
    assert fast.control_freq == 100.0 and ref.control_freq == 1000.0
    np.testing.assert_allclose(ref.model.opt.density, 1.2)
