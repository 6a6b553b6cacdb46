"""ADR on scripted success sequences: expansion, shrinking, tolerance, checkpoints, configs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest

from occluded_grasp_agents.adr import ADR, Rounds, Trial, load_adr_config
from occluded_grasp_env import Randomization, default_randomization


def _config(**overrides: Any) -> dict[str, Any]:
    return {
        "probability": 1.0,
        "buffer_length": 5,
        "trial_episodes": 10,
        "upper_threshold": 0.8,
        "lower_threshold": 0.3,
        "boundaries": [
            {"param": "max_rotation", "side": "low", "target": 0.1, "step": -0.05},
            {"param": "wall_gap", "side": "high", "target": 0.02, "step": 0.01},
        ],
        **overrides,
    }


def test_expands_after_a_full_buffer_of_passes_and_finishes_within_tolerance() -> None:
    adr = ADR(_config(), Randomization())
    rotation = Trial(boundary=0, episodes=10)
    events = [adr.record(rotation, 0.9) for _ in range(5)]
    assert events == [None, None, None, None, "expand"]
    assert adr.values()["max_rotation_low"] == pytest.approx(0.15)
    assert [adr.record(rotation, 1.0) for _ in range(5)][-1] == "expand"
    assert adr.values()["max_rotation_low"] == 0.1  # 0.2 - 0.05 - 0.05 snaps to the target (Q12)
    assert [adr.record(rotation, 1.0) for _ in range(5)][-1] == "finished"
    assert adr.boundaries[0].finished
    assert adr.ranges()["max_rotation"] == (0.1, 0.2)


def test_one_failure_blocks_expansion_and_low_means_shrink_but_never_past_the_start() -> None:
    adr = ADR(_config(), Randomization())
    gap = Trial(boundary=1, episodes=10)
    for score in (1.0, 1.0, 1.0, 1.0, 0.7):
        event = adr.record(gap, score)
    assert event is None and adr.values()["wall_gap_high"] == 0.0
    for _ in range(5):
        event = adr.record(gap, 0.9)
    assert event == "expand" and adr.values()["wall_gap_high"] == pytest.approx(0.01)
    for _ in range(5):
        event = adr.record(gap, 0.1)
    assert event == "shrink" and adr.values()["wall_gap_high"] == pytest.approx(0.0)
    for _ in range(5):
        event = adr.record(gap, 0.0)
    assert event is None and adr.values()["wall_gap_high"] == 0.0  # already at its start
    assert adr.expansions == 1 and adr.shrinks == 1


def test_trials_collapse_the_range_to_the_boundary() -> None:
    adr = ADR(_config(), Randomization())
    trial = adr.propose()
    assert trial is not None and trial.episodes == 10
    ranges = adr.ranges(trial)
    param = adr.boundaries[trial.boundary].param
    assert ranges[param][0] == ranges[param][1] == adr.boundaries[trial.boundary].value
    assert ADR(_config(probability=1e-9), Randomization()).propose() is None


def test_state_round_trips_through_json() -> None:
    adr = ADR(_config(), Randomization(), seed=3)
    for _ in range(5):
        adr.record(Trial(0, 10), 1.0)
    adr.record(Trial(1, 10), 0.5)
    state = json.loads(json.dumps(adr.state_dict()))
    other = ADR(_config(), Randomization(), seed=99)
    other.load_state_dict(state)
    assert other.values() == adr.values() and other.expansions == 1
    assert [list(b.scores) for b in other.boundaries] == [list(b.scores) for b in adr.boundaries]
    assert other.propose() == adr.propose()  # same RNG stream


#: Each shipped config and the task whose Table I ranges it starts from.
SHIPPED_TASKS = {
    "multigrasp": "ground",
    "physics": "ground",
    "robust-ground": "ground",
    "robust-side": "side",
}


@pytest.mark.parametrize(("name", "task"), sorted(SHIPPED_TASKS.items()))
def test_shipped_configs_load_against_the_env_ranges(name: str, task: str) -> None:
    config = load_adr_config(name)
    adr = ADR(config, default_randomization(task))  # type: ignore[arg-type]
    assert len(adr.boundaries) == len(config["boundaries"]) >= 2
    if name == "multigrasp":
        assert adr.ranges()["goal"] == (1.5, 1.5)


def _expanded_to_targets(adr: ADR) -> int:
    """Score every boundary's trials at 1.0 until all are finished; returns the expansions."""
    for _ in range(1000):
        open_ = [i for i, b in enumerate(adr.boundaries) if not b.finished]
        if not open_:
            return adr.expansions
        for i in open_:
            adr.record(Trial(boundary=i, episodes=adr.trial_episodes), 1.0)
    raise AssertionError("boundaries did not finish")


@pytest.mark.parametrize("name", ["robust-ground", "robust-side"])
def test_robust_configs_reach_the_wide_ranges_step_by_step(name: str) -> None:
    task = SHIPPED_TASKS[name]
    adr = ADR(load_adr_config(name), default_randomization(task))  # type: ignore[arg-type]
    assert adr.ranges()["object_size_z"] == ((0.05, 0.05) if task == "ground" else (0.06, 0.06))
    expansions = _expanded_to_targets(adr)
    ranges = adr.ranges()
    assert ranges["object_size_z"] == pytest.approx((0.04, 0.075))
    assert ranges["object_pos_noise"] == pytest.approx((0.0, 0.005))
    assert ranges["object_ori_noise"] == pytest.approx((0.0, 0.05))
    if task == "ground":
        assert ranges["object_size_y"] == pytest.approx((0.15, 0.30))
        assert ranges["object_size_x"] == pytest.approx((0.14, 0.16))
    else:
        assert ranges["object_size_x"] == pytest.approx((0.04, 0.075))
        assert "object_size_y" not in ranges  # the Side box keeps its length
    # one expansion per step; the last step of a boundary is clipped at its target
    assert expansions > len(adr.boundaries)


