"""What a run ran on: the floats of a run depend on the CPU model, not only on its settings.

The same command repeats a run bit for bit on one kind of CPU, but the same policy evaluated
on an AMD EPYC and on an Intel Xeon gave other floats (the libraries take CPU-specific code
paths), as do another torch thread count and another ``MKL_CBWR`` setting. So runs and shipped
policies record these.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

import torch

from occluded_grasp_agents.checkpoint import package_versions


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``), else what ``platform`` knows, else "unknown"."""
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def cpu_signature(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The model name with the CPU family and model numbers and whether it has AVX-512.

    Why more than the name: a VM may report only "AMD EPYC" for CPUs of different generations,
    and torch's kernels for AVX-512 and for AVX2 give different last bits (measured: a tiny
    training run's weights differ between two machines that both say "AMD EPYC").
    """
    name = cpu_model(cpuinfo)
    if not cpuinfo.is_file():
        return name
    fields: dict[str, str] = {}
    for line in cpuinfo.read_text().splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key in ("cpu family", "model", "flags") and key not in fields:
            fields[key] = value.strip()
        if not line.strip() and fields:  # the first processor's block is enough
            break
    parts = [f"family {fields['cpu family']}"] if "cpu family" in fields else []
    parts += [f"model {fields['model']}"] if "model" in fields else []
    if "flags" in fields:
        parts.append("AVX-512" if "avx512f" in fields["flags"].split() else "no AVX-512")
    return f"{name} ({', '.join(parts)})" if parts else name


def describe_machine() -> dict[str, Any]:
    """CPU, cores, library versions (the checkpoints' ``package_versions``) and the settings that
    change a run's floats."""
    return {
        "cpu": cpu_model(),
        "cpu_signature": cpu_signature(),
        "cores": os.cpu_count(),
        **package_versions(),
        "torch_threads": torch.get_num_threads(),
        "mkl_cbwr": os.environ.get("MKL_CBWR"),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }
