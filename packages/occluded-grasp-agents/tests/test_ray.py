"""The ray extra: collection on TorchRL's ``RayCollector`` and sweeps as Ray tasks, on a local Ray."""

from __future__ import annotations

import faulthandler
import json
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from agent_helpers import train
from test_sweep import TINY

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.cli import sweep_main
from occluded_grasp_agents.ray_support import check_ray_address, local_init_kwargs

ray = pytest.importorskip("ray")
#: Ray reads its settings from RAY_<name> variables, in its own spelling.
RAY_NICENESS_VARIABLE = "RAY_worker_niceness"


#: No test here may run longer than this: past it, faulthandler prints every thread's stack and
#: ends the test process (a hung Ray call blocks in C, where no Python-level timeout reaches it).
TEST_LIMIT_S = 300


@pytest.fixture(autouse=True)
def time_limit() -> Iterator[None]:
    faulthandler.dump_traceback_later(TEST_LIMIT_S, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Any]:
    """One local Ray for the module (as the docs' ``ray start --head``, two CPUs), shut down after.

    Ray runs its workers at niceness 15; at 0 they keep their share of the CPU when other work
    runs beside the tests.
    """
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(RAY_NICENESS_VARIABLE, "0")
        ray.init(num_cpus=2, **local_init_kwargs())  # no dashboard; not in a nox venv's TMPDIR
        try:
            yield ray
        finally:
            ray.shutdown()


@pytest.mark.parametrize("address", ["", "localhost", "host:port", "http://h:1", "auto:"])
def test_a_bad_ray_address_is_refused_by_name(address: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match=rf"ray_address={address!r}; allowed: local, auto, HOST:PORT"):
        check_ray_address(address)
    if address:
        with pytest.raises(SystemExit):
            sweep_main(["--out", "unused", "--ray-address", address, "--", *TINY])
        assert f"ray_address={address!r}" in capsys.readouterr().err


@pytest.mark.parametrize("address", ["local", "auto", "10.0.0.2:6379", "head-node:6379", "ray://head:10001"])
def test_the_documented_ray_addresses_are_accepted(address: str) -> None:
    check_ray_address(address)


def test_a_run_collects_on_ray_collectors_and_leaves_the_callers_ray_running(
    local_ray: Any, tmp_path: Path
) -> None:
    trainer = train(tmp_path / "run", total_steps=160, ray_address="auto", collectors=2)
    assert trainer.progress.env_steps == 160  # batches of 2 collectors × one 40-step episode
    assert load_policy(tmp_path / "run" / "policy").manifest["env_steps"] == 160
    assert local_ray.is_initialized()  # the collector used this Ray and did not shut it down
    train(tmp_path / "run", resume=True, total_steps=240, ray_address="auto", collectors=2)
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    assert [row["env_steps"] for row in history] == [160, 240]


def test_the_ray_collector_refuses_what_only_the_trainers_process_can_reach() -> None:
    from occluded_grasp_agents.config import TrainConfig

    with pytest.raises(ValueError, match=r"ray_address='auto' runs the envs in other processes"):
        TrainConfig(ray_address="auto", restart_prob=0.5).validate()


def _ray_worker_of(run_folder: Path) -> int | None:
    """The Ray worker whose task runs the training process of ``run_folder`` (its parent)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            if b"occluded_grasp_agents.cli" in cmdline and str(run_folder).encode() in cmdline:
                stat = (entry / "stat").read_text()
                return int(stat.rsplit(")", 1)[1].split()[1])  # field 4, ppid
        except (OSError, IndexError, ValueError):
            continue
    return None


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the Ray worker through /proc")
def test_a_sweep_on_ray_retries_a_lost_workers_run_from_its_checkpoint(
    local_ray: Any, tmp_path: Path
) -> None:
    """Two seeds as Ray tasks; seed 0's worker is killed once its run has a checkpoint. Its run
    resumes from that checkpoint (not from the start), and the summary is complete."""
    out, total = tmp_path / "sweep", 400
    state = out / "seed-0" / "state" / "trainer.json"
    killed: list[int] = []

    def kill_once_checkpointed() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                steps = json.loads(state.read_text())["progress"]["env_steps"]
            except (OSError, ValueError, KeyError):
                steps = 0
            worker = _ray_worker_of(out / "seed-0") if 80 <= steps < total - 80 else None
            if worker is not None:
                os.kill(worker, signal.SIGKILL)
                killed.append(steps)
                return
            time.sleep(0.02)

    killer = threading.Thread(target=kill_once_checkpointed, daemon=True)
    killer.start()
    args = [
        *("--out", str(out), "--seeds", "0-1", "--ray-address", "auto", "--ray-retries", "2", "--"),
        *("--total-steps", str(total), "--checkpoint-minutes", "0.0001", *TINY),
    ]
    assert sweep_main(args) == 0
    killer.join(timeout=5)
    assert killed, "seed 0's run finished before its worker could be killed"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True and [s["seed"] for s in summary["seeds"]] == [0, 1]
    assert all(s["last_eval_steps"] == total for s in summary["seeds"])
    starts = {
        seed: [m["env_steps"] for m in json.loads((out / f"seed-{seed}" / "machines.json").read_text())]
        for seed in (0, 1)
    }
    assert starts[1] == [0]
    assert len(starts[0]) == 2 and starts[0][0] == 0 and 80 <= starts[0][1] <= killed[0]  # resumed
    for seed in (0, 1):
        history = json.loads((out / f"seed-{seed}" / "history.json").read_text())
        assert [row["env_steps"] for row in history] == list(range(40, total + 1, 40))
    with pytest.raises(SystemExit):  # --parallel is for local runs
        sweep_main(["--out", str(out), "--parallel", "2", "--ray-address", "auto", "--", *TINY])


def test_ray_started_here_keeps_its_files_out_of_the_virtualenv(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ray refuses a temp dir inside the venv (its workers die at start and the caller waits)."""
    import sys
    import tempfile

    monkeypatch.setattr(tempfile, "gettempdir", lambda: str(Path(sys.prefix) / "tmp"))
    assert local_init_kwargs()["_temp_dir"] == "/tmp/ray"
    monkeypatch.setattr(tempfile, "gettempdir", lambda: str(Path(sys.prefix).parent / "elsewhere-tmp"))
    assert "_temp_dir" not in local_init_kwargs()
    assert local_init_kwargs()["include_dashboard"] is False
