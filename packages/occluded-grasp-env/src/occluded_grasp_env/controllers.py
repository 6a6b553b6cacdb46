"""Operational-space control of the grip site: action → pose goal → joint torques.

Two action mappings (``osc6d``: a 6-D delta pose; ``xz``: x, z and pitch in the vertical plane
through the robot) share two torque laws:

* ``impedance`` (the original's): ``τ = Jᵀ [kp e − kd v] + bias``, a Jacobian-transpose Cartesian
  spring-damper with gravity and Coriolis compensation;
* ``operational``: the mass-weighted law ``τ = Jᵀ Λ [kp e − kd v] + N τ_posture + bias`` that
  decouples the task-space dynamics and pulls the redundant joint towards the start posture.

The goal is set once per env step; torques are recomputed at the control rate with the goal held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal, get_args

import mujoco
import numpy as np

from occluded_grasp_env.rotations import FloatArray
from occluded_grasp_env.scene import SceneIds

ControllerName = Literal["osc6d", "xz"]
LawName = Literal["impedance", "operational"]
JointLimitMode = Literal["reject", "clamp"]
CONTROLLERS: Final[tuple[ControllerName, ...]] = get_args(ControllerName)
LAWS: Final[tuple[LawName, ...]] = get_args(LawName)
JOINT_LIMIT_MODES: Final[tuple[JointLimitMode, ...]] = get_args(JointLimitMode)
ACTION_DIMS: Final[dict[ControllerName, int]] = {"osc6d": 6, "xz": 3}

#: Box the grip-site goal is clipped to during the policy phase (world frame, metres).
POSITION_LOW: Final = np.array([0.4, -0.2, 0.0])
POSITION_HIGH: Final = np.array([0.8, 0.2, 0.25])
#: A goal whose joint solution comes closer than this to a joint limit is rejected (the
#: original's value; its real-robot controller used 0.05).
JOINT_LIMIT_MARGIN: Final = 0.1


@dataclass(frozen=True)
class Gains:
    """Stiffness of the position and orientation springs; damping from the damping ratio."""

    kp_position: float = 300.0
    kp_orientation: float = 30.0
    damping_ratio: float = 1.0
    kp_posture: float = 10.0  #: nullspace posture stiffness (operational law only)

    def __post_init__(self) -> None:
        for name in ("kp_position", "kp_orientation", "damping_ratio", "kp_posture"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}={value!r} must be a finite number >= 0")

    @property
    def kd_position(self) -> float:
        return 2.0 * math.sqrt(self.kp_position) * self.damping_ratio

    @property
    def kd_orientation(self) -> float:
        return 2.0 * math.sqrt(self.kp_orientation) * self.damping_ratio

    @property
    def kd_posture(self) -> float:
        return 2.0 * math.sqrt(self.kp_posture)


def orientation_error(goal: FloatArray, current: FloatArray) -> FloatArray:
    """``½ Σ_i r_i × g_i`` for rotation matrices' columns, computed as the vee of ``G Rᵀ − R Gᵀ``.

    The two forms are equal; this one avoids three small ``np.cross`` calls in the control loop.
    """
    a = goal @ current.T
    return 0.5 * np.array([a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1]])


def rotation_from_vector(rotvec: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector (axis × angle), via MuJoCo's own conversions."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, rotvec / angle, angle)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def rotation_about_y(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class OperationalSpaceController:
    """Maps actions to grip-site pose goals and goals to arm torques.

    It validates its own settings (the env passes them through unchecked) and works on the
    scene it is bound to: ``bind`` it to a compiled model, its data and ids first.
    """

    @property
    def gains(self) -> Gains:
        return self._gains

    @gains.setter
    def gains(self, gains: Gains) -> None:
        self._gains = gains
        self._kp = np.repeat([gains.kp_position, gains.kp_orientation], 3)
        self._kd = np.repeat([gains.kd_position, gains.kd_orientation], 3)

    def __init__(
        self,
        mapping: ControllerName,
        law: LawName,
        gains: Gains,
        joint_limit_margin: float = JOINT_LIMIT_MARGIN,
        joint_limit_mode: JointLimitMode = "reject",
    ) -> None:
        if mapping not in CONTROLLERS:
            raise ValueError(f"controller={mapping!r}; allowed: {list(CONTROLLERS)}")
        if law not in LAWS:
            raise ValueError(f"osc_law={law!r}; allowed: {list(LAWS)}")
        if not (math.isfinite(joint_limit_margin) and 0.0 <= joint_limit_margin <= 0.5):
            raise ValueError(f"joint_limit_margin={joint_limit_margin!r} must be in [0, 0.5] rad")
        if joint_limit_mode not in JOINT_LIMIT_MODES:
            raise ValueError(f"joint_limit_mode={joint_limit_mode!r}; allowed: {list(JOINT_LIMIT_MODES)}")
        self.joint_limit_margin = float(joint_limit_margin)
        self.joint_limit_mode = joint_limit_mode
        self.mapping = mapping
        self.law = law
        self.gains = gains
        self.action_dim = ACTION_DIMS[mapping]
        self.goal_pos = np.zeros(3)
        self.goal_rot = np.eye(3)
        self.initial_pos = np.zeros(3)
        self.initial_rot = np.eye(3)
        self.posture = np.zeros(7)
        self.rejected_goals = 0
        self._scene: tuple[mujoco.MjModel, mujoco.MjData, SceneIds] | None = None
        self._jac = np.zeros((6, 0))
        self._mass = np.zeros((0, 0))

    # --- state -------------------------------------------------------------------------------

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData, ids: SceneIds) -> None:
        """Work on this scene from now on (the env binds each newly compiled model)."""
        self._scene = (model, data, ids)
        self._jac = np.zeros((6, model.nv))
        self._mass = np.zeros((model.nv, model.nv))

    @property
    def scene(self) -> tuple[mujoco.MjModel, mujoco.MjData, SceneIds]:
        if self._scene is None:
            raise RuntimeError("OperationalSpaceController.bind(model, data, ids) must come first")
        return self._scene

    def _grip_state(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Grip-site position, rotation matrix and the 6×7 arm Jacobian (position rows first)."""
        _, data, ids = self.scene
        jac = self._full_jacobian()
        pos = data.site_xpos[ids.grip_site].copy()
        rot = data.site_xmat[ids.grip_site].reshape(3, 3).copy()
        return pos, rot, jac[:, ids.arm_dofs].copy()

    def _full_jacobian(self) -> FloatArray:
        """The grip site's 6×nv Jacobian, written into one preallocated buffer."""
        model, data, ids = self.scene
        mujoco.mj_jacSite(model, data, self._jac[:3], self._jac[3:], ids.grip_site)
        return self._jac

    def reset(self) -> None:
        """Hold the start pose; the reference orientation is the start rotation rounded."""
        _, data, ids = self.scene
        pos, rot, _ = self._grip_state()
        self.initial_pos = pos
        self.initial_rot = np.round(rot)
        self.goal_pos = pos.copy()
        self.goal_rot = self.initial_rot.copy()
        self.posture = data.qpos[ids.arm_qpos].copy()
        self.rejected_goals = 0

    def state(self) -> dict[str, FloatArray]:
        """Goal and reference pose: what an episode restarted from a snapshot must continue with."""
        return {
            "goal_pos": self.goal_pos.copy(),
            "goal_rot": self.goal_rot.copy(),
            "initial_pos": self.initial_pos.copy(),
            "initial_rot": self.initial_rot.copy(),
            "posture": self.posture.copy(),
        }

    def restore(self, state: dict[str, FloatArray]) -> None:
        """Continue from ``state()``; the rejected-goal count starts again at zero."""
        shapes = {
            "goal_pos": (3,),
            "goal_rot": (3, 3),
            "initial_pos": (3,),
            "initial_rot": (3, 3),
            "posture": (7,),
        }
        for name, shape in shapes.items():
            value = np.asarray(state[name], dtype=np.float64)
            if value.shape != shape:
                raise ValueError(f"controller state {name!r} has shape {value.shape}, expected {shape}")
            setattr(self, name, value.copy())
        self.rejected_goals = 0

    # --- action → goal -----------------------------------------------------------------------

    def set_action(self, action: FloatArray, max_translation: float, max_rotation: float) -> bool:
        """Turn an action in [−1, 1] into a new goal; returns False if it was infeasible.

        A goal whose one-step joint solution leaves the joint limits (minus a margin) is
        infeasible. ``joint_limit_mode="reject"`` keeps the previous goal, as in the original.
        ``"clamp"`` clips that joint solution to the limits (never further in than the joints are
        now) and takes the pose step it makes to first order, ``J·Δq``: the part of the command
        the limits allow. Why: under ``"reject"`` every action near a limit leaves the arm where
        it is, so a learner's critic is flat in the action there and its policy gradient is zero.
        """
        _, data, ids = self.scene
        pos, rot, jac = self._grip_state()
        if self.mapping == "osc6d":
            goal_pos = pos + action[:3] * max_translation
            goal_rot = rotation_from_vector(action[3:6] * (max_rotation / math.sqrt(3.0))) @ rot
        else:
            goal_pos = pos + np.array([action[0], 0.0, action[1]]) * max_translation
            goal_pos[1] = self.initial_pos[1]
            z_now, z_ref = rot[:, 2], self.initial_rot[:, 2]
            pitch = math.atan2(float(np.cross(z_ref, z_now)[1]), float(z_ref @ z_now))
            goal_rot = rotation_about_y(pitch + float(action[2]) * max_rotation) @ self.initial_rot
        goal_pos = np.clip(goal_pos, POSITION_LOW, POSITION_HIGH)
        step = np.concatenate((goal_pos - pos, orientation_error(goal_rot, rot)))
        q_now = data.qpos[ids.arm_qpos]
        q_step = np.linalg.pinv(jac) @ step
        low = ids.arm_joint_low + self.joint_limit_margin
        high = ids.arm_joint_high - self.joint_limit_margin
        q_next = q_now + q_step
        feasible = bool(np.all(q_next > low) and np.all(q_next < high))
        if feasible:
            self.goal_pos, self.goal_rot = goal_pos, goal_rot
            return True
        self.rejected_goals += 1
        if self.joint_limit_mode == "clamp":
            q_clamped = np.clip(q_next, np.minimum(low, q_now), np.maximum(high, q_now))
            allowed = jac @ (q_clamped - q_now)
            self.goal_pos = np.clip(pos + allowed[:3], POSITION_LOW, POSITION_HIGH)
            self.goal_rot = rotation_from_vector(allowed[3:]) @ rot
        return False

    def hold_current_pose(self) -> None:
        pos, rot, _ = self._grip_state()
        self.goal_pos, self.goal_rot = pos, rot

    # --- goal → torques ----------------------------------------------------------------------

    def torques(self) -> FloatArray:
        """Arm torques for the current goal, clipped to the actuator ranges.

        This runs at the control rate (50 times per env step by default), so it avoids copies:
        the grip site depends on the arm joints only, so the full Jacobian times the full joint
        velocity is the grip-site twist.
        """
        model, data, ids = self.scene
        jac_full = self._full_jacobian()
        rot = data.site_xmat[ids.grip_site].reshape(3, 3)
        error = np.empty(6)
        error[:3] = self.goal_pos - data.site_xpos[ids.grip_site]
        error[3:] = orientation_error(self.goal_rot, rot)
        wrench = self._kp * error - self._kd * (jac_full @ data.qvel)
        jac = jac_full[:, ids.arm_dofs]
        if self.law == "impedance":
            tau = jac.T @ wrench
        else:
            tau = self._operational(model, data, ids, jac, wrench, data.qvel[ids.arm_dofs])
        tau += data.qfrc_bias[ids.arm_dofs]
        clipped: FloatArray = np.minimum(np.maximum(tau, ids.arm_ctrl_low), ids.arm_ctrl_high)
        return clipped

    def _operational(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        ids: SceneIds,
        jac: FloatArray,
        accel: FloatArray,
        qvel: FloatArray,
    ) -> FloatArray:
        mujoco.mj_fullM(model, data, self._mass)
        mass = self._mass[ids.arm_dofs, ids.arm_dofs]
        mass_inv = np.linalg.inv(mass)
        lam = np.linalg.pinv(jac @ mass_inv @ jac.T, rcond=1e-4)
        jac_bar = mass_inv @ jac.T @ lam
        g = self.gains
        posture_accel = g.kp_posture * (self.posture - data.qpos[ids.arm_qpos]) - g.kd_posture * qvel
        nullspace = np.eye(7) - jac.T @ jac_bar.T
        tau: FloatArray = jac.T @ (lam @ accel) + nullspace @ (mass @ posture_accel)
        return tau
