"""Physics presets: the original's expensive settings and a cheap one that behaves the same.

``docs/environments.md`` gives the measurements behind ``"fast"`` (speed and the behavioural checks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal, get_args

import mujoco

PhysicsName = Literal["reference", "fast"]


@dataclass(frozen=True)
class PhysicsPreset:
    """MuJoCo options plus the control rate of the torque law."""

    name: str
    timestep: float  #: physics step (s)
    integrator: int  #: a ``mujoco.mjtIntegrator`` value
    cone: int  #: a ``mujoco.mjtCone`` value
    impratio: float
    noslip_iterations: int
    air_density: float  #: legacy inertia-box fluid model (kg/m³); 0 disables it
    air_viscosity: float
    control_freq: float  #: default rate at which the torques are recomputed (Hz)

    def apply(self, model: mujoco.MjModel) -> None:
        opt = model.opt
        opt.timestep = self.timestep
        opt.integrator = self.integrator
        opt.cone = self.cone
        opt.impratio = self.impratio
        opt.noslip_iterations = self.noslip_iterations
        opt.density = self.air_density
        opt.viscosity = self.air_viscosity


PRESETS: Final[dict[PhysicsName, PhysicsPreset]] = {
    # The original's robosuite fork: dt 1 ms, Euler, elliptic cones, impratio 20, noslip 20, air;
    # torques at 1 kHz.
    "reference": PhysicsPreset(
        name="reference",
        timestep=0.001,
        integrator=int(mujoco.mjtIntegrator.mjINT_EULER),
        cone=int(mujoco.mjtCone.mjCONE_ELLIPTIC),
        impratio=20.0,
        noslip_iterations=20,
        air_density=1.2,
        air_viscosity=2e-5,
        control_freq=1000.0,
    ),
    # dt 5 ms with implicit damping, a shorter noslip pass, no air; torques at 100 Hz. Chosen by
    # benchmarks/check_physics.py: without the noslip pass a box pushed over against the wall stops
    # half-way where the reference tips it; pyramidal cones stop every tip.
    "fast": PhysicsPreset(
        name="fast",
        timestep=0.005,
        integrator=int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
        cone=int(mujoco.mjtCone.mjCONE_ELLIPTIC),
        impratio=20.0,
        noslip_iterations=10,
        air_density=0.0,
        air_viscosity=0.0,
        control_freq=100.0,
    ),
}

assert tuple(PRESETS) == get_args(PhysicsName)


def preset(name: str) -> PhysicsPreset:
    """The preset called ``name``, or a ValueError naming the allowed ones."""
    if name not in PRESETS:
        raise ValueError(f"physics={name!r}; allowed: {list(PRESETS)}")
    return PRESETS[name]
