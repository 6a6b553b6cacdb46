"""Choosing the checkpoint to ship: the validation seeds, the cases, the ranking."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from occluded_grasp_agents import checkpoint_choice
from occluded_grasp_agents.checkpoint_choice import (
    VALIDATION_SEED_BASE,
    CandidateScore,
    choose,
    evaluation_cases,
    score_candidate,
)
from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, EvalSummary
from occluded_grasp_agents.recipes import RECIPE_EVAL_SEED_BASE


def summary(success: float, lift: float | None = 1.0, reward: float = -1.0) -> EvalSummary:
    return EvalSummary(
        episodes=20,
        success_rate=success,
        success_ci95=(0.0, 1.0),
        mean_final_reward=reward,
        lift_rate=lift,
        lift_ci95=None if lift is None else (0.0, 1.0),
    )


def candidate(name: str, **cases: EvalSummary) -> CandidateScore:
    return CandidateScore(checkpoint=name, env_steps=4000, cases=cases)


def test_the_three_seed_sets_are_a_million_apart() -> None:
    bases = sorted((EVAL_SEED_BASE, RECIPE_EVAL_SEED_BASE, VALIDATION_SEED_BASE))
    assert all(b - a >= 1_000_000 for a, b in itertools.pairwise(bases))


def test_the_cases_are_both_physics_then_the_other_tasks() -> None:
    cases = evaluation_cases("OccludedGrasp-Side-v1", {"alpha2": 8.6}, ["OccludedGrasp-None-v1"])
    assert [(c.name, c.env_id) for c in cases] == [
        ("fast", "OccludedGrasp-Side-v1"),
        ("reference", "OccludedGrasp-Side-v1"),
        ("OccludedGrasp-None-v1", "OccludedGrasp-None-v1"),
    ]
    assert cases[0].env_kwargs == {"alpha2": 8.6}
    assert cases[1].env_kwargs == {"alpha2": 8.6, "physics": "reference"}
    assert cases[2].env_kwargs == {"alpha2": 8.6}


@pytest.mark.parametrize("also", [["OccludedGrasp-None-v1"] * 2, ["OccludedGrasp-Side-v1"]])
def test_a_repeated_or_own_env_id_is_refused(also: list[str]) -> None:
    with pytest.raises(ValueError, match="each env id once"):
        evaluation_cases("OccludedGrasp-Side-v1", {}, also)


def test_the_worst_case_decides_not_the_average() -> None:
    lopsided = candidate("a", fast=summary(1.0), reference=summary(0.8))
    even = candidate("b", fast=summary(0.9), reference=summary(0.9))
    assert choose([lopsided, even]) is even


def test_equal_success_goes_to_the_better_lift_then_the_better_reward() -> None:
    weak_lift = candidate("a", fast=summary(1.0, lift=0.8, reward=0.0))
    strong_lift = candidate("b", fast=summary(1.0, lift=0.9, reward=-5.0))
    assert choose([weak_lift, strong_lift]) is strong_lift
    low_reward = candidate("c", fast=summary(1.0, reward=-2.0))
    high_reward = candidate("d", fast=summary(1.0, reward=-1.0))
    assert choose([low_reward, high_reward]) is high_reward


def test_a_case_without_lift_counts_as_no_lift() -> None:
    assert candidate("a", fast=summary(1.0, lift=None)).key() == (1.0, 0.0, -1.0)


def test_equals_go_to_the_first_listed() -> None:
    first = candidate("a", fast=summary(0.95))
    second = candidate("b", fast=summary(0.95))
    assert choose([first, second]) is first
    assert choose([second, first]) is second


def test_nothing_to_choose_from_is_an_error() -> None:
    with pytest.raises(ValueError, match="no candidates"):
        choose([])
    with pytest.raises(ValueError, match="no validation cases"):
        candidate("empty").key()


def test_a_candidate_is_scored_with_lift_on_the_validation_seeds(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[dict[str, Any]] = []
    real = checkpoint_choice.run_episodes

    def recording(*args: Any, **kwargs: Any) -> Any:
        calls.append({"env_id": args[1], "env_kwargs": dict(args[2]), "episodes": args[3], **kwargs})
        return real(*args, **kwargs)

    monkeypatch.setattr(checkpoint_choice, "run_episodes", recording)
    cases = evaluation_cases("OccludedGrasp-Ground-v1", {})
    score = score_candidate(lambda obs: np.zeros(6), "zero", 0, cases, 1)
    assert [c["env_kwargs"] for c in calls] == [{}, {"physics": "reference"}]
    assert all(c["seed_base"] == VALIDATION_SEED_BASE and c["lift"] and c["episodes"] == 1 for c in calls)
    assert set(score.cases) == {"fast", "reference"}
    assert score.to_json()["cases"]["fast"]["success_rate"] == 0.0  # standing still grasps nothing


def test_zero_validation_episodes_are_refused() -> None:
    cases = evaluation_cases("OccludedGrasp-Ground-v1", {})
    with pytest.raises(ValueError, match="validation episodes=0 must be an int >= 1"):
        score_candidate(lambda obs: np.zeros(6), "zero", 0, cases, 0)
