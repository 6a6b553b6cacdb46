"""The scripted physics checks without MuJoCo's noslip pass, which MuJoCo Warp does not have.

    python experiments/no_noslip_presets.py [--impratio 20 100 300] [--timestep 0.005 0.002] \
        [--timeconst 0 0.005 0.01]

Runs ``benchmarks/check_physics.py``'s scenarios (Ground/None ``-v1``, no joint noise) under the
``"reference"`` and ``"fast"`` presets and under ``"fast"`` with ``noslip_iterations=0`` for each
``--impratio`` × ``--timestep`` × ``--timeconst`` combination, one column each: the first step
toward a physics preset that MuJoCo Warp can run and that passes the same checks as ``"fast"``.
``--timeconst T`` sets the time constant of every geom's contact ``solref`` to T seconds (stiffer
contacts: less penetration, less creep; 0 keeps the scene's own, 0.01-0.02 s), a scene setting
rather than a preset one, patched into each compiled model for this process only.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import mujoco

from occluded_grasp_env import env as env_module
from occluded_grasp_env import physics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import check_physics

_compile_scene = env_module.compile_scene  # type: ignore[attr-defined]  # the name env.py calls
#: Per scratch preset name, the solref time constant to give every geom (absent: the scene's own).
_TIMECONSTS: dict[str, float] = {}


def _compile_with_timeconst(object_size: Any, preset: physics.PhysicsPreset) -> mujoco.MjModel:
    model = _compile_scene(object_size, preset)
    if preset.name in _TIMECONSTS:
        model.geom_solref[:, 0] = _TIMECONSTS[preset.name]
    return model


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--impratio", type=float, nargs="+", default=[20.0, 100.0, 300.0])
    parser.add_argument("--timestep", type=float, nargs="+", default=[0.005])
    parser.add_argument("--timeconst", type=float, nargs="+", default=[0.0])
    args = parser.parse_args()
    for timestep in args.timestep:
        for timeconst in args.timeconst:
            if timeconst and timeconst < 2 * timestep:
                parser.error(
                    f"--timeconst {timeconst:g} < 2 x --timestep {timestep:g}: MuJoCo would raise it to that"
                )
    env_module.compile_scene = _compile_with_timeconst  # type: ignore[attr-defined]
    fast = physics.PRESETS["fast"]
    names = ["reference", "fast"]
    for impratio in args.impratio:
        for timestep in args.timestep:
            for timeconst in args.timeconst:
                name = f"no noslip, impratio {impratio:g}, dt {1000 * timestep:g} ms"
                if timeconst:
                    name += f", solref {1000 * timeconst:g} ms"
                    _TIMECONSTS[name] = timeconst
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
