"""Collection in worker processes with TorchRL's multi-process collectors."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from agent_helpers import TINY, tiny_config, train
from safetensors.torch import load_file

WORKERS = {"collectors": 2, "total_steps": 240, "warmup_steps": 80, "eval_interval": 120}


def _weights(run: Path) -> dict[str, torch.Tensor]:
    return {
        f"{name}:{key}": value
        for name in ("actor.safetensors", "critic.safetensors")
        for key, value in load_file(str(run / "policy" / name)).items()
    }


def test_sync_workers_repeat_a_run_exactly_and_resume_it(tmp_path: Path) -> None:
    first = train(tmp_path / "a", **WORKERS)
    # Started afresh with the same seed, stopped and resumed: the same run to the last bit.
    train(tmp_path / "split", **{**WORKERS, "total_steps": 160})
    train(tmp_path / "split", resume=True, **WORKERS)
    assert first.progress.env_steps == 240 and first.progress.batches == 3  # 2 workers × 40 steps
    a, split = (_weights(tmp_path / r) for r in ("a", "split"))
    assert all(torch.equal(a[k], split[k]) for k in a), "the repeated, resumed run differs"
    one_process = _weights(train(tmp_path / "one", **{**WORKERS, "collectors": 1}).out)
    assert any(not torch.equal(a[k], one_process[k]) for k in a)  # other episodes: a real comparison


def test_async_workers_train_and_say_they_are_not_repeatable(tmp_path: Path) -> None:
    trainer = train(tmp_path / "async", **WORKERS, collector_mode="async")
    assert trainer.progress.env_steps >= 240
    assert json.loads((tmp_path / "async" / "config.json").read_text())["collector_mode"] == "async"


def test_workers_refuse_what_they_cannot_reach() -> None:
    with pytest.raises(ValueError, match="ADR and the start-state curriculum cannot reach"):
        tiny_config(collectors=2, adr="multigrasp").validate()
    with pytest.raises(ValueError, match=r"collector_mode='threads'; allowed: \['sync', 'async'\]"):
        tiny_config(collector_mode="threads").validate()


def _children(pid: int) -> list[int]:
    """The collector workers among ``pid``'s child processes (from /proc; Linux), not
    multiprocessing's resource tracker."""
    path = Path(f"/proc/{pid}/task/{pid}/children")
    children = [int(c) for c in path.read_text().split()] if path.is_file() else []
    return [c for c in children if b"resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads child processes from /proc")
def test_a_killed_worker_stops_the_run_with_an_error_naming_it_and_resume_continues(tmp_path: Path) -> None:
    run = tmp_path / "run"
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in TINY.items() if not isinstance(v, (bool, list))]
    flags += [
        "--hidden-sizes",
        "16",
        "16",
        "--no-progress",
        "--collectors",
        "2",
        "--checkpoint-minutes",
        "0.001",
    ]
    command = [
        sys.executable,
        "-m",
        "occluded_grasp_agents.cli",
        "train",
        "--recipe",
        "base",
        "--out",
        str(run),
    ]
    # A worker killed while the weights are being pushed is found only once TorchRL stops waiting
    # for its acknowledgement (WEIGHT_SYNC_TIMEOUT, 60 s by default): shorten that wait so the
    # test times the detection, not TorchRL's timeout, wherever the kill lands.
    env = {**os.environ, "MUJOCO_GL": "egl", "WEIGHT_SYNC_TIMEOUT": "5"}
    process = subprocess.Popen(
        [*command, *flags, "--total-steps", "4000"], stderr=subprocess.PIPE, text=True, env=env
    )
    deadline = time.monotonic() + 120
    while not (run / "state" / "trainer.json").is_file() or len(_children(process.pid)) < 2:
        assert process.poll() is None and time.monotonic() < deadline, "the run did not start"
        time.sleep(0.2)
    workers = _children(process.pid)
    os.kill(workers[-1], signal.SIGKILL)
    killed = time.monotonic()
    _, stderr = process.communicate(timeout=90)
    assert process.returncode != 0
    assert time.monotonic() - killed < 30, "the run took too long to stop"
    assert re.search(r"collector worker \d \(.*exit code -9\) died", stderr) and "--resume" in stderr
    steps = json.loads((run / "state" / "trainer.json").read_text())["progress"]["env_steps"]
    resumed = subprocess.run(
        [sys.executable, "-m", "occluded_grasp_agents.cli", "train", "--resume", str(run),
         f"--total-steps={steps + 80}"],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert json.loads((run / "state" / "trainer.json").read_text())["progress"]["env_steps"] == steps + 80