@pytest.mark.parametrize("name", ["robust-ground", "robust-side"])
def test_the_env_sets_up_every_corner_of_a_robust_config(name: str) -> None:
    """Each box-size boundary's target as the whole range (what a trial runs): the box rests on
    the floor against the wall, and the observation is finite."""
    task = SHIPPED_TASKS[name]
    adr = ADR(load_adr_config(name), default_randomization(task))  # type: ignore[arg-type]
    env = gymnasium.make(f"OccludedGrasp-{task.capitalize()}-v1")
    try:
        for index, boundary in enumerate(adr.boundaries):
            if not boundary.param.startswith("object_size"):
                continue
            env.unwrapped.randomization.set_range(boundary.param, boundary.target, boundary.target)
            obs, info = env.reset(seed=index)
            axis = "xyz".index(boundary.param[-1])
            assert info["object_size"][axis] == pytest.approx(boundary.target)
            assert all(np.isfinite(part).all() for part in obs.values())
            size, pose = info["object_size"], info["object_pose"]
            assert pose[2] == pytest.approx(info["floor_z"] + size[2] / 2, abs=2e-3)  # on the floor
            assert pose[0] == pytest.approx(info["wall_x"] - size[0] / 2, abs=2e-3)  # against the wall
            env.unwrapped.randomization.set_range(boundary.param, boundary.start, boundary.start)
    finally:
        env.close()


def test_a_config_for_another_box_is_refused_naming_the_boundary() -> None:
    # the Ground box's length range (0.14-0.16 m) would move the Side box's 0.06 m end inwards
    with pytest.raises(
        ValueError, match=r"object_size_x_low: target 0.14 lies inside the env's low end 0.06"
    ):
        ADR(load_adr_config("physics"), default_randomization("side"))


def test_the_multigrasp_config_never_moves_a_boundary_back() -> None:
    adr = ADR(load_adr_config("multigrasp"), Randomization())
    high = Trial(boundary=1, episodes=10)
    assert [adr.record(high, 1.0) for _ in range(5)][-1] == "expand"
    # a new grasp fails at first: the original's rule keeps it in the range to be learnt
    assert [adr.record(high, 0.0) for _ in range(5)] == [None] * 5
    assert adr.ranges()["goal"] == (1.5, 1.625) and adr.shrinks == 0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"probability": 0.0}, "probability"),
        ({"lower_threshold": 0.9}, "lower_threshold <= upper_threshold"),
        (
            {"boundaries": [{"param": "gravity", "side": "low", "target": 0, "step": -1}]},
            "unknown param 'gravity'",
        ),
        ({"boundaries": [{"param": "wall_gap", "side": "high", "target": 0.02, "step": -0.01}]}, "outwards"),
    ],
)
def test_bad_config_files_are_rejected(tmp_path: Path, change: dict[str, Any], match: str) -> None:
    path = tmp_path / "adr.json"
    path.write_text(json.dumps(_config(**change)))
    with pytest.raises(ValueError, match=match):
        load_adr_config(str(path))


def test_unknown_adr_name_lists_the_choices() -> None:
    with pytest.raises(
        ValueError, match=r"not one of \['none', 'multigrasp', 'physics', 'robust-ground', 'robust-side'\]"
    ):
        load_adr_config("harder")


def test_rounds_last_trial_episodes_whether_trials_or_not() -> None:
    adr = ADR(load_adr_config("multigrasp"), default_randomization("ground"), seed=0)
    assert adr.trial_episodes == 10
    recorded: list[float] = []
    record = adr.record
    adr.record = lambda trial, score: recorded.append(score) or record(trial, score)  # type: ignore[method-assign]
    rounds = Rounds(adr)
    is_trial = []
    for _ in range(400):  # one episode per batch, as in training with one env
        trial = rounds.current()
        is_trial.append(trial is not None)
        rounds.count(trial, [0.0])
    by_round = np.array(is_trial).reshape(40, 10)
    assert np.all(by_round == by_round[:, :1]), "a round is a trial or plain for all its 10 episodes"
    assert 0.3 <= by_round[:, 0].mean() <= 0.7  # about `probability` (0.5) of the episodes, not 10/11
    assert recorded == [0.0] * int(by_round[:, 0].sum())  # one score per trial round


def test_a_round_counts_several_episodes_at_once_and_scores_their_mean() -> None:
    config = {**load_adr_config("multigrasp"), "probability": 1.0, "trial_episodes": 4}
    adr = ADR(config, default_randomization("ground"), seed=0)
    rounds = Rounds(adr)
    trial = rounds.current()
    assert trial is not None and trial.episodes == 4
    assert rounds.count(trial, [1.0, 0.0]) is None  # two of four done
    assert rounds.state is not None and rounds.state["left"] == 2
    assert rounds.count(trial, [1.0, 1.0]) == 0.75
    assert rounds.state is None  # the next call starts a new round
