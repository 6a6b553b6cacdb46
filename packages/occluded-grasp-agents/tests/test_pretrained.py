"""The shipped pretrained policies: they load, record their evaluation, and reproduce it."""

from __future__ import annotations

import pytest

from occluded_grasp_agents import load_policy, pretrained_names
from occluded_grasp_agents.evaluate import run_episodes

SHIPPED = ("ground", "side")


def test_the_ground_and_side_policies_are_shipped() -> None:
    assert set(SHIPPED) <= set(pretrained_names())


def test_both_policies_run_in_one_env_layout() -> None:
    """The selector runs either policy in the same env: same controller, observation and physics."""
    ground, side = load_policy("ground"), load_policy("side")
    assert ground.env_kwargs == side.env_kwargs == {}
    assert ground.env_id == "OccludedGrasp-Ground-v0" and side.env_id == "OccludedGrasp-Side-v0"


def test_the_side_policy_was_evaluated_on_the_unoccluded_task_too() -> None:
    evaluation = load_policy("side").manifest["evaluation"]
    assert evaluation["OccludedGrasp-None-v0"]["env_id"] == "OccludedGrasp-None-v0"


@pytest.mark.parametrize("name", SHIPPED)
def test_manifest_records_the_evaluation_and_how_to_reproduce_it(name: str) -> None:
    manifest = load_policy(name).manifest
    evaluation = manifest["evaluation"]
    assert {"fast", "reference"} <= set(evaluation)
    for case in evaluation.values():
        assert case["episodes"] == 100
        assert 0.0 <= case["success_rate"] <= 1.0
        low, high = case["success_ci95"]
        assert low <= case["success_rate"] <= high
        assert len(case["failed_seeds"]) == round(100 * (1 - case["success_rate"]))
    assert evaluation["reference"]["env_kwargs"]["physics"] == "reference"
    training = manifest["training"]
    assert training["command"].startswith("occluded-grasp-train ")
    assert training["checkpoint_env_steps"] == manifest["env_steps"]
    assert manifest["machine"]["cores"] >= 1


@pytest.mark.parametrize("name", SHIPPED)
def test_first_evaluation_episodes_reproduce_the_recorded_outcome(name: str) -> None:
    policy = load_policy(name)
    fast = policy.manifest["evaluation"]["fast"]
    results = run_episodes(policy.act, policy.env_id, policy.env_kwargs, 2, seed_base=fast["first_seed"])
    for result in results:
        assert result.success == (result.seed not in fast["failed_seeds"]), result
