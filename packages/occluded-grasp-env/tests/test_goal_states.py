"""Goal states: the goal grasp already held, made by inverse kinematics and settled by physics."""

from __future__ import annotations

import json
import math
from typing import Any

import gymnasium
import numpy as np
import pytest
from env_helpers import make

from occluded_grasp_env.curriculum import GOAL_CELL, RestartFromVisited, VectorRestartFromVisited, box_tilt
from occluded_grasp_env.goal_states import (
    GOAL_TILTS_DEG,
    SIDE_GOAL_GAPS_M,
    goal_snapshots,
    ground_goal_snapshots,
    leaning_box_pose,
    place_goal_grasp,
    place_side_goal_grasp,
    side_goal_snapshots,
    walked_goal_snapshots,
)


def test_a_leaning_box_touches_the_wall_and_the_floor_at_its_tilt() -> None:
    half = np.array([0.075, 0.1, 0.025])
    pose = leaning_box_pose(math.radians(50), half, wall_x=0.725, floor_z=0.065)
    assert math.degrees(box_tilt(pose)) == pytest.approx(50.0)
    corners = np.array([[sx, 0.0, sz] for sx in (-1, 1) for sz in (-1, 1)]) * half
    world = np.array([pose[:3] + rotate_y(c, math.radians(50)) for c in corners])
    assert world[:, 0].max() == pytest.approx(0.725)  # far top edge on the wall
    assert world[:, 2].min() == pytest.approx(0.065)  # near bottom edge on the floor


def rotate_y(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]])


def test_goal_states_are_successes_and_a_restart_from_one_begins_in_success() -> None:
    env = make("OccludedGrasp-Ground-v1")
    states = ground_goal_snapshots(env.unwrapped, 3)  # type: ignore[arg-type]
    assert len(states) == 3
    tilts = []
    for snapshot, origin in states:
        assert snapshot.occlusion_type == "ground" and origin.shape == (3,)
        _, info = env.reset(seed=7, options={"start_from": snapshot})
        assert info["is_success"] and info["occlusion_penalty"] == 0.0
        assert info["pos_diff_cm"] < 3.0 and info["rot_diff_deg"] < 10.0
        tilts.append(math.degrees(box_tilt(info["object_pose"])))
    # Placed at 45°, 57.5° and 70°, each settles onto the finger a few degrees lower.
    assert tilts == sorted(tilts)
    assert GOAL_TILTS_DEG[0] - 10 < tilts[0] < GOAL_TILTS_DEG[0]
    assert GOAL_TILTS_DEG[1] - 10 < tilts[-1] < GOAL_TILTS_DEG[1]


def test_goal_states_are_the_same_every_time() -> None:
    first = ground_goal_snapshots(make("OccludedGrasp-Ground-v1").unwrapped, 2)  # type: ignore[arg-type]
    again = ground_goal_snapshots(make("OccludedGrasp-Ground-v1").unwrapped, 2)  # type: ignore[arg-type]
    for (a, _), (b, _) in zip(first, again, strict=True):
        assert np.array_equal(a.physics, b.physics)


def test_goal_states_need_ground_episodes() -> None:
    with pytest.raises(ValueError, match=r"need Ground episodes; this env has \['side'\]"):
        ground_goal_snapshots(make("OccludedGrasp-Side-v1").unwrapped, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="count=0 must be >= 1"):
        ground_goal_snapshots(make("OccludedGrasp-Ground-v1").unwrapped, 0)  # type: ignore[arg-type]
    side = make("OccludedGrasp-Side-v1")
    reset = side.reset(seed=0)
    with pytest.raises(ValueError, match="placed on Ground episodes; this one is 'side'"):
        place_goal_grasp(side.unwrapped, reset, 0.8)  # type: ignore[arg-type]


@pytest.mark.parametrize("env_id", ["OccludedGrasp-Side-v1", "OccludedGrasp-None-v1"])
def test_side_goal_states_slide_the_box_off_the_wall_and_hold_the_grasp(env_id: str) -> None:
    env = make(env_id)
    states = goal_snapshots(env.unwrapped, 3)  # type: ignore[arg-type]
    assert len(states) == 3
    gaps = []
    for snapshot, origin in states:
        _, info = env.reset(seed=7, options={"start_from": snapshot})
        assert info["is_success"] and info["occlusion_penalty"] == 0.0
        assert info["pos_diff_cm"] < 3.0 and info["rot_diff_deg"] < 10.0
        assert math.degrees(box_tilt(info["object_pose"])) < 2.0  # still flat on the floor
        gaps.append(float(info["wall_x"] - info["object_pose"][0] - 0.5 * info["object_size"][0]))
        assert origin[0] > info["object_pose"][0]  # the box began nearer the wall
    # Placed 7, 8.5 and 10 cm from the wall; settling moves the box by less than a millimetre.
    np.testing.assert_allclose(gaps, np.linspace(*SIDE_GOAL_GAPS_M, 3), atol=1e-3)


