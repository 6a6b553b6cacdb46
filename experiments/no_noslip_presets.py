"""The scripted physics checks without MuJoCo's noslip pass, which MuJoCo Warp does not have.

    python experiments/no_noslip_presets.py [--impratio 20 100 300] [--timestep 0.005 0.002]

Runs ``benchmarks/check_physics.py``'s scenarios (Ground/None ``-v1``, no joint noise) under the
``"reference"`` and ``"fast"`` presets and under ``"fast"`` with ``noslip_iterations=0`` for each
``--impratio`` × ``--timestep`` pair, one column each: the first step toward a physics preset
that MuJoCo Warp can run and that passes the same checks as ``"fast"``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from occluded_grasp_env import physics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import check_physics


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--impratio", type=float, nargs="+", default=[20.0, 100.0, 300.0])
    parser.add_argument("--timestep", type=float, nargs="+", default=[0.005])
    args = parser.parse_args()
    fast = physics.PRESETS["fast"]
    names = ["reference", "fast"]
    for impratio in args.impratio:
        for timestep in args.timestep:
            name = f"no noslip, impratio {impratio:g}, dt {1000 * timestep:g} ms"
            variant = dataclasses.replace(
                fast, name=name, noslip_iterations=0, impratio=impratio, timestep=timestep
            )
            physics.PRESETS[name] = variant  # type: ignore[index]  # a scratch preset, this process only
            names.append(name)
    print("| scenario | " + " | ".join(names) + " |")
    print("| --- " * (len(names) + 1) + "|")
    for scenario in check_physics.SCENARIOS:
        cells = [check_physics.scenario(scenario, name, "v1") for name in names]
        print(f"| {scenario} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
