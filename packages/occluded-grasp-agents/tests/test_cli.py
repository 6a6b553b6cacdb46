"""The command lines: --help, bad arguments, and a full train → eval → plot round."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.cli import eval_main, plot_main, train_main

TINY_ARGS = [
    "--total-steps",
    "80",
    "--warmup-steps",
    "40",
    "--hidden-sizes",
    "16",
    "16",
    "--batch-size",
    "32",
    "--buffer-size",
    "500",
    "--eval-interval",
    "0",
    "--eval-episodes",
    "1",
    "--no-progress",
    "--threads",
    "1",
]


@pytest.mark.parametrize("script", ["occluded-grasp-train", "occluded-grasp-eval", "occluded-grasp-plot"])
def test_console_scripts_start(script: str) -> None:
    """One real subprocess per installed command; everything else calls the entry functions."""
    exe = Path(sys.executable).with_name(script)
    result = subprocess.run([str(exe), "--help"], capture_output=True, text=True, check=True)
    assert result.stdout.startswith(f"usage: {script}")


TRAIN_FLAGS = (
    "--env-id",
    "--env-kwargs",
    "--total-steps",
    "--updates-per-step",
    "--batch-size",
    "--hidden-sizes",
    "--adr",
    "--num-envs",
    "--seed",
    "--out",
    "--resume",
    "--eval-interval",
    "--eval-episodes",
    "--clamp-target-q",
    "--no-vmap-critics",
    "--her-ratio",
    "--target-entropy-per-dim",
    "--warm-start",
)


@pytest.mark.parametrize(
    ("main", "flags"),
    [
        (train_main, TRAIN_FLAGS),
        (eval_main, ("--goals", "--grid", "--png", "--compare", "--lift")),
        (plot_main, ("--out",)),
    ],
)
def test_help_lists_the_options(
    main: Any, flags: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: ")
    for flag in flags:
        assert flag in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--out", "X", "--adr", "harder"],
            "not one of ['none', 'multigrasp', 'physics', 'robust-ground', 'robust-side']",
        ),
        (["--out", "X", "--batch-size", "0"], "batch_size=0 must be > 0"),
        (["--out", "X", "--target-entropy-per-dim", "1"], "must be finite and < ln 2 = 0.6931"),
        (["--out", "X", "--loss-function", "huber"], "allowed: ['l2', 'l1', 'smooth_l1']"),
        (["--out", "X", "--adr-trials", "greedy"], "allowed: ['stochastic', 'deterministic']"),
        (["--out", "X", "--env-kwargs", "[1]"], "must be a JSON object"),
        (["--out", "X", "--env-kwargs", '{"physics": "slow"}'], "allowed: ['reference', 'fast']"),
        (["--total-steps", "10"], "--out DIR is required"),
        (["--resume", "nowhere"], "no config.json there"),
        (["--out", "X", "--warm-start", "nowhere"], "--warm-start nowhere: no training state there"),
    ],
)
def test_train_rejects_bad_arguments(
    argv: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        train_main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_eval_and_plot_reject_bad_arguments(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        eval_main([str(tmp_path / "missing")])
    assert "neither a checkpoint folder nor a pretrained policy" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        plot_main([str(tmp_path), "--out", str(tmp_path / "x.png")])
    assert "no CSV logs" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        plot_main([str(tmp_path), "--out", str(tmp_path / "x.jpg")])
    assert "must end in .png" in capsys.readouterr().err


def test_train_resume_eval_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    assert train_main(["--out", str(run), *TINY_ARGS]) == 0
    with pytest.raises(SystemExit):
        train_main(["--out", str(run), *TINY_ARGS])
    assert "already holds a run" in capsys.readouterr().err
    assert train_main(["--resume", str(run), "--total-steps=120"]) == 0  # either spelling counts
    assert json.loads((run / "policy" / "manifest.json").read_text())["env_steps"] == 120
    assert json.loads((run / "config.json").read_text())["total_steps"] == 80  # as started
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        train_main(["--resume", str(run), "--total-steps", "160", "--batch-size=64", "--seed", "3"])
    assert exit_info.value.code == 2
    assert "['--batch-size', '--seed'] cannot change in a resumed run" in capsys.readouterr().err

    report, video = tmp_path / "eval.json", tmp_path / "eval.gif"
    assert (
        eval_main(
            [str(run / "policy"), "--episodes", "2", "--lift", "--json", str(report), "--video", str(video)]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "success" in out and "95% CI" in out and "lift success" in out
    data = json.loads(report.read_text())
    assert data["summary"]["episodes"] == 2 and len(data["episodes"]) == 2
    assert data["episodes"][0]["lift_success"] in (True, False)
    assert video.stat().st_size > 1000

    png = tmp_path / "curves.png"
    assert plot_main([str(run), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_labels_env_steps_in_thousands() -> None:
    from occluded_grasp_agents.plot import _thousands

    assert [_thousands(v, 0) for v in (0, 500, 4000, 120000, 1500)] == ["0", "500", "4k", "120k", "1.5k"]


def test_goal_sweep_evaluates_each_goal(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep.json"
    command = ["ground", "--goals", "1.5", "3.0", "--episodes", "1"]
    assert eval_main([*command, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert [row["u"] for row in result["goals"]] == [1.5, 3.0]
    assert [row["episodes"] for row in result["goals"]] == [1, 1]
    # seed 1000000 succeeds at the trained grasp (1.96 cm); u = 3, the corner to the back face, is untrained
    assert [row["success_rate"] for row in result["goals"]] == [1.0, 0.0]
    png = tmp_path / "sweep.png"
    compared = ["ground", "--goals", "1.5", "--episodes", "1", "--png", str(png), "--compare", str(out)]
    assert eval_main([*compared, "--labels", "again", "first"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()


def test_grid_evaluates_each_cell_and_marks_the_trained_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, png = tmp_path / "grid.json", tmp_path / "grid.png"
    command = ["ground", "--grid", "object_size_z=0.05,0.07", "--episodes", "1", "--lift"]
    assert eval_main([*command, "--json", str(out), "--png", str(png), "--num-envs", "2"]) == 0
    result = json.loads(out.read_text())
    assert result["axes"] == ["object_size_z"]
    assert result["trained_ranges"] == {"object_size_z": [0.05, 0.05]}  # the shipped box's 5 cm
    cells = result["cells"]
    assert [row["cell"] for row in cells] == [{"object_size_z": 0.05}, {"object_size_z": 0.07}]
    assert [row["inside_trained"] for row in cells] == [True, False]
    assert cells[1]["outside"]["object_size_z"] == pytest.approx(0.02)
    # seed 1000000 succeeds on the trained box (see the goal sweep above) and lifts it
    assert (cells[0]["success_rate"], cells[0]["lift_rate"]) == (1.0, 1.0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "object_size_z 0.07: success" in capsys.readouterr().out


def test_grid_records_the_grasp_envelope_in_the_checkpoint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "ground"
    shutil.copytree(resources.files("occluded_grasp_agents") / "pretrained" / "ground", folder)  # type: ignore[arg-type]
    command = [str(folder), "--grid", "object_size_z=0.05,0.07", "--episodes", "1", "--record-envelope"]
    assert eval_main(command) == 0
    assert "recorded the grasp envelope" in capsys.readouterr().out
    envelope = load_policy(folder).envelope  # the weights' hashes still check out
    assert envelope is not None
    assert envelope.axes == ("object_size_z",)
    assert envelope.fixed == {"object_size_x": 0.15, "object_size_y": 0.2}
    assert envelope.cells[(0.05,)] == (1.0, 1)  # seed 1000000 succeeds on the trained box
    assert envelope.judge((0.15, 0.2, 0.05)).inside
    assert not envelope.judge((0.15, 0.25, 0.05)).inside  # a length it was never measured at
    with pytest.raises(SystemExit):
        eval_main([str(folder), "--grid", "table_friction=0.1", "--episodes", "1", "--record-envelope"])
    assert "a grasp envelope is measured over box extents only" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["ground", "--goals", "4.5"], "--goals [4.5]: each u must be in [0, 4]"),
        (["ground", "--goals", "1.5", "--compare", "a.json", "--labels", "one"], "--labels: 1 given, need 2"),
        (["ground", "--goals", "1.5", "--compare", "missing.json"], "missing.json: missing"),
        (["ground", "--png", "x.png"], "give --goals (or --grid) too"),
        (["ground", "--grid", "object_size_z=0.05", "--goals", "1.5"], "--grid runs one evaluation per cell"),
        (
            ["ground", "--grid", "box_height=0.05"],
            "grid axis 'box_height' is not a randomization; allowed: [",
        ),
        (
            ["ground", "--grid", "object_size_z=0.05", "--compare", "a.json"],
            "belong to a goal sweep (--goals)",
        ),
        (["ground", "--goals", "1.5", "--video", "x.mp4"], "a goal sweep (--goals) runs one per goal"),
        (["ground", "--record-envelope"], "--record-envelope stores a grid's result: give --grid too"),
        (
            ["ground", "--grid", "object_size_z=0.05", "--record-envelope"],
            "--record-envelope writes into a checkpoint folder; 'ground' is not one",
        ),
        (
            ["ground", "--grid", "object_size_z=0.05", "--min-success", "0"],
            "--min-success 0.0: must be in (0, 1]",
        ),
        (["ground", "--episodes", "0"], "--episodes 0: must be >= 1"),
        (["ground", "--camera", "topview"], "invalid choice: 'topview'"),
        (["ground", "--num-envs", "0"], "--num-envs 0: must be >= 1"),
        (["ground", "--num-envs", "4", "--video", "x.mp4"], "--num-envs > 1 is for a plain or a --grid"),
    ],
)
def test_eval_rejects_bad_arguments(
    argv: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        eval_main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
