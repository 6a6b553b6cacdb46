"""The shipped pretrained policies: they load, their manifests agree with the published
evaluation, and recorded episodes (successes and failures) replay as recorded."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from agent_helpers import wilson_by_inversion

from occluded_grasp_agents import load_policy, pretrained_names
from occluded_grasp_agents.cli import explicit_fields, train_parser
from occluded_grasp_agents.envelope import SIZE_AXES, GraspEnvelope
from occluded_grasp_agents.evaluate import run_episodes
from occluded_grasp_agents.grid import trained_ranges
from occluded_grasp_agents.machine import cpu_model
from occluded_grasp_agents.recipes import recipe_config

SHIPPED = ("ground", "side")
DOCS_RESULTS = Path(__file__).resolve().parents[3] / "docs" / "results"


def _cases(name: str) -> list[tuple[str, dict[str, Any]]]:
    return list(load_policy(name).manifest["evaluation"].items())


def test_the_ground_and_side_policies_are_shipped() -> None:
    assert set(SHIPPED) <= set(pretrained_names())


def test_both_policies_run_in_one_env_layout() -> None:
    """The selector runs either policy in the same env: same controller, observation and physics."""
    ground, side = load_policy("ground"), load_policy("side")
    assert ground.env_id == "OccludedGrasp-Ground-v1" and side.env_id == "OccludedGrasp-Side-v1"
    # Both recipes train in the same env settings (the clamp, the rotation weight).
    assert ground.env_kwargs == side.env_kwargs == recipe_config(ground.env_id).env_kwargs
    assert recipe_config(side.env_id).env_kwargs == ground.env_kwargs


@pytest.mark.parametrize("name", SHIPPED)
def test_manifest_rates_follow_from_the_recorded_failures(name: str) -> None:
    for case, evaluation in _cases(name):
        n = evaluation["episodes"]
        assert n == 100, case
        for rate, failed in (("success", "failed_seeds"), ("lift", "lift_failed_seeds")):
            seeds = evaluation[failed]
            assert len(set(seeds)) == len(seeds)
            assert all(evaluation["first_seed"] <= s < evaluation["first_seed"] + n for s in seeds)
            hits = n - len(seeds)
            assert evaluation[f"{rate}_rate"] == hits / n, (case, rate)
            low, high = wilson_by_inversion(hits, n)
            assert evaluation[f"{rate}_ci95"] == [pytest.approx(low, abs=1e-9), pytest.approx(high, abs=1e-9)]


@pytest.mark.parametrize("name", SHIPPED)
def test_the_grasp_envelope_is_the_published_size_grid(name: str) -> None:
    """The size selector's limits are the grid on the Results page, not numbers of their own."""
    policy = load_policy(name)
    grid = json.loads((DOCS_RESULTS / "grid" / f"{name}-size.json").read_text())
    trained = trained_ranges(policy.env_id, policy.env_kwargs)
    assert policy.envelope == GraspEnvelope.from_grid(grid, trained)
    assert policy.envelope.judge([trained[a][0] for a in SIZE_AXES]).inside  # its own training box


@pytest.mark.parametrize("name", SHIPPED)
def test_manifest_matches_the_published_evaluation(name: str) -> None:
    """``docs/results/<name>/evaluation.json`` is what the Results page cites."""
    manifest = load_policy(name).manifest
    published = json.loads((DOCS_RESULTS / name / "evaluation.json").read_text())
    for key in ("evaluation", "training", "machine"):
        assert manifest[key] == published[key], key


@pytest.mark.parametrize("name", SHIPPED)
def test_recorded_command_matches_the_checkpoint_settings(name: str) -> None:
    """Every flag of the recorded command is the checkpoint's setting (a run may be stopped early)."""
    manifest = load_policy(name).manifest
    command = manifest["training"]["command"].split()
    assert command[0] == "occluded-grasp-train"
    config = manifest["train_config"]
    given = explicit_fields(command[1:])
    args = train_parser().parse_args(command[1:])
    for field in given:
        if field == "total_steps":
            assert manifest["training"]["checkpoint_env_steps"] <= getattr(args, field)
            assert manifest["training"]["checkpoint_env_steps"] <= config[field]
            continue
        assert getattr(args, field) == config[field], field
    assert manifest["machine"]["cores"] >= 1


def _replay_seeds(evaluation: dict[str, Any]) -> list[int]:
    """The first two seeds and every recorded failure (of the policy phase or the lift)."""
    first = evaluation["first_seed"]
    return sorted({first, first + 1, *evaluation["failed_seeds"], *evaluation["lift_failed_seeds"]})


def _replayable(name: str) -> list[tuple[str, str, int]]:
    return [(name, case, seed) for case, evaluation in _cases(name) for seed in _replay_seeds(evaluation)]


@pytest.mark.parametrize(("name", "case", "seed"), [c for n in SHIPPED for c in _replayable(n)])
def test_recorded_episodes_replay_as_recorded(name: str, case: str, seed: int) -> None:
    policy = load_policy(name)
    evaluation = policy.manifest["evaluation"][case]
    if (
        evaluation["env_kwargs"].get("physics") == "reference"
        and policy.manifest["machine"]["cpu"] != cpu_model()
    ):
        # Measured: the reference physics' floats differ between the AMD and Intel machines, and
        # one of the Side policy's 100 reference episodes (seed 1000026) flips; fast physics does not.
        pytest.skip(f"recorded on {policy.manifest['machine']['cpu']}, this is {cpu_model()}")
    (result,) = run_episodes(
        policy.act, evaluation["env_id"], evaluation["env_kwargs"], 1, lift=True, seed_base=seed
    )
    assert result.success == (seed not in evaluation["failed_seeds"]), result
    assert result.lift_success == (seed not in evaluation["lift_failed_seeds"]), result
    assert not result.physics_error
