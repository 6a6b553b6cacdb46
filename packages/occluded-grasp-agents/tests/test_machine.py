"""The machine description that runs and shipped policies record."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest
import torch

from occluded_grasp_agents.machine import cpu_model, cpu_signature, describe_machine


def test_cpu_model_reads_the_model_name(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n")
    assert cpu_model(cpuinfo) == "AMD EPYC 7B13"


def test_cpu_signature_tells_apart_cpus_of_one_name(tmp_path: Path) -> None:
    block = "processor\t: {n}\nmodel name\t: AMD EPYC\ncpu family\t: {family}\nmodel\t\t: {model}\n"
    block += "flags\t\t: fpu sse2 avx2{extra}\n\n"
    zen3, zen5 = tmp_path / "zen3", tmp_path / "zen5"
    zen3.write_text("".join(block.format(n=n, family=25, model=1, extra="") for n in range(2)))
    zen5.write_text(block.format(n=0, family=26, model=2, extra=" avx512f avx512bw"))
    assert cpu_model(zen3) == cpu_model(zen5) == "AMD EPYC"
    assert cpu_signature(zen3) == "AMD EPYC (family 25, model 1, no AVX-512)"
    assert cpu_signature(zen5) == "AMD EPYC (family 26, model 2, AVX-512)"
    assert cpu_signature(tmp_path / "missing") == cpu_model(tmp_path / "missing")


def test_cpu_model_without_cpuinfo_is_never_empty(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert cpu_model(tmp_path / "missing")
    monkeypatch.setattr("platform.processor", lambda: "")  # what many Linux builds return
    assert cpu_model(tmp_path / "missing") == "unknown"


def test_describe_machine_names_what_changes_a_runs_floats(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MKL_CBWR", "AUTO,STRICT")
    machine = describe_machine()
    assert machine["mkl_cbwr"] == "AUTO,STRICT"
    assert machine["torch"] == torch.__version__ and machine["mujoco"] == mujoco.__version__
    assert machine["torch_threads"] == torch.get_num_threads()
    assert machine["cores"] >= 1 and machine["cpu"]
    assert machine["cpu_signature"].startswith(machine["cpu"])
    monkeypatch.delenv("MKL_CBWR")
    assert describe_machine()["mkl_cbwr"] is None
