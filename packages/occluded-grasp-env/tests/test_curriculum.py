"""Episode snapshots and the start-state curriculum built on them."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
import pytest
from env_helpers import make

from occluded_grasp_env.curriculum import START_CELL, RestartFromVisited
from occluded_grasp_env.scripted import move_towards
from occluded_grasp_env.snapshots import EpisodeSnapshot


def push_box(env: gymnasium.Env[Any, Any], obs: dict[str, Any], info: dict[str, Any], steps: int = 20) -> Any:
    """Come down behind the box and push it 8 cm along +x (the None task leaves a gap to the wall)."""
    start = np.array(info["object_pose"][:3])
    for k in range(steps):
        offset = (-0.06, 0.0, 0.06) if k < 8 else (-0.06, 0.0, 0.0) if k < 14 else (0.05, 0.0, 0.0)
        obs, _, _, _, info = env.step(move_towards(obs["observation"], start + np.array(offset)))
    return obs, info


def rollout(env: gymnasium.Env[Any, Any], actions: np.ndarray) -> list[Any]:
    return [env.step(a) for a in actions]


def test_an_episode_restarted_from_a_snapshot_continues_it_exactly() -> None:
    env = make("OccludedGrasp-None-v1")
    obs, info = env.reset(seed=3)
    obs, info = push_box(env, obs, info, steps=16)  # mid-push: box moving, arm in contact
    snapshot = env.unwrapped.snapshot()  # type: ignore[attr-defined]
    actions = np.random.default_rng(0).uniform(-1, 1, (6, 6))
    original = rollout(env, actions)
    obs, info = env.reset(seed=99, options={"start_from": snapshot})
    assert np.array_equal(info["object_pose"], snapshot_pose(snapshot, env))
    for (o1, r1, *_, i1), (o2, r2, *_, i2) in zip(original, rollout(env, actions), strict=True):
        np.testing.assert_allclose(o2["observation"], o1["observation"], rtol=0, atol=1e-12)
        assert r2 == pytest.approx(r1, abs=1e-12)
        assert i2["is_success"] == i1["is_success"]


def snapshot_pose(snapshot: EpisodeSnapshot, env: gymnasium.Env[Any, Any]) -> np.ndarray:
    u = env.unwrapped
    return np.concatenate((u.data.xpos[u.ids.object_body], u.data.xquat[u.ids.object_body]))  # type: ignore[attr-defined]


def test_a_snapshot_survives_json_and_keeps_the_episode_parameters() -> None:
    env = make("OccludedGrasp-Ground-v1", randomization={"table_friction": (0.2, 0.5)})
    env.reset(seed=1)
    rollout(env, np.full((3, 6), 0.3))
    snapshot = env.unwrapped.snapshot()  # type: ignore[attr-defined]
    copy = EpisodeSnapshot.from_json(json.loads(json.dumps(snapshot.to_json())))
    assert copy.values == snapshot.values
    assert np.array_equal(copy.physics, snapshot.physics)
    actions = np.full((4, 6), -0.2)
    env.reset(seed=5, options={"start_from": snapshot})
    first = rollout(env, actions)
    env.reset(seed=6, options={"start_from": copy})
    friction = env.unwrapped.model.geom_friction[env.unwrapped.ids.bin_geoms, 0]  # type: ignore[attr-defined]
    assert np.all(friction == snapshot.values["table_friction"])
    for (o1, *_), (o2, *_) in zip(first, rollout(env, actions), strict=True):
        assert np.array_equal(o1["observation"], o2["observation"])


def test_a_bad_start_is_refused_by_name() -> None:
    ground, none = make("OccludedGrasp-Ground-v1"), make("OccludedGrasp-None-v1")
    none.reset(seed=0)
    with pytest.raises(ValueError, match="must be an EpisodeSnapshot"):
        ground.reset(options={"start_from": {"physics": []}})
    with pytest.raises(ValueError, match=r"occlusion_type='none'; allowed here: \['ground'\]"):
        ground.reset(options={"start_from": none.unwrapped.snapshot()})  # type: ignore[attr-defined]
    with pytest.raises(RuntimeError, match="reset"):
        make("OccludedGrasp-Ground-v1").unwrapped.snapshot()  # type: ignore[attr-defined]


def test_the_archive_holds_the_cells_an_episode_reached_but_not_the_start() -> None:
    env = RestartFromVisited(make("OccludedGrasp-None-v1"), 0.5, shift_bins=6)
    obs, info = env.reset(seed=0)
    assert not info["restarted"] and env.archive == {}
    push_box(env, obs, info)
    shifts = sorted(shift for tilt, shift in env.archive if tilt == 0)
    assert START_CELL not in env.archive
    assert shifts[0] == 1 and shifts[-1] >= 3  # 2 cm bins over an 8 cm push
    assert sum(env.visits.values()) == sum(len(v) for v in env.archive.values())  # under per_cell


def test_restarts_start_from_archived_states_at_about_the_asked_rate() -> None:
    env = RestartFromVisited(make("OccludedGrasp-None-v1"), 0.5, shift_bins=6)
    obs, info = env.reset(seed=0)
    origin = np.array(info["object_pose"][:3])
    push_box(env, obs, info)
    archived = {tuple(s.physics) for entries in env.archive.values() for s, _ in entries}
    restarted = 0
    for seed in range(40):
        _, info = env.reset(seed=100 + seed)
        if info["restarted"]:
            restarted += 1
            physics = env.unwrapped.snapshot().physics  # type: ignore[attr-defined]
            assert tuple(physics) in archived
            assert env.cell(info["object_pose"], origin) != START_CELL
    assert 10 <= restarted <= 30  # Binomial(40, 0.5): outside this range has p < 0.002
    env.enabled = False
    assert not any(env.reset(seed=200 + s)[1]["restarted"] for s in range(10))


def test_the_restart_choice_is_fixed_by_the_reset_seed_and_the_saved_state() -> None:
    env = RestartFromVisited(make("OccludedGrasp-None-v1"), 0.5, shift_bins=6)
    obs, info = env.reset(seed=0)
    push_box(env, obs, info)
    saved = json.loads(json.dumps(env.state_dict()))

    def starts(wrapper: RestartFromVisited) -> list[Any]:
        out = []
        for seed in range(8):
            _, info = wrapper.reset(seed=10 + seed)
            out.append(tuple(info["object_pose"]) if info["restarted"] else None)
            wrapper.reset()  # an unseeded reset continues the wrapper's stream
        return out

    first = starts(env)
    other = RestartFromVisited(make("OccludedGrasp-None-v1"), 0.5, shift_bins=6)
    other.load_state_dict(saved)
    assert starts(other) == first
    assert any(s is not None for s in first) and any(s is None for s in first)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"restart_prob": 1.0}, r"restart_prob=1.0 must be in \[0, 1\)"),
        ({"restart_prob": -0.1}, r"restart_prob=-0.1 must be in \[0, 1\)"),
        ({"per_cell": 0}, "per_cell=0 must be >= 1"),
        ({"tilt_bin_deg": 0.0}, "tilt_bin_deg=0.0"),
    ],
)
def test_bad_curriculum_settings_are_refused(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RestartFromVisited(make("OccludedGrasp-Ground-v1"), **kwargs)


def test_the_curriculum_needs_an_occluded_grasp_env() -> None:
    with pytest.raises(ValueError, match="needs an occluded-grasp env, got"):
        RestartFromVisited(gymnasium.make("CartPole-v1"))


def test_cells_are_tilt_bins_by_default_and_flipped_boxes_are_left_out() -> None:
    env = RestartFromVisited(make("OccludedGrasp-Ground-v1"))
    origin = np.zeros(3)

    def pose(tilt_deg: float, shift: float = 0.0) -> np.ndarray:
        half = np.radians(tilt_deg) / 2
        return np.array([shift, 0.0, 0.1, np.cos(half), 0.0, np.sin(half), 0.0])

    assert env.cell(pose(5.0, shift=0.15), origin) == START_CELL  # shift ignored
    assert env.cell(pose(45.0), origin) == (4, 0)
    assert env.cell(pose(90.0 - 1e-6), origin) == (8, 0)
    assert env.cell(pose(120.0), origin) is None
    shifted = RestartFromVisited(make("OccludedGrasp-Ground-v1"), shift_bins=3, max_tilt_deg=180.0)
    assert shifted.cell(pose(5.0, shift=0.03), origin) == (0, 1)
    assert shifted.cell(pose(5.0, shift=0.5), origin) == (0, 2)  # the last bin is open-ended
    assert shifted.cell(pose(125.0), origin) == (12, 0)
