"""Policy checkpoints: safetensors + manifest only; broken files fail with the file named."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch
from agent_helpers import train

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.io import flatten_state, unflatten_state


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp("ckpt") / "run"
    train(run, total_steps=80, warmup_steps=40, eval_interval=0)
    return run / "policy"


def _copy(checkpoint: Path, tmp_path: Path) -> Path:
    dest = tmp_path / "policy"
    shutil.copytree(checkpoint, dest)
    return dest


def test_manifest_describes_the_policy(checkpoint: Path) -> None:
    manifest = json.loads((checkpoint / "manifest.json").read_text())
    assert manifest["format"] == "occluded-grasp-policy" and manifest["format_version"] == 1
    assert manifest["env_id"] == "OccludedGrasp-Ground-v1" and manifest["env_kwargs"] == {}
    assert manifest["observation_layout"] == {
        "policy_input": ["observation", "desired_goal"],
        "observation": 21,
        "desired_goal": 7,
        "action": 6,
    }
    assert manifest["network"]["hidden_sizes"] == [16, 16]
    assert manifest["env_steps"] == 80 and manifest["last_eval"]["episodes"] == 2
    assert {"torch", "torchrl", "mujoco", "occluded-grasp-env"} <= set(manifest["versions"])
    assert sorted(p.suffix for p in checkpoint.iterdir()) == [".json", ".safetensors", ".safetensors"]


def test_truncated_weights_are_named(checkpoint: Path, tmp_path: Path) -> None:
    folder = _copy(checkpoint, tmp_path)
    data = (folder / "actor.safetensors").read_bytes()
    (folder / "actor.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"actor\.safetensors: SHA-256 differs"):
        load_policy(folder)


def test_missing_files_are_named(checkpoint: Path, tmp_path: Path) -> None:
    folder = _copy(checkpoint, tmp_path)
    (folder / "critic.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match=r"critic\.safetensors: missing"):
        load_policy(folder)
    (folder / "manifest.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"manifest\.json: missing"):
        load_policy(folder)
    with pytest.raises(FileNotFoundError, match="neither a checkpoint folder nor a pretrained policy"):
        load_policy(tmp_path / "nowhere")


def test_truncated_manifest_is_named(checkpoint: Path, tmp_path: Path) -> None:
    folder = _copy(checkpoint, tmp_path)
    text = (folder / "manifest.json").read_text()
    (folder / "manifest.json").write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"manifest\.json: not valid JSON"):
        load_policy(folder)


def test_network_mismatch_is_named(checkpoint: Path, tmp_path: Path) -> None:
    folder = _copy(checkpoint, tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["network"]["hidden_sizes"] = [32, 32]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"actor\.safetensors: weights do not match the manifest's network"):
        load_policy(folder)


def test_other_formats_are_rejected(checkpoint: Path, tmp_path: Path) -> None:
    folder = _copy(checkpoint, tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["format_version"] = 7
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="format_version 7"):
        load_policy(folder)


def test_optimizer_state_round_trips_without_pickle() -> None:
    param = torch.nn.Parameter(torch.randn(3))
    optim = torch.optim.Adam([param], lr=0.1)
    param.sum().backward()
    optim.step()
    tensors, skeleton = flatten_state(optim.state_dict(), prefix="adam")
    restored = unflatten_state(json.loads(json.dumps(skeleton)), tensors)
    other = torch.optim.Adam([torch.nn.Parameter(param.detach().clone())], lr=0.5)
    other.load_state_dict(restored)
    assert other.state_dict()["param_groups"][0]["lr"] == 0.1
    assert torch.equal(other.state_dict()["state"][0]["exp_avg"], optim.state_dict()["state"][0]["exp_avg"])


def test_atomic_writes_leave_files_with_the_usual_mode(tmp_path: Path) -> None:
    """The private temporary file and folder must not make the result unreadable to others."""
    import os

    from occluded_grasp_agents.io import save_tensors, write_folder_atomically, write_json

    old = os.umask(0o022)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
        save_tensors(tmp_path / "w.safetensors", {"w": torch.ones(2)})
        write_folder_atomically(tmp_path / "run", lambda folder: write_json(folder / "b.json", [1]))
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "w.safetensors").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o755
    assert json.loads((tmp_path / "run" / "b.json").read_text()) == [1]
