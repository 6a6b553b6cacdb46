"""occluded-grasp-sweep: seeds, per-seed results, a tiny two-seed sweep, and its resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from occluded_grasp_agents.cli import sweep_main
from occluded_grasp_agents.sweep import (
    check_train_args,
    iqm_with_interval,
    parse_seeds,
    requested,
    seed_result,
    train_command,
)

TINY = [
    "--env-id", "OccludedGrasp-Side-v1", "--warmup-steps", "40", "--hidden-sizes", "16", "16",
    "--batch-size", "32", "--buffer-size", "500", "--eval-interval", "40", "--eval-episodes", "1",
    "--no-progress", "--threads", "1",
]  # fmt: skip


def test_seeds_parse_ranges_and_lists() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3, 0-1,3,9") == [3, 0, 1, 9]
    for bad in ("a", "4-1", "-1", ""):
        with pytest.raises(ValueError, match="expected non-negative seeds"):
            parse_seeds(bad)


def test_the_sweep_owns_seed_out_and_resume() -> None:
    with pytest.raises(ValueError, match=r"\['--seed', '--out=x'\]: the sweep sets"):
        check_train_args(["--total-steps", "80", "--seed", "3", "--out=x"])


def test_unknown_train_options_are_refused_before_any_run(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\['--bogus', '3'\]: not occluded-grasp-train options"):
        requested(["--total-steps", "80", "--bogus", "3"])
    assert requested(["--total-steps=90", "--no-progress"]).total_steps == 90


def test_seed_result_reads_the_first_evaluation_at_90_and_what_followed() -> None:
    rows = [
        {"env_steps": 4000 * i, "wall_seconds": 60.0 * i, "success_rate": rate}
        for i, rate in enumerate([0.0, 0.5, 0.95, 0.85, 1.0, 0.9], 1)
    ]
    result = seed_result(7, rows)
    assert (result.steps_to_90, result.minutes_to_90) == (12000, 3.0)
    assert (result.min_after_90, result.final_success, result.evaluations) == (0.85, 0.9, 6)
    never = seed_result(1, rows[:2])
    assert never.steps_to_90 is None and never.minutes_to_90 is None and never.min_after_90 is None
    assert seed_result(2, rows[:3]).min_after_90 is None  # reached at the last evaluation


def test_iqm_is_the_mean_of_the_middle_half_with_a_repeatable_interval() -> None:
    iqm, (low, high) = iqm_with_interval([10.0, 20.0, 30.0, 40.0, 1000.0, 20.0, 30.0, 30.0])
    assert iqm == pytest.approx(27.5)  # the middle four of eight: 20, 30, 30, 30 (with 20 and 30)
    assert low <= iqm <= high
    before = np.random.get_state()[1].copy()  # noqa: NPY002 (the global generator rliable draws from)
    for _ in range(5):  # rliable resamples from numpy's global generator: seeded per call
        assert iqm_with_interval([10.0, 20.0, 30.0, 40.0, 1000.0, 20.0, 30.0, 30.0])[1] == (low, high)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002 (left as it was)


def test_a_two_seed_sweep_summarises_and_resumes_without_repeating_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    assert (
        sweep_main(
            ["--out", str(out), "--seeds", "0-1", "--parallel", "2", "--", "--total-steps", "80", *TINY]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_id"] == "OccludedGrasp-Side-v1" and summary["total_steps"] == 80
    assert "--seed {seed}" in summary["command"] and summary["command"].startswith("occluded-grasp-train ")
    assert [s["seed"] for s in summary["seeds"]] == [0, 1]
    assert all(s["evaluations"] == 2 for s in summary["seeds"])  # at 40 and 80 steps
    assert summary["runs"] == 2 and 0 <= summary["reached_90"] <= 2 and summary["complete"] is True
    assert {"cpu", "cores"} <= set(summary["machine"])
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    logs = {seed: (out / f"seed-{seed}" / "train.log").read_text() for seed in (0, 1)}
    capsys.readouterr()

    # The same command again: both runs are finished, nothing reruns.
    assert sweep_main(["--out", str(out), "--seeds", "0-1", "--", "--total-steps", "80", *TINY]) == 0
    assert capsys.readouterr().out.count("finished before, skipped") == 2
    assert {seed: (out / f"seed-{seed}" / "train.log").read_text() for seed in (0, 1)} == logs

    # A longer budget (as after a killed sweep, a run whose checkpoint is behind): resumed, not restarted.
    assert "--resume" in train_command(out, 0, ["--total-steps", "120", *TINY])
    assert "--keep-eval-policies" not in train_command(out, 0, ["--total-steps", "120", *TINY])
    kept = train_command(out, 0, ["--total-steps", "120", "--keep-eval-policies", *TINY])
    assert kept[kept.index("--resume") :][2:] == [
        "--total-steps=120",
        "--checkpoint-minutes=5.0",
        "--no-progress",
        "--keep-eval-policies",
    ]  # a run-time option: a resume passes it on
    assert sweep_main(["--out", str(out), "--seeds", "0", "--", "--total-steps", "120", *TINY]) == 0
    state = json.loads((out / "seed-0" / "state" / "trainer.json").read_text())
    assert state["progress"]["env_steps"] == 120
    history = json.loads((out / "seed-0" / "history.json").read_text())
    assert [row["env_steps"] for row in history] == [40, 80, 120]  # continued, not started again
    assert json.loads((out / "summary.json").read_text())["total_steps"] == 120

    # Report only, for a budget not reached yet: nothing trains, the summary says it is partial.
    logs = {seed: (out / f"seed-{seed}" / "train.log").read_text() for seed in (0, 1)}
    args = ["--out", str(out), "--seeds", "0-1", "--report-only", "--", "--total-steps", "400", *TINY]
    assert sweep_main(args) == 0
    partial = json.loads((out / "summary.json").read_text())
    assert partial["complete"] is False and partial["total_steps"] == 400
    assert [s["last_eval_steps"] for s in partial["seeds"]] == [120, 80]
    assert {seed: (out / f"seed-{seed}" / "train.log").read_text() for seed in (0, 1)} == logs


def test_a_failing_run_fails_the_sweep_and_names_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = sweep_main(
        ["--out", str(tmp_path), "--seeds", "0", "--", "--total-steps", "80", "--batch-size", "0"]
    )
    assert code == 1
    assert "seeds [0] failed" in capsys.readouterr().err
    assert "batch_size=0 must be > 0" in (tmp_path / "seed-0" / "train.log").read_text()
