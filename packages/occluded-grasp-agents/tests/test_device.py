"""``--device``: where the learner runs; collection stays on CPU; checkpoints load anywhere."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch
from agent_helpers import tiny_config, train
from safetensors.torch import load_file

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.devices import resolve_device

needs_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


def test_auto_is_cuda_exactly_where_torch_sees_one() -> None:
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected
    assert resolve_device("cpu") == torch.device("cpu")


@pytest.mark.parametrize("name", ["gpu", "CPU", "cuda:", "cuda:x", "cuda0", "", "mps"])
def test_a_device_name_outside_the_choices_is_refused_by_name(name: str) -> None:
    with pytest.raises(ValueError, match=rf"device={name!r}; allowed: auto, cpu, cuda, cuda:N"):
        resolve_device(name)
    with pytest.raises(ValueError, match=rf"device={name!r}"):
        tiny_config(device=name).validate()


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_naming_cuda_without_one_is_an_error_not_a_fallback() -> None:
    with pytest.raises(ValueError, match=r"device='cuda': this torch .* sees no CUDA device"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match=r"device='cuda:1'"):
        load_policy("ground", device="cuda:1")


def test_a_run_may_change_device_on_resume_and_stays_bit_for_bit_on_cpu(tmp_path: Path) -> None:
    """``device`` is a run-time setting: ``auto`` here is the CPU, so the resumed run is the
    uninterrupted one to the last bit, and each start records the device it ran on."""
    full, split = tmp_path / "full", tmp_path / "split"
    train(full, total_steps=240, device="cpu")
    train(split, total_steps=120, device="cpu")
    train(split, resume=True, total_steps=240, device="auto")
    for name in ("actor.safetensors", "critic.safetensors"):
        a, b = load_file(str(full / "policy" / name)), load_file(str(split / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), name
    machines = json.loads((split / "machines.json").read_text())
    assert [m["device"] for m in machines] == ["cpu", str(resolve_device("auto"))]


def test_a_policy_loads_on_the_device_asked_for_and_acts_the_same() -> None:
    cpu = load_policy("ground", device="cpu")
    assert cpu.device == torch.device("cpu")
    assert all(p.device.type == "cpu" for p in cpu.actor.parameters())
    env = gymnasium.make(cpu.env_id, **cpu.env_kwargs)
    obs, _ = env.reset(seed=0)
    action = cpu.act(obs)
    assert action.dtype == np.float64 and action.shape == env.action_space.shape
    assert isinstance(cpu.q_value(obs, action), float)
    if not torch.cuda.is_available():  # auto is the CPU here: the very same policy
        np.testing.assert_array_equal(load_policy("ground", device="auto").act(obs), action)
    env.close()


@needs_cuda
def test_training_on_cuda_checkpoints_cpu_tensors_and_resumes_on_cpu(tmp_path: Path) -> None:
    run = tmp_path / "run"
    trainer = train(run, total_steps=120, device="cuda")
    assert trainer.device.type == "cuda"
    assert all(p.device.type == "cuda" for p in trainer.loss.parameters())
    assert all(p.device.type == "cpu" for p in trainer.collection_actor.parameters())
    # The collecting copy holds the learner's weights as of the last batch.
    for mine, theirs in zip(trainer.collection_actor.parameters(), trainer.actor.parameters(), strict=True):
        torch.testing.assert_close(mine, theirs.cpu())
    weights = load_file(str(run / "policy" / "actor.safetensors"))
    assert all(t.device.type == "cpu" for t in weights.values())
    train(run, resume=True, total_steps=240, device="cpu")
    on_gpu, on_cpu = load_policy(run / "policy", device="cuda"), load_policy(run / "policy")
    env = gymnasium.make(on_cpu.env_id, **on_cpu.env_kwargs)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(on_gpu.act(obs), on_cpu.act(obs), atol=1e-5)
    assert on_gpu.q_value(obs, on_cpu.act(obs)) == pytest.approx(
        on_cpu.q_value(obs, on_cpu.act(obs)), abs=1e-4
    )
    env.close()