def test_side_goal_states_need_side_or_none_episodes() -> None:
    with pytest.raises(ValueError, match=r"need Side or None episodes; this env has \['ground'\]"):
        side_goal_snapshots(make("OccludedGrasp-Ground-v1").unwrapped, 2)  # type: ignore[arg-type]
    ground = make("OccludedGrasp-Ground-v1")
    reset = ground.reset(seed=0)
    with pytest.raises(ValueError, match="placed on Side or None episodes; this one is 'ground'"):
        place_side_goal_grasp(ground.unwrapped, reset, 0.08)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="count=0 must be >= 1"):
        side_goal_snapshots(make("OccludedGrasp-Side-v1").unwrapped, 0)  # type: ignore[arg-type]


def test_a_box_left_against_the_wall_puts_the_goal_grasp_in_the_wall() -> None:
    env = make("OccludedGrasp-Side-v1")
    scene = env.unwrapped
    reset = env.reset(seed=0)
    place_side_goal_grasp(scene, reset, 0.0)  # type: ignore[arg-type]  # box against the wall
    for _ in range(5):
        info = env.step(np.zeros(6))[4]
    assert not info["is_success"] and info["occlusion_penalty"] < 0.0  # the hand is in the wall


def test_the_side_curriculum_restarts_from_side_goal_states() -> None:
    env = RestartFromVisited(make("OccludedGrasp-Side-v1"), 0.5, goal_states=2, goal_share=1.0, shift_bins=4)
    assert list(env.archive) == [GOAL_CELL] and len(env.archive[GOAL_CELL]) == 2
    restarted = [info for info in (env.reset(seed=s)[1] for s in range(12)) if info["restarted"]]
    assert restarted and all(info["is_success"] for info in restarted)


def test_a_mixed_env_makes_its_goal_states_in_ground_episodes() -> None:
    for make_states in (ground_goal_snapshots, goal_snapshots):
        states = make_states(make("OccludedGrasp-Mixed-v1").unwrapped, 1)  # type: ignore[arg-type]
        assert [s.occlusion_type for s, _ in states] == ["ground"]


def test_the_curriculum_seeds_its_archive_with_goal_states_and_restarts_from_them() -> None:
    env = RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.5, goal_states=2)
    assert list(env.archive) == [GOAL_CELL] and len(env.archive[GOAL_CELL]) == 2
    starts = [env.reset(seed=s)[1] for s in range(20)]
    restarted = [info for info in starts if info["restarted"]]
    assert 3 <= len(restarted) <= 17  # Binomial(20, 0.5): outside this range has p < 0.003
    assert all(info["is_success"] for info in restarted)  # the only cell is the goal's
    assert not any(info["is_success"] for info in starts if not info["restarted"])
    saved = json.loads(json.dumps(env.state_dict()))
    other = RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.5)
    other.load_state_dict(saved)
    assert len(other.archive[GOAL_CELL]) == 2


def test_a_goal_share_draws_the_goal_cell_for_that_fraction_of_restarts() -> None:
    env = RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.9, goal_states=1, goal_share=0.25)
    env.reset(seed=0)
    for _ in range(12):  # push the box about: visited cells beside the goal's
        env.step(np.array([0.6, 0.0, -0.4, 0.0, 0.3, 0.0]))
    assert len(env.archive) > 1
    goal_physics = env.archive[GOAL_CELL][0][0].physics
    restarted = goal_starts = 0
    for seed in range(200):
        _, info = env.reset(seed=100 + seed)
        restarted += bool(info["restarted"])
        goal_starts += np.array_equal(env.unwrapped.snapshot().physics, goal_physics)  # type: ignore[attr-defined]
    assert 160 <= restarted <= 200  # Binomial(200, 0.9)
    assert 0.12 * restarted <= goal_starts <= 0.40 * restarted  # about a quarter of the restarts


