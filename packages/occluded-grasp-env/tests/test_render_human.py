"""render_mode="human" opens a real window: checked on a virtual X server (Xvfb)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import pytest

SCRIPT = """
import gymnasium, numpy as np, occluded_grasp_env
env = gymnasium.make("OccludedGrasp-Side-v1", render_mode="human", width=320, height=240)
env.reset(seed=0)
for _ in range(2):
    env.step(np.zeros(6))
assert env.render() is None
env.close()
print("window rendered")
"""


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb (.ci/run installs it)")
def test_human_render_mode_opens_a_window() -> None:
    display = f":{90 + os.getpid() % 500}"
    server = subprocess.Popen(
        ["Xvfb", display, "-screen", "0", "640x480x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(1.0)
        env = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"}
        result = subprocess.run(
            [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=120
        )
        assert result.returncode == 0, result.stderr[-2000:]
        assert "window rendered" in result.stdout
    finally:
        server.terminate()
        server.wait(timeout=10)
