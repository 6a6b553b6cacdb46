"""Compile the MJCF scene and cache the ids the env needs (compiled once per box size)."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Any

import mujoco
import numpy as np

from occluded_grasp_env.physics import PhysicsPreset
from occluded_grasp_env.rotations import FloatArray

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_joint1", "finger_joint2")
FINGER_OPEN = np.array([0.04, -0.04])
FINGER_CLOSED = np.array([0.0, 0.0])
BIN_GEOMS = tuple(f"bin_{side}_collision" for side in ("bottom", "front", "back", "left", "right"))
GRIPPER_GEOMS = (
    "hand_collision",
    "hand_mount",
    "left_finger_collision",
    "left_pad_collision",
    "right_finger_collision",
    "right_pad_collision",
)
#: Inner half length of the bin along x: the far wall's inner face is at table_offset_x + this.
BIN_INNER_HALF_X = 0.225
SCENE_FILE = "scene.xml"


def scene_path() -> str:
    """Path of the packaged scene MJCF (panda.xml sits beside it)."""
    return str(resources.files("occluded_grasp_env") / "assets" / SCENE_FILE)


@dataclass(frozen=True)
class SceneIds:
    """Addresses into ``MjModel``/``MjData`` arrays, looked up once per compiled model."""

    arm_qpos: np.ndarray
    finger_qpos: np.ndarray
    finger_ctrl: np.ndarray
    arm_ctrl: np.ndarray
    object_qpos: int
    object_body: int
    hand_body: int
    grip_site: int
    target_mocap: int
    bin_body: int
    bin_geoms: np.ndarray
    gripper_geoms: np.ndarray
    arm_dofs: slice  #: the arm's 7 dofs are contiguous; a slice indexes without a copy
    arm_ctrl_low: FloatArray
    arm_ctrl_high: FloatArray
    arm_joint_low: FloatArray
    arm_joint_high: FloatArray

    @classmethod
    def of(cls, model: mujoco.MjModel) -> SceneIds:
        def joint(name: str) -> Any:
            return model.joint(name)

        arm = [joint(n) for n in ARM_JOINTS]
        fingers = [joint(n) for n in FINGER_JOINTS]
        obj = joint("object_joint")
        arm_act = [model.actuator(f"{n}_motor").id for n in ARM_JOINTS]
        ranges = model.actuator_ctrlrange[arm_act]
        limits = np.array([j.range for j in arm])
        return cls(
            arm_qpos=np.array([int(j.qposadr[0]) for j in arm]),
            finger_qpos=np.array([int(j.qposadr[0]) for j in fingers]),
            finger_ctrl=np.array([model.actuator(n).id for n in ("finger1_servo", "finger2_servo")]),
            arm_ctrl=np.array(arm_act),
            object_qpos=int(obj.qposadr[0]),
            object_body=model.body("object").id,
            hand_body=model.body("hand").id,
            grip_site=model.site("grip_site").id,
            target_mocap=int(model.body("target").mocapid[0]),
            bin_body=model.body("bin").id,
            bin_geoms=np.array([model.geom(n).id for n in BIN_GEOMS]),
            gripper_geoms=np.array([model.geom(n).id for n in GRIPPER_GEOMS]),
            arm_dofs=_contiguous([int(j.dofadr[0]) for j in arm]),
            arm_ctrl_low=ranges[:, 0].copy(),
            arm_ctrl_high=ranges[:, 1].copy(),
            arm_joint_low=limits[:, 0].copy(),
            arm_joint_high=limits[:, 1].copy(),
        )


def _contiguous(indices: list[int]) -> slice:
    if indices != list(range(indices[0], indices[0] + len(indices))):
        raise ValueError(f"expected contiguous arm dofs, got {indices}")
    return slice(indices[0], indices[0] + len(indices))


def compile_scene(object_size: tuple[float, float, float], preset: PhysicsPreset) -> mujoco.MjModel:
    """Compile the scene with a box of full extents ``object_size`` under ``preset``'s options."""
    spec = mujoco.MjSpec.from_file(scene_path())
    geom = spec.geom("object_collision")
    geom.size = [0.5 * s for s in object_size]
    model = spec.compile()
    preset.apply(model)
    return model


def set_box_mass(model: mujoco.MjModel, ids: SceneIds, size: FloatArray, density: float) -> None:
    """Mass and diagonal inertia of a solid box of full extents ``size``."""
    x, y, z = size
    mass = density * x * y * z
    model.body_mass[ids.object_body] = mass
    model.body_inertia[ids.object_body] = (
        mass / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])
    )
