"""The README's main job (``scripts/selector_demo.py``), one episode per scenario and selector."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

DEMO = Path(__file__).resolve().parents[3] / "scripts" / "selector_demo.py"


@pytest.mark.slow
def test_demo_runs_both_selectors_with_the_shipped_calibration(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(
        [sys.executable, str(DEMO), "--out", str(out), "--episodes", "1", "--size", "64"],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "critics for the Q-value rule: shipped" in result.stdout
    for name in ("ground.mp4", "side.mp4", "none.mp4", "montage.png", "results.json"):
        assert (out / name).stat().st_size > 0, name
    payload = json.loads((out / "results.json").read_text())
    assert payload["calibration"] == "shipped"
    for selector in ("size", "qvalue"):
        for scenario, (episode,) in payload["selectors"][selector]["episodes"].items():
            assert episode["chosen"] == episode["expected"], (selector, scenario, episode["reason"])


def test_demo_refuses_a_missing_calibration_folder(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, str(DEMO), "--out", str(tmp_path), "--calibration", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert f"--calibration {tmp_path / 'nope'}: not a folder (nor 'auto' or 'none')" in result.stderr