def test_walked_goal_states_leave_the_grasp_and_are_the_same_every_time() -> None:
    env = make("OccludedGrasp-Ground-v1")
    scene = env.unwrapped
    goals = ground_goal_snapshots(scene, 2)  # type: ignore[arg-type]
    walked = walked_goal_snapshots(scene, goals, walks=3, max_steps=8)  # type: ignore[arg-type]
    again = walked_goal_snapshots(scene, goals, walks=3, max_steps=8)  # type: ignore[arg-type]
    assert len(walked) == 6
    assert all(np.array_equal(a.physics, b.physics) for (a, _), (b, _) in zip(walked, again, strict=True))
    # Each keeps its goal state's origin, three per goal state in order.
    assert all(np.array_equal(o, goals[i // 3][1]) for i, (_, o) in enumerate(walked))
    goal_errors = [env.reset(options={"start_from": s})[1]["pos_diff_cm"] for s, _ in goals]
    walked_errors = [env.reset(options={"start_from": s})[1]["pos_diff_cm"] for s, _ in walked]
    # Random actions move the hand off the grasp: most walked states start further from it.
    assert sum(w > max(goal_errors) for w in walked_errors) >= 4
    with pytest.raises(ValueError, match="walks=0 and max_steps=8 must be >= 1"):
        walked_goal_snapshots(scene, goals, walks=0, max_steps=8)  # type: ignore[arg-type]


def test_the_goal_cell_holds_the_walked_states_beside_the_goal_states() -> None:
    env = RestartFromVisited(
        make("OccludedGrasp-Ground-v1"), 0.5, goal_states=2, goal_walks=2, goal_walk_steps=5
    )
    assert list(env.archive) == [GOAL_CELL] and len(env.archive[GOAL_CELL]) == 6
    with pytest.raises(ValueError, match=r"goal_walks=2 must be >= 0 and needs goal_states > 0 \(got 0\)"):
        RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.5, goal_walks=2)
    with pytest.raises(ValueError, match="goal_walk_steps=0 must be >= 1"):
        RestartFromVisited(
            make("OccludedGrasp-Ground-v1"), 0.5, goal_states=1, goal_walks=1, goal_walk_steps=0
        )


def test_negative_goal_states_are_refused() -> None:
    with pytest.raises(ValueError, match="goal_states=-1 must be >= 0"):
        RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.5, goal_states=-1)
    with pytest.raises(ValueError, match=r"goal_share=0.5 must be in \(0, 1\] and needs goal_states > 0"):
        RestartFromVisited(make("OccludedGrasp-Ground-v1"), 0.5, goal_share=0.5)


def _vector(num_envs: int, **kwargs: Any) -> Any:
    return gymnasium.make_vec(
        "OccludedGrasp-Ground-v1",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        num_threads=1,
        **kwargs,
    )


def test_the_vector_curriculum_restarts_reset_worlds_from_one_archive() -> None:
    env = VectorRestartFromVisited(_vector(4, autoreset_mode="disabled"), 0.5, goal_states=2, goal_share=1.0)
    assert list(env.archive) == [GOAL_CELL]
    _, info = env.reset(seed=0)
    flags = [info["restarted"].copy()]
    assert np.array_equal(info["is_success"], info["restarted"])  # restarted worlds begin in the grasp
    for _ in range(3):
        _, _, _, _, info = env.step(np.tile([0.6, 0.0, -0.4, 0.0, 0.3, 0.0], (4, 1)))
        assert np.array_equal(info["restarted"], flags[0])  # an episode keeps its flag
    assert len(env.archive) > 1  # the worlds' states (tipped boxes) joined the goal cell
    mask = np.array([True, False, True, False])
    for seed in range(1, 8):  # only the masked worlds draw new starts
        _, info = env.reset(seed=seed, options={"reset_mask": mask})
        assert np.array_equal(info["restarted"][~mask], flags[0][~mask])
        flags.append(info["restarted"].copy())
    drawn = np.array([f[mask] for f in flags[1:]]).ravel()
    assert 0 < drawn.sum() < drawn.size  # Binomial(14, 0.5): both kinds (p of either missing < 1e-4)
    saved = env.state_dict()
    assert saved["cells"][0]["cell"] == list(GOAL_CELL)


def test_the_vector_curriculum_needs_the_callers_resets() -> None:
    with pytest.raises(ValueError, match="needs autoreset_mode=DISABLED, got SAME_STEP"):
        VectorRestartFromVisited(_vector(2), 0.5)


def test_per_world_starts_must_match_the_worlds() -> None:
    env = _vector(2, autoreset_mode="disabled")
    with pytest.raises(
        ValueError, match=r"options\['start_from'\] has 3 entries, expected one per world \(2\)"
    ):
        env.reset(seed=0, options={"start_from": [None, None, None]})
