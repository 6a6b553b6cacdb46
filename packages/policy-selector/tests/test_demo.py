"""The README's main job, ``policy-selector demo``: one episode per scenario and selector."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import pytest
from PIL import Image, ImageSequence

from policy_selector.cli import main


def test_demo_runs_both_selectors_with_the_shipped_calibration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--episodes", "1", "--size", "64"]) == 0
    assert "critics for the Q-value rule: shipped" in capsys.readouterr().out
    for name in ("ground.mp4", "side.mp4", "none.mp4", "montage.png", "results.json"):
        assert (out / name).stat().st_size > 0, name
    for scenario in ("ground", "side", "none"):  # the animation: the whole episode, as the video
        video_frames = iio.imread(out / f"{scenario}.mp4", index=None).shape[0]
        with Image.open(out / f"{scenario}.gif") as gif:
            # the encoder merges identical consecutive frames, adding their durations
            durations = [frame.info["duration"] for frame in ImageSequence.Iterator(gif)]
            assert gif.size == (64, 64)
        assert video_frames > 40 and len(durations) <= video_frames
        assert sum(durations) == pytest.approx(video_frames * 1000 / 4)  # write_video's 4 fps
    payload = json.loads((out / "results.json").read_text())
    assert payload["calibration"] == "shipped"
    for selector in ("size", "qvalue"):
        for scenario, (episode,) in payload["selectors"][selector]["episodes"].items():
            assert episode["chosen"] == episode["expected"], (selector, scenario, episode["reason"])
            assert episode["physics_error"] is False


def test_demo_refuses_a_missing_calibration_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["demo", "--out", str(tmp_path), "--calibration", str(tmp_path / "nope")])
    assert exit_info.value.code == 2
    assert (
        f"--calibration {tmp_path / 'nope'}: not a folder (nor 'auto' or 'none')" in capsys.readouterr().err
    )


@pytest.mark.parametrize("size", ["100", "32"])
def test_demo_refuses_a_frame_size_encoders_cannot_take(
    tmp_path: Path, size: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main(["demo", "--out", str(tmp_path), "--size", size])
    assert f"--size {size}: must be a multiple of 16 within [64, 1280]" in capsys.readouterr().err


def test_the_console_script_runs() -> None:
    """One real subprocess: the installed entry point starts and shows its subcommands."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(
        [sys.executable, "-m", "policy_selector.cli", "--help"],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    for command in ("demo", "evaluate", "calibrate"):
        assert command in result.stdout
