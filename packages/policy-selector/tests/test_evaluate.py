"""Scenario evaluation: selection accuracy, intervals, the table, and the command line."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from occluded_grasp_agents.checkpoint import save_policy_checkpoint
from occluded_grasp_agents.models import NetworkSpec, make_actor, make_critic
from policy_selector import OracleSelector, QValueSelector, SelectorPolicy, SizeSelector
from policy_selector.cli import main
from policy_selector.evaluate import (
    SelectorEpisode,
    format_table,
    mean_interval,
    run_scenario,
    shared_env_kwargs,
    summarize_scenario,
)
from policy_selector.loading import from_pretrained

SHORT = {"horizon": 2}


class StillPolicy:
    """Zero actions and a constant value; trained (by its env_kwargs) on the short episode."""

    def __init__(self, value: float, env_kwargs: Mapping[str, Any] = SHORT) -> None:
        self.value, self.env_kwargs = value, dict(env_kwargs)

    def reset(self, info: Mapping[str, Any]) -> None:
        pass

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return np.zeros(6)

    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        return self.value


def _policy(selector: Any) -> SelectorPolicy:
    return SelectorPolicy({"ground": StillPolicy(-5.0), "side": StillPolicy(-1.0)}, selector)


def test_oracle_and_size_selectors_choose_right_on_mixed_scenarios() -> None:
    for selector in (OracleSelector(), SizeSelector(limits="gripper")):
        results = run_scenario(_policy(selector), "mixed", 6)
        kinds = {r.occlusion for r in results}
        assert len(kinds) >= 2, kinds  # the mixed env really mixes over these seeds
        summary = summarize_scenario("mixed", results)
        assert summary.selection_accuracy == 1.0 and summary.gave_up == 0
        assert summary.success_rate == 0.0  # standing still never grasps


def test_selection_accuracy_counts_wrong_choices() -> None:
    # The constant-Q selector always takes "side": right on side/none, wrong on ground.
    results = run_scenario(_policy(QValueSelector()), "mixed", 6)
    assert {r.chosen for r in results} == {"side"}
    wrong = [r for r in results if r.chosen != r.expected]
    assert wrong, "these seeds must draw a ground box, which the constant-Q rule gets wrong"
    assert all(r.occlusion == "ground" and r.expected == "ground" for r in wrong)
    summary = summarize_scenario("mixed", results)
    assert summary.selection_accuracy == pytest.approx(1 - len(wrong) / 6)
    assert summary.selection_accuracy < 1.0
    low, high = summary.selection_ci95
    assert low <= summary.selection_accuracy <= high


def test_a_blow_up_is_recorded_and_never_a_success(monkeypatch: pytest.MonkeyPatch) -> None:
    from occluded_grasp_env import OccludedGraspEnv

    simulate = OccludedGraspEnv._simulate

    def blow_up_on_the_second_step(self: OccludedGraspEnv, ticks: int, goal_at: Any = None) -> bool:
        return True if self._steps == 1 else simulate(self, ticks, goal_at)

    monkeypatch.setattr(OccludedGraspEnv, "_simulate", blow_up_on_the_second_step)
    results = run_scenario(_policy(OracleSelector()), "none", 2, lift=True)
    assert all(r.physics_error and not r.success and r.lift_success is False for r in results)
    summary = summarize_scenario("none", results)
    assert summary.physics_errors == 2 and summary.success_rate == 0.0


def test_episodes_are_deterministic_and_seeded() -> None:
    first = run_scenario(_policy(SizeSelector(limits="gripper")), "ground", 2, seed_base=7)
    again = run_scenario(_policy(SizeSelector(limits="gripper")), "ground", 2, seed_base=7)
    assert [r.seed for r in first] == [7, 8]
    assert first == again


@pytest.mark.parametrize("selector", ["size", "qvalue"])
def test_the_vector_env_plays_the_same_episodes(selector: str) -> None:
    """The shipped pair (real networks, the calibrated Q-value rule): five mixed episodes in
    rounds of three, one world idle in the last round, equal to one-by-one play to the bit."""
    policy = from_pretrained(selector)
    one = run_scenario(policy, "mixed", 5, lift=True)
    batched = run_scenario(policy, "mixed", 5, lift=True, num_envs=3)
    assert batched == one
    assert len({r.occlusion for r in one}) >= 2
    with pytest.raises(ValueError, match="num_envs=0 must be an int >= 1"):
        run_scenario(policy, "mixed", 5, num_envs=0)
    with pytest.raises(ValueError, match="video needs num_envs=1"):
        run_scenario(policy, "mixed", 5, num_envs=2, video=Path("x.mp4"))


def test_mismatched_env_arguments_are_refused() -> None:
    policy = SelectorPolicy(
        {"ground": StillPolicy(0.0, {"controller": "xz"}), "side": StillPolicy(0.0, {})},
        SizeSelector(limits="gripper"),
    )
    with pytest.raises(ValueError, match="different env arguments"):
        shared_env_kwargs(policy)
    # Reward weights do not change what a policy does: they neither block a pair nor reach the env.
    reward_only = SelectorPolicy(
        {
            "ground": StillPolicy(0.0, {"joint_limit_mode": "clamp", "alpha2": 8.6, "miss_penalty": 1.0}),
            "side": StillPolicy(0.0, {"joint_limit_mode": "clamp"}),
        },
        SizeSelector(limits="gripper"),
    )
    assert shared_env_kwargs(reward_only) == {"joint_limit_mode": "clamp"}
    clamp_or_not = SelectorPolicy(
        {"ground": StillPolicy(0.0, {"joint_limit_mode": "clamp"}), "side": StillPolicy(0.0, {})},
        SizeSelector(limits="gripper"),
    )
    with pytest.raises(ValueError, match=r"\{'joint_limit_mode': 'clamp'\} vs \{\}"):
        shared_env_kwargs(clamp_or_not)
    with pytest.raises(ValueError, match="allowed"):
        run_scenario(_policy(SizeSelector(limits="gripper")), "table", 1)


def test_summary_intervals_and_table() -> None:
    episodes = [
        SelectorEpisode(i, "ground", "ground", "ground", "r", i < 3, i < 2, -1.0 - i) for i in range(4)
    ]
    summary = summarize_scenario("ground", episodes)
    assert summary.success_rate == 0.75 and summary.lift_rate == 0.5
    assert summary.mean_final_reward == pytest.approx(-2.5)
    low, high = summary.final_reward_ci95
    assert low < -2.5 < high
    assert mean_interval(np.array([2.0])) == (2.0, 2.0)
    table = format_table("size", [summary])
    assert "selector: size" in table and "75.0%" in table and "50.0%" in table and "-2.50" in table


def _write_checkpoint(folder: Path, env_id: str, seed: int) -> None:
    torch.manual_seed(seed)
    spec = NetworkSpec(observation_dim=21, goal_dim=7, action_dim=6, hidden_sizes=(8,))
    critics = [make_critic(spec) for _ in range(2)]
    params = {f"q{i}.{k}": v.detach() for i, c in enumerate(critics) for k, v in c.state_dict().items()}
    save_policy_checkpoint(
        folder,
        actor=make_actor(spec),
        critic_params=params,
        spec=spec,
        env_id=env_id,
        env_kwargs=SHORT,
        env_steps=0,
        last_eval=None,
    )


def test_command_line_writes_table_json_and_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write_checkpoint(tmp_path / "g", "OccludedGrasp-Ground-v1", 0)
    _write_checkpoint(tmp_path / "s", "OccludedGrasp-Side-v1", 1)
    argv = ["evaluate", "--ground", str(tmp_path / "g"), "--side", str(tmp_path / "s")]
    argv += ["--scenario", "ground", "none", "--episodes", "2", "--selector", "oracle"]
    argv += ["--json", str(tmp_path / "out.json"), "--video", str(tmp_path / "videos")]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "selector: oracle" in printed and "ground" in printed and "none" in printed
    payload = json.loads((tmp_path / "out.json").read_text())
    assert [s["scenario"] for s in payload["summaries"]] == ["ground", "none"]
    assert all(s["selection_accuracy"] == 1.0 for s in payload["summaries"])
    assert len(payload["episodes"]["none"]) == 2
    assert (tmp_path / "videos" / "ground.mp4").stat().st_size > 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--episodes", "0"], "--episodes 0: must be >= 1"),
        (["evaluate", "--scenario", "table"], "invalid choice: 'table'"),
        (["evaluate", "--ground", "/no/such/run"], "neither a checkpoint folder nor a pretrained"),
        (["evaluate", "--num-envs", "0"], "--num-envs 0: must be >= 1"),
        (["evaluate", "--num-envs", "2", "--video", "v"], "--num-envs > 1 cannot record --video"),
    ],
)
def test_command_line_errors(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as raised:
        main(argv)
    assert raised.value.code == 2
    assert message in capsys.readouterr().err
