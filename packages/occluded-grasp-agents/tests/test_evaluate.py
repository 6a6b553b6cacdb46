"""Success-rate intervals of the evaluation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from agent_helpers import wilson_by_inversion

from occluded_grasp_agents.evaluate import Rate, run_episodes, summarize, wilson_interval
from occluded_grasp_env import OccludedGraspEnv


def test_wilson_interval_reaches_the_ends_exactly_at_zero_and_all_successes() -> None:
    assert wilson_interval(100, 100) == (pytest.approx(0.963, abs=1e-3), 1.0)
    assert wilson_interval(0, 100) == (0.0, pytest.approx(0.037, abs=1e-3))
    low, high = wilson_interval(98, 100)
    assert low == pytest.approx(0.930, abs=1e-3) and high == pytest.approx(0.9945, abs=1e-3)


def test_wilson_interval_rejects_impossible_counts() -> None:
    with pytest.raises(ValueError, match="n=0 must be > 0"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match=r"successes=5 must be within \[0, 4\]"):
        wilson_interval(5, 4)


@pytest.mark.parametrize(
    ("successes", "n"), [(0, 20), (1, 20), (9, 20), (19, 20), (20, 20), (95, 100), (100, 100)]
)
def test_wilson_interval_matches_the_inverted_score_test(successes: int, n: int) -> None:
    low, high = wilson_interval(successes, n)
    expected_low, expected_high = wilson_by_inversion(successes, n)
    assert low == pytest.approx(expected_low, abs=1e-9)
    assert high == pytest.approx(expected_high, abs=1e-9)


def test_rate_counts_only_known_flags() -> None:
    rate = Rate.of([True, None, False, True])
    assert rate is not None and (rate.hits, rate.n) == (2, 3) and rate.ci95 == wilson_interval(2, 3)
    assert Rate.of([None, None]) is None


def test_a_blow_up_is_recorded_and_never_a_success(monkeypatch: pytest.MonkeyPatch) -> None:
    simulate = OccludedGraspEnv._simulate

    def blow_up_on_the_second_step(self: OccludedGraspEnv, ticks: int, goal_at: Any = None) -> bool:
        return True if self._steps == 1 else simulate(self, ticks, goal_at)

    monkeypatch.setattr(OccludedGraspEnv, "_simulate", blow_up_on_the_second_step)
    results = run_episodes(lambda obs: np.zeros(6), "OccludedGrasp-None-v1", {}, 2, lift=True)
    assert [r.physics_error for r in results] == [True, True]
    assert not any(r.success or r.lift_success for r in results)
    summary = summarize(results)
    assert summary.physics_errors == 2 and summary.success_rate == 0.0 and summary.lift_rate == 0.0
    assert summary.to_json()["physics_errors"] == 2


def test_episodes_in_the_vector_env_are_the_single_env_episodes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Rounds of three worlds over five episodes (the last round with a spare world), one world
    blowing up on its second step (then idling on a spare seed): the same results, to the bit,
    as one env running the episodes one after the other."""
    from occluded_grasp_agents import load_policy

    blew_up = OccludedGraspEnv._blew_up

    def blow_up_episode_1000001(self: OccludedGraspEnv, before: list[int]) -> bool:
        return True if (self.np_random_seed == 1_000_001 and self._steps == 2) else blew_up(self, before)

    monkeypatch.setattr(OccludedGraspEnv, "_blew_up", blow_up_episode_1000001)
    policy = load_policy("side")
    one = run_episodes(policy.act, policy.env_id, policy.env_kwargs, 5, lift=True)
    batched = run_episodes(policy.act, policy.env_id, policy.env_kwargs, 5, lift=True, num_envs=3)
    assert batched == one
    assert [r.seed for r in one] == list(range(1_000_000, 1_000_005))
    assert [r.physics_error for r in one] == [False, True, False, False, False]
    with pytest.raises(ValueError, match="num_envs=0 must be an int >= 1"):
        run_episodes(policy.act, policy.env_id, policy.env_kwargs, 5, num_envs=0)
