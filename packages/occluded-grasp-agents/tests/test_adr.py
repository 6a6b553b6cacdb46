"""ADR on scripted success sequences: expansion, shrinking, tolerance, checkpoints, configs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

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


@pytest.mark.parametrize("name", ["multigrasp", "physics"])
def test_shipped_configs_load_against_the_env_ranges(name: str) -> None:
    config = load_adr_config(name)
    adr = ADR(config, Randomization())
    assert len(adr.boundaries) == len(config["boundaries"]) >= 2
    if name == "multigrasp":
        assert adr.ranges()["goal"] == (1.5, 1.5)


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
    with pytest.raises(ValueError, match=r"not one of \['none', 'multigrasp', 'physics'\]"):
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
