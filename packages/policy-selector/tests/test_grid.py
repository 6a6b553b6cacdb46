"""The selectors over a grid of boxes: each rule's episodes are its chosen candidate's, the
best of the candidates bounds every rule, give-ups are counted, and the command line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from occluded_grasp_agents.grid import Grid
from policy_selector import FixedSelector, SelectorPolicy
from policy_selector.calibration import PRETRAINED_SOURCES, shipped_calibration
from policy_selector.cli import main
from policy_selector.grid import (
    BEST_OF_CANDIDATES,
    evaluate_selectors_on_grid,
    format_grid_table,
    plot_selector_grid,
)
from policy_selector.loading import load_candidates

#: The training box's height, and one 2.5 cm taller: outside the shipped Ground envelope.
HEIGHTS = "object_size_z=0.05,0.075"
SHORT = {"horizon": 6}


@pytest.fixture(scope="module")
def result() -> dict[str, Any]:
    policies = load_candidates(PRETRAINED_SOURCES, calibration=shipped_calibration())
    return evaluate_selectors_on_grid(
        policies, ["size", "qvalue"], "ground", Grid.parse([HEIGHTS]), 2, env_kwargs=SHORT
    )


def test_fixed_selector_always_names_its_policy() -> None:
    policy = SelectorPolicy({"ground": object(), "side": object()}, FixedSelector("side"))  # type: ignore[dict-item]
    assert policy.selector.decide({}, {}, policy.policies).name == "side"
    with pytest.raises(ValueError, match="'top' is not among \\['ground', 'side'\\]"):
        FixedSelector("top").decide({}, {}, policy.policies)


def _by_seed(summary: dict[str, Any]) -> dict[int, dict[str, Any]]:
    return {e["seed"]: e for e in summary["episode_records"]}


def test_each_rules_episode_is_its_chosen_candidates_episode(result: dict[str, Any]) -> None:
    compared = 0
    for row in result["cells"]:
        alone = {name: _by_seed(summary) for name, summary in row["candidates"].items()}
        for summary in row["selectors"].values():
            for episode in summary["episode_records"]:
                if episode["chosen"] is not None:
                    same = alone[episode["chosen"]][episode["seed"]]
                    assert {**episode, "reason": ""} == {**same, "reason": ""}
                    compared += 1
    assert compared >= 4


def test_the_size_rule_gives_up_outside_the_measured_envelope(result: dict[str, Any]) -> None:
    by_height = {row["cell"]["object_size_z"]: row for row in result["cells"]}
    assert by_height[0.05]["selectors"]["size"]["chosen"] == {"ground": 2}
    assert by_height[0.075]["selectors"]["size"]["chosen"] == {"gave up": 2}
    assert by_height[0.075]["selectors"]["size"]["success_rate"] == 0.0
    assert sum(by_height[0.075]["selectors"]["qvalue"]["chosen"].values()) == 2  # never gives up
    give_up = by_height[0.075]["selectors"]["size"]["episode_records"][0]["reason"]
    assert "0.075" in give_up, give_up


def test_the_best_of_the_candidates_bounds_every_rule(result: dict[str, Any]) -> None:
    for row in result["cells"]:
        best = row["best_of_candidates"]["success_rate"]
        assert best >= max(s["success_rate"] for s in row["candidates"].values())
        assert all(s["success_rate"] <= best for s in row["selectors"].values())
    assert result["axes"] == ["object_size_z"] and result["candidates"] == ["ground", "side"]
    table = format_grid_table(result)
    assert "best of both" in table.splitlines()[0] and "(2 gave up)" in table


def test_the_plot_has_a_panel_per_rule_and_the_best(result: dict[str, Any], tmp_path: Path) -> None:
    png = tmp_path / "grid.png"
    plot_selector_grid(result, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert BEST_OF_CANDIDATES == "best of the candidates"


def test_unknown_selectors_fail_before_any_episode() -> None:
    with pytest.raises(ValueError, match="selector='best'; allowed"):
        evaluate_selectors_on_grid({}, ["best"], "ground", Grid.parse([HEIGHTS]), 1)
    with pytest.raises(ValueError, match="selectors is empty"):
        evaluate_selectors_on_grid({}, [], "ground", Grid.parse([HEIGHTS]), 1)


def test_command_line_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "grid.json"
    argv = ["grid", "--scenario", "side", "--grid", "object_size_x=0.06", "--selector", "oracle"]
    argv += ["--episodes", "1", "--env-kwargs", json.dumps(SHORT), "--json", str(out)]
    assert main(argv) == 0
    written = json.loads(out.read_text())
    assert written["scenario"] == "side" and written["selectors"] == ["oracle"]
    assert written["cells"][0]["selectors"]["oracle"]["chosen"] == {"side": 1}
    assert "side alone" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--grid", "object_size_z"], "expected NAME=V1,V2"),
        (["--grid", "object_size_z=0.05", "--num-envs", "0"], "--num-envs 0: must be >= 1"),
        (["--grid", "object_size_z=0.05", "--env-kwargs", "[1]"], "--env-kwargs must be a JSON object"),
    ],
)
def test_command_line_errors(extra: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["grid", "--scenario", "ground", *extra])
    assert message in capsys.readouterr().err
