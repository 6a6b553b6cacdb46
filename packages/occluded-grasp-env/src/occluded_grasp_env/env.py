"""The occluded-grasping goal env."""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, Final, Literal, get_args

import mujoco
import numpy as np
from gymnasium import spaces

# gymnasium_robotics prints a notice about its Adroit envs to stderr on import; it concerns envs we
# never use, and would otherwise show in every command line run of this project.
with contextlib.redirect_stderr(io.StringIO()):
    from gymnasium_robotics.core import GoalEnv

from occluded_grasp_env.control_loop import run_impedance_ticks
from occluded_grasp_env.controllers import (
    JOINT_LIMIT_MARGIN,
    ControllerName,
    Gains,
    JointLimitMode,
    LawName,
    OperationalSpaceController,
)
from occluded_grasp_env.goals import OCCLUSION_TYPES, OcclusionType, grasp_pose
from occluded_grasp_env.grasp import LiftOutcome, box_lifted
from occluded_grasp_env.grasp import grasp_and_lift as run_grasp_and_lift
from occluded_grasp_env.observation import evaluate, observe, row
from occluded_grasp_env.physics import PhysicsName, preset
from occluded_grasp_env.randomization import Randomization, task_randomizations
from occluded_grasp_env.reward import WALL_PENALTY_BY_TYPE, RewardWeights, geometry_from_info, reward_terms
from occluded_grasp_env.rotations import (
    FloatArray,
    axis_angle_quat,
    quat_mul,
)
from occluded_grasp_env.scene import (
    BIN_INNER_HALF_X,
    FINGER_OPEN,
    SceneIds,
    compile_scene,
    set_box_mass,
)
from occluded_grasp_env.snapshots import EpisodeSnapshot

#: Start joints of the arm (radians): the gripper points down above the box.
INITIAL_JOINTS: Final = np.array([0.0, 0.15, 0.0, -2.44, 0.0, 2.62, -0.784])
#: One env step lasts this long (the policy runs at 2 Hz).
CONTROL_DT: Final = 0.5
#: Policy steps per episode (20 s at 2 Hz): the registered ids' time limit and ``horizon``'s default.
MAX_EPISODE_STEPS: Final = 40
#: Camera names defined in the scene.
CAMERAS: Final = ("frontview", "sideview", "agentview", "birdview")
RENDER_MODES: Final = ("human", "rgb_array", "depth_array")
#: Which kinematics the torque law reads: ``"current"`` (each torque update computes them from the
#: state it acts on: ``mj_step1``, torques, ``mj_step2``) or ``"previous_step"`` (those MuJoCo
#: computed at the start of the last physics step, one step behind: the ``-v0`` ids).
OscKinematics = Literal["current", "previous_step"]
OSC_KINEMATICS: Final[tuple[OscKinematics, ...]] = get_args(OscKinematics)
#: ``occlusion``: one type, or ``"mixed"`` to draw one of them per episode.
OcclusionSetting = Literal["ground", "side", "none", "mixed"]
OCCLUSION_SETTINGS: Final[tuple[OcclusionSetting, ...]] = get_args(OcclusionSetting)
#: The constructor's arguments that change only the reward, not what happens in an episode: a
#: policy runs the same under any values of them (e.g. one env for policies trained with
#: different reward weights).
REWARD_ARGUMENTS: Final = ("alpha1", "alpha2", "beta", "miss_penalty", "wall_penalty")
_GAINS: Final = Gains()
_WEIGHTS: Final = RewardWeights()
#: The MuJoCo warnings that mean a blow-up, as indices into ``MjData.warning.number``.
_WARNINGS: Final = np.array(
    [
        int(w)
        for w in (
            mujoco.mjtWarning.mjWARN_BADQACC,
            mujoco.mjtWarning.mjWARN_BADQPOS,
            mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADCTRL,
        )
    ]
)
#: What a snapshot keeps of MuJoCo's state: enough to continue the physics exactly.
_SNAPSHOT_STATE: Final = int(mujoco.mjtState.mjSTATE_INTEGRATION)


class OccludedGraspEnv(GoalEnv):
    """A Franka Panda must grasp a box whose goal grasp is at first blocked by the bin.

    ## Description

    A box lies in a bin, touching the far (+x) wall. The goal is a grasp pose of the open
    parallel gripper relative to the box that, where the box lies now, intersects the bin floor
    (``"ground"``: a vertical-finger grasp of the box's side face, as in *Learning to Grasp the
    Ungraspable*) or the far wall (``"side"``: a top grasp of a thin box whose fingers straddle it
    along x). The robot has to push the box against the wall, slide or tip it until the grasp
    becomes free, and reach the grasp. ``"none"`` leaves a gap to the wall, so the top grasp is
    free from the start; ``"mixed"`` draws one of the three per episode.

    ## Action Space

    ``Box(-1, 1, (6,), float32)`` for ``controller="osc6d"``: a change of the grip-site position
    (x, y, z; times ``max_translation``, 0.03 m) and a world-frame rotation vector (times
    ``max_rotation``/√3, 0.2 rad at most). ``Box(-1, 1, (3,), float32)`` for ``controller="xz"``:
    x, z and the rotation about world y. Out-of-range actions are clipped; NaN, inf or a wrong
    shape raise ``ValueError``. An operational-space controller tracks the resulting pose goal for
    the 0.5 s of one step; the fingers stay open.

    ## Observation Space

    A ``Dict`` (``GoalEnv``), float64, copies:

    * ``observation``: for ``osc6d`` 21 values, the hand-base pose (position, quaternion wxyz),
      the box pose, and the hand-base pose in the box frame; for ``xz`` 9 values, (x, z, pitch)
      of the same three poses.
    * ``achieved_goal`` (7): the hand-base pose in the box frame.
    * ``desired_goal`` (7): the goal hand-base pose in the box frame.

    ## Rewards

    ``−(alpha1·d_pos + alpha2·d_rot) + P − miss_penalty·[not is_success]`` with the grip-site
    distance ``d_pos`` (m), the rotation angle ``d_rot`` (rad) and the occlusion penalty
    ``P = beta·mean_k min(0, z_k − floor, wall − x_k)`` over six points of the goal gripper placed
    on the box. Always ≤ 0. The wall term applies where ``wall_penalty`` says (by default Side
    and None, not Ground: see below); ``miss_penalty`` is 0 unless set.
    ``compute_reward`` recomputes it in batch from the transition's ``info``.

    ## Starting State

    Arm joints ``INITIAL_JOINTS`` plus Gaussian noise (``joint_noise``, 0.02 rad), fingers open,
    the box resting on the bin floor at ``wall_gap`` from the far wall. Everything listed in
    ``Randomization`` is drawn per episode.

    ## Episode End

    ``terminated`` is always False. The registered ids truncate after ``MAX_EPISODE_STEPS`` (40).
    A physics blow-up truncates at once with ``info["physics_error"] = True``, ``is_success``
    and ``lift_success`` False, and the last good observation; the next reset recovers.

    ``info["is_success"]``: no penalty, grip-site distance < 3 cm and rotation < 10°
    (``info["pos_diff_cm"]``, ``info["rot_diff_deg"]``).

    ## Arguments

    * ``occlusion``: ``"ground"``, ``"side"``, ``"none"`` or ``"mixed"``.
    * ``controller``: ``"osc6d"`` (default) or ``"xz"``. ``osc_law``: ``"impedance"`` (default)
      or ``"operational"``. ``kp_position``, ``kp_orientation``, ``damping_ratio``: gains.
      ``joint_limit_margin``: a goal whose one-step joint solution comes closer than this (rad) to a
      joint limit is infeasible (0.1, the original's). ``joint_limit_mode``: ``"reject"`` (default,
      the original's) keeps the previous goal; ``"clamp"`` keeps the part of the command the
      limits allow, so the arm is never frozen by one infeasible component.
      ``osc_kinematics``: ``"current"`` (default, the ``-v1`` ids) computes each torque update
      from the kinematics of the state it acts on; ``"previous_step"`` (the ``-v0`` ids) from
      those of one physics step before, as every policy up to 0.1.0 was trained.
    * ``physics``: ``"fast"`` (default) or ``"reference"`` (the original's settings).
      ``control_freq``: torque update rate in Hz (≥ 100; default from the preset).
    * ``goal_range``: ``"fixed"`` (default), ``"all"``, a face name or a ``(min, max)`` pair.
    * ``object_size``: full extents ``(x, y, z)`` or per-axis ``(min, max)`` ranges.
      ``wall_gap``: metres or a ``(min, max)`` range. ``joint_noise``: std in rad.
      ``randomization``: a ``Randomization`` or a mapping of range overrides.
    * ``alpha1``, ``alpha2``, ``beta``: reward weights. ``miss_penalty``: charged on every step
      that is not a success (0, the original's), so ending inside the thresholds pays a step
      more than ending just outside. ``wall_penalty``: whether the penalty
      charges goal-gripper points beyond the far wall; ``None`` (default) decides per occlusion
      type as the original code did: off for ``"ground"`` (the paper's code, where a box tipped
      up against the wall is grasped with one finger over the wall), on for ``"side"`` and
      ``"none"`` (the DeepRob code, where the wall is the occlusion). ``info["wall_penalty"]``
      carries it per transition. ``horizon``: the step at which ``lift_at_end=True`` runs
      ``grasp_and_lift`` (once) and reports ``info["lift_success"]`` from then on.
    * ``render_mode``, ``camera`` (one of ``CAMERAS``), ``width``, ``height``.

    ## Version History

    * v1: the torque law and the observation read the current kinematics (``osc_kinematics=
      "current"``); in v0 they lagged one physics step (5 ms with ``"fast"``) behind the state.
      With v1, in both versions: info keys ``pos_diff``/``rot_diff`` became ``pos_diff_cm`` and
      ``rot_diff_deg`` (units in the name), and a physics blow-up reports no success.
    * v0: first release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 2}

    def __init__(
        self,
        *,
        occlusion: OcclusionSetting = "ground",
        controller: ControllerName = "osc6d",
        osc_law: LawName = "impedance",
        physics: PhysicsName = "fast",
        control_freq: float | None = None,
        goal_range: str | tuple[float, float] = "fixed",
        object_size: Any = None,
        wall_gap: float | tuple[float, float] | None = None,
        joint_noise: float = 0.02,
        randomization: Randomization | Mapping[str, Any] | None = None,
        kp_position: float = _GAINS.kp_position,
        kp_orientation: float = _GAINS.kp_orientation,
        damping_ratio: float = _GAINS.damping_ratio,
        joint_limit_margin: float = JOINT_LIMIT_MARGIN,
        joint_limit_mode: JointLimitMode = "reject",
        osc_kinematics: OscKinematics = "current",
        alpha1: float = _WEIGHTS.alpha1,
        alpha2: float = _WEIGHTS.alpha2,
        beta: float = _WEIGHTS.beta,
        miss_penalty: float = _WEIGHTS.miss_penalty,
        wall_penalty: bool | None = None,
        horizon: int = MAX_EPISODE_STEPS,
        lift_at_end: bool = False,
        render_mode: str | None = None,
        camera: str = "sideview",
        width: int = 480,
        height: int = 480,
    ) -> None:
        # Settings owned by another module (controller, gains, reward weights, physics preset,
        # randomization) are checked there; these belong to the env alone.
        if occlusion not in OCCLUSION_SETTINGS:
            raise ValueError(f"occlusion={occlusion!r}; allowed: {list(OCCLUSION_SETTINGS)}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode={render_mode!r}; allowed: {[None, *RENDER_MODES]}")
        if camera not in CAMERAS:
            raise ValueError(f"camera={camera!r}; allowed: {list(CAMERAS)}")
        for name, size in (("width", width), ("height", height)):
            if not (isinstance(size, int) and 16 <= size <= 1280):
                raise ValueError(f"{name}={size!r} must be an int in [16, 1280]")
        if not (math.isfinite(joint_noise) and joint_noise >= 0.0):
            raise ValueError(f"joint_noise={joint_noise!r} must be a finite number >= 0")
        if osc_kinematics not in OSC_KINEMATICS:
            raise ValueError(f"osc_kinematics={osc_kinematics!r}; allowed: {list(OSC_KINEMATICS)}")
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"horizon={horizon!r} must be a positive int")
        if wall_penalty is not None and not isinstance(wall_penalty, (bool, np.bool_)):
            raise ValueError(
                f"wall_penalty={wall_penalty!r}; allowed: None (per occlusion type), True, False"
            )

        self.occlusion = occlusion
        self.occlusion_types: tuple[OcclusionType, ...] = (
            OCCLUSION_TYPES if occlusion == "mixed" else (occlusion,)
        )
        self.preset = preset(physics)
        self.n_substeps = round(CONTROL_DT / self.preset.timestep)
        self.control_freq = float(control_freq if control_freq is not None else self.preset.control_freq)
        self._control_substeps = self._control_period(self.control_freq)
        self.joint_noise = float(joint_noise)
        self.horizon = horizon
        self.osc_kinematics = osc_kinematics
        self.lift_at_end = bool(lift_at_end)
        self.weights = RewardWeights(alpha1=alpha1, alpha2=alpha2, beta=beta, miss_penalty=miss_penalty)
        self.wall_penalty = None if wall_penalty is None else bool(wall_penalty)
        self.controller = OperationalSpaceController(
            controller,
            osc_law,
            Gains(kp_position=kp_position, kp_orientation=kp_orientation, damping_ratio=damping_ratio),
            joint_limit_margin,
            joint_limit_mode,
        )
        self.randomizations = task_randomizations(
            self.occlusion_types,
            goal_range=goal_range,
            object_size=object_size,
            wall_gap=wall_gap,
            randomization=randomization,
        )
        self.render_mode = render_mode
        self.camera = camera
        self.width, self.height = width, height

        self.action_space = spaces.Box(-1.0, 1.0, (self.controller.action_dim,), np.float32)
        self.observation_space = _observation_space(controller)

        self._renderer: Any = None
        self._render_data: mujoco.MjData | None = None
        self._episode: dict[str, float] = {}
        self._current_type: OcclusionType = self.occlusion_types[0]
        self._goal = np.zeros(7)
        self._steps = 0
        self._lift: LiftOutcome | None = None
        #: The last good step's observation, reward and info (what a blow-up step reports).
        self._last: tuple[dict[str, FloatArray], float, dict[str, Any]] | None = None
        first = self.randomizations[self._current_type]
        self._load_model((first.object_size_x.low, first.object_size_y.low, first.object_size_z.low))

    # --- configuration -----------------------------------------------------------------------

    def _control_period(self, freq: float) -> int:
        if not (math.isfinite(freq) and freq >= 100.0):
            raise ValueError(f"control_freq={freq!r} Hz must be >= 100")
        period = round(1.0 / (freq * self.preset.timestep))
        if period < 1 or self.n_substeps % period or abs(period * freq * self.preset.timestep - 1) > 1e-6:
            allowed = [
                round(1.0 / (p * self.preset.timestep), 3)
                for p in range(1, self.n_substeps + 1)
                if self.n_substeps % p == 0 and 1.0 / (p * self.preset.timestep) >= 100.0
            ]
            raise ValueError(
                f"control_freq={freq!r} Hz must divide the {1 / self.preset.timestep:g} Hz physics "
                f"rate into a whole number of steps per action; allowed: {allowed}"
            )
        return period

    @property
    def randomization(self) -> Randomization:
        """The ranges of this env's task (of the current episode's type for ``"mixed"``)."""
        return self.randomizations[self._current_type]

    def set_randomization_ranges(self, ranges: Mapping[str, tuple[float, float]]) -> None:
        """Set ranges by name on every task of this env (one call, for curricula and workers)."""
        for randomization in self.randomizations.values():
            for name, (low, high) in ranges.items():
                randomization.set_range(name, low, high)

    @property
    def occlusion_type(self) -> OcclusionType:
        """The occlusion type of the current episode."""
        return self._current_type

    # --- model -------------------------------------------------------------------------------

    def _load_model(self, object_size: tuple[float, float, float]) -> None:
        """Compile the scene for a new box size (the only change that needs a recompile)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.model: mujoco.MjModel = compile_scene(object_size, self.preset)
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self.ids: SceneIds = SceneIds.of(self.model)
        self.controller.bind(self.model, self.data, self.ids)
        self._object_size = np.array(object_size, dtype=np.float64)

    def _apply_episode_parameters(self, values: Mapping[str, float]) -> None:
        model, ids = self.model, self.ids
        model.geom_friction[ids.bin_geoms, 0] = values["table_friction"]
        model.geom_friction[ids.gripper_geoms, 0] = values["gripper_friction"]
        model.body_pos[ids.bin_body] = (values["table_offset_x"], 0.0, values["table_offset_z"])
        mass_before = float(model.body_mass[ids.object_body])
        set_box_mass(model, ids, self._object_size, values["object_density"])
        if float(model.body_mass[ids.object_body]) != mass_before:
            mujoco.mj_setConst(model, self.data)

    # --- episode -----------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, Any]]:
        """Start an episode. ``options={"occlusion_type": ...}`` picks the type of a mixed env."""
        super().reset(seed=seed)
        rng = self.np_random
        start = self._start_snapshot(options)
        kind = start.occlusion_type if start is not None else self._choose_type(options)
        self._current_type = kind
        values = dict(start.values) if start is not None else self.randomizations[kind].sample(rng)
        size = (values["object_size_x"], values["object_size_y"], values["object_size_z"])
        if not np.array_equal(np.array(size), self._object_size):
            self._load_model(size)
        self._apply_episode_parameters(values)
        model, data, ids = self.model, self.data, self.ids
        mujoco.mj_resetData(model, data)

        if start is not None:
            mujoco.mj_setState(model, data, start.physics, _SNAPSHOT_STATE)
            mujoco.mj_forward(model, data)
            self.controller.restore(start.controller)
        else:
            noise = rng.normal(0.0, self.joint_noise, 7) if self.joint_noise > 0 else np.zeros(7)
            data.qpos[ids.arm_qpos] = np.clip(INITIAL_JOINTS + noise, ids.arm_joint_low, ids.arm_joint_high)
            data.qpos[ids.finger_qpos] = FINGER_OPEN
            data.ctrl[ids.finger_ctrl] = FINGER_OPEN
            self._place_object(values)
            mujoco.mj_forward(model, data)
            self.controller.reset()

        half = 0.5 * self._object_size
        self._goal = grasp_pose(values["goal"], half, kind)
        self._episode = values
        self._steps = 0
        self._lift = None
        obs = self._observe()
        reward, info = self._evaluate(obs)
        self._update_target()
        self._last = (obs, reward, info)
        if self.render_mode == "human":
            self.render()
        return _copy_obs(obs), _copy_info(info)

    def snapshot(self) -> EpisodeSnapshot:
        """The running episode's state; ``reset(options={"start_from": it})`` continues from it."""
        if self._last is None:
            raise RuntimeError("call reset() before snapshot()")
        physics = np.empty(mujoco.mj_stateSize(self.model, _SNAPSHOT_STATE))
        mujoco.mj_getState(self.model, self.data, physics, _SNAPSHOT_STATE)
        return EpisodeSnapshot(self._current_type, dict(self._episode), physics, self.controller.state())

    def _start_snapshot(self, options: dict[str, Any] | None) -> EpisodeSnapshot | None:
        start = (options or {}).get("start_from")
        if start is None:
            return None
        if not isinstance(start, EpisodeSnapshot):
            raise ValueError(
                "options['start_from'] must be an EpisodeSnapshot (from env.snapshot()), "
                f"got {type(start).__name__}"
            )
        if start.occlusion_type not in self.occlusion_types:
            raise ValueError(
                f"snapshot occlusion_type={start.occlusion_type!r}; "
                f"allowed here: {list(self.occlusion_types)}"
            )
        missing = sorted(set(Randomization.names()) - set(start.values))
        if missing:
            raise ValueError(f"snapshot values lack {missing}")
        return start

    def _choose_type(self, options: dict[str, Any] | None) -> OcclusionType:
        requested = (options or {}).get("occlusion_type")
        if requested is not None:
            if requested not in self.occlusion_types:
                raise ValueError(
                    f"options['occlusion_type']={requested!r}; allowed here: {list(self.occlusion_types)}"
                )
            return requested  # type: ignore[no-any-return]
        if len(self.occlusion_types) == 1:
            return self.occlusion_types[0]
        return self.occlusion_types[int(self.np_random.integers(len(self.occlusion_types)))]

    def _place_object(self, values: Mapping[str, float]) -> None:
        """Rest the box on the bin floor, its +x extent ``wall_gap`` short of the far wall."""
        data, ids = self.data, self.ids
        half = 0.5 * self._object_size
        yaw = values["object_yaw"]
        reach_x = abs(math.cos(yaw)) * half[0] + abs(math.sin(yaw)) * half[1]
        wall_x = values["table_offset_x"] + BIN_INNER_HALF_X
        pos = (wall_x - values["wall_gap"] - reach_x, values["object_y"], values["table_offset_z"] + half[2])
        quat = axis_angle_quat((0.0, 0.0, 1.0), yaw)
        data.qpos[ids.object_qpos : ids.object_qpos + 7] = np.concatenate((pos, quat))

    def step(self, action: Any) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        self._begin_step(action)
        error = self._simulate(self.ticks_per_step)
        return self._finish_step(error)

    @property
    def ticks_per_step(self) -> int:
        """Torque updates (control periods) per env step."""
        return self.n_substeps // self._control_substeps

    @property
    def control_substeps(self) -> int:
        """Physics steps per torque update."""
        return self._control_substeps

    def _begin_step(self, action: Any) -> None:
        """Check the action and turn it into the controller's goal (the vector env shares this)."""
        if self._last is None:
            raise RuntimeError("call reset() before step()")
        act = self._validate_action(action)
        self.controller.set_action(act, self._episode["max_translation"], self._episode["max_rotation"])

    def _finish_step(
        self,
        error: bool,
        computed: tuple[dict[str, FloatArray], float, dict[str, Any]] | None = None,
        lift: LiftOutcome | None = None,
    ) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Observation, reward and info after the physics of one step (shared with the vector env,
        which passes this world's observation, reward and info as ``computed``, and on the step
        that ends with grasp-and-lift its outcome as ``lift``, both batched)."""
        assert self._last is not None, "_begin_step() checks that the env was reset"
        lifts = self._lifts_this_step()
        self._steps += 1
        if error:
            return self._failed_step(*self._last)
        if computed is None:
            obs = self._observe()
            reward, info = self._evaluate(obs)
        else:
            obs, reward, info = computed
        if lifts:
            self._lift = lift if lift is not None else self._grasp_and_lift()
            if self._lift.physics_error:
                return self._failed_step(obs, reward, info)
        if self._lift is not None:
            info["lift_success"] = np.bool_(self._lift.lifted)
        self._update_target()
        self._last = (obs, reward, info)
        if self.render_mode == "human":
            self.render()
        return _copy_obs(obs), reward, False, False, _copy_info(info)

    def _failed_step(
        self, obs: dict[str, FloatArray], reward: float, info: Mapping[str, Any]
    ) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Truncate after a blow-up: the last good observation, and never a success or a lift.

        The physics state was reset, so nothing about the box can be trusted any more; the
        previous step's success must not leak into this one (an evaluation would count it).
        """
        failed = dict(info)
        failed["physics_error"] = np.bool_(True)
        failed["is_success"] = np.bool_(False)
        if self.lift_at_end:
            failed["lift_success"] = np.bool_(False)
        return _copy_obs(obs), reward, False, True, _copy_info(failed)

    def _validate_action(self, action: Any) -> FloatArray:
        try:
            act = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be numeric, got {type(action).__name__}") from None
        expected = self.action_space.shape
        if act.shape != expected:
            raise ValueError(f"action has shape {act.shape}, expected {expected}")
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action contains NaN or inf: {act.tolist()}")
        return np.clip(act, -1.0, 1.0)

    def _simulate(self, ticks: int, goal_at: Callable[[int], FloatArray] | None = None) -> bool:
        """Run ``ticks`` control periods (the goal position ``goal_at(tick)``, else the
        controller's, held); returns True if the physics blew up."""
        before = self._warning_counts()
        if self.controller.law == "impedance":
            if goal_at is None:
                goals = np.tile(self.controller.goal_pos, (ticks, 1))
            else:
                goals = np.array([goal_at(t) for t in range(ticks)]).reshape(ticks, 3)
            current = self.osc_kinematics == "current"
            run_impedance_ticks(
                self.model, self.data, self.ids, self.controller, goals, self._control_substeps, current
            )
            if ticks and goal_at is not None:  # as the loop below leaves it: the last tick's goal
                self.controller.goal_pos = goals[-1].copy()
        else:
            self._simulate_in_python(ticks, goal_at)
        return self._blew_up(before)

    def _simulate_in_python(self, ticks: int, goal_at: Callable[[int], FloatArray] | None) -> None:
        """The control loop of ``control_loop.run_impedance_ticks`` for any torque law, with
        ``OperationalSpaceController.torques`` (the operational law runs here)."""
        model, data, ids = self.model, self.data, self.ids
        current = self.osc_kinematics == "current"
        for tick in range(ticks):
            if goal_at is not None:
                self.controller.goal_pos = goal_at(tick)
            if current:
                mujoco.mj_step1(model, data)  # kinematics, Jacobian and bias forces of this state
                data.ctrl[ids.arm_ctrl] = self.controller.torques()
                mujoco.mj_step2(model, data)
                if self._control_substeps > 1:
                    mujoco.mj_step(model, data, nstep=self._control_substeps - 1)
            else:
                data.ctrl[ids.arm_ctrl] = self.controller.torques()
                mujoco.mj_step(model, data, nstep=self._control_substeps)
        if current:
            # What the observation, the reward and the next action's goal read: this state's.
            mujoco.mj_step1(model, data)

    def _warning_counts(self) -> list[int]:
        # One read of MuJoCo's count array (a struct per warning costs ten times as much).
        return self.data.warning.number[_WARNINGS].tolist()  # type: ignore[no-any-return]

    def _blew_up(self, before: list[int]) -> bool:
        """Whether the physics blew up since ``before`` (warning counts); if so, reset it."""
        model, data = self.model, self.data
        after = self._warning_counts()
        blown = after != before or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
        if blown:
            mujoco.mj_resetData(model, data)
            mujoco.mj_forward(model, data)
        return bool(blown)

    def grasp_and_lift(self) -> bool:
        """Close the fingers, lift the hand 0.15 m, and report whether the box rose 0.11 m.

        See ``occluded_grasp_env.grasp``. A blow-up during the lift returns False (and,
        when the env runs it at ``horizon``, that step reports ``physics_error``).
        """
        return self._grasp_and_lift().lifted

    def _grasp_and_lift(self) -> LiftOutcome:
        return run_grasp_and_lift(self.controller, self._simulate, self.ticks_per_step, self._rest_z())

    def _rest_z(self) -> float:
        """The box's resting height in this episode."""
        return float(self._episode["table_offset_z"] + 0.5 * self._object_size[2])

    def _box_lifted(self) -> bool:
        return box_lifted(self.data.xpos[self.ids.object_body, 2], self._rest_z())

    def _lifts_this_step(self) -> bool:
        """Whether the coming ``_finish_step`` ends the episode with grasp-and-lift."""
        return self.lift_at_end and self._steps + 1 == self.horizon

    # --- observation, reward, info -----------------------------------------------------------

    def _object_pose(self) -> FloatArray:
        data, ids = self.data, self.ids
        return np.concatenate((data.xpos[ids.object_body], data.xquat[ids.object_body]))

    def _observe(self) -> dict[str, FloatArray]:
        return observe(*self._poses(), self._goal, planar=self.controller.mapping != "osc6d")

    def _poses(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """What the observation is made of: hand position and quaternion, the box's pose, and
        the box's position and quaternion as perception reports them."""
        data, ids = self.data, self.ids
        obj = self._object_pose()
        seen_pos, seen_quat = self._noisy_object(obj)
        return data.xpos[ids.hand_body].copy(), data.xquat[ids.hand_body].copy(), obj, seen_pos, seen_quat

    def _noisy_object(self, obj: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The box pose as a noisy perception system would report it (real noise, quirk Q8)."""
        pos, quat = obj[:3].copy(), obj[3:].copy()
        sigma_pos, sigma_ori = self._episode["object_pos_noise"], self._episode["object_ori_noise"]
        if sigma_pos > 0.0:
            pos = pos + self.np_random.normal(0.0, sigma_pos, 3)
        if sigma_ori > 0.0:
            rotvec = self.np_random.normal(0.0, sigma_ori, 3)
            angle = float(np.linalg.norm(rotvec))
            if angle > 0.0:
                quat = quat_mul(axis_angle_quat(rotvec / angle, angle), quat)
        return pos, quat

    def _geometry(self) -> tuple[float, float]:
        """Bin floor height and far-wall inner x of this episode."""
        return (
            self._episode["table_offset_z"],
            self._episode["table_offset_x"] + BIN_INNER_HALF_X,
        )

    def _wall_counts(self) -> bool:
        """Whether this episode's penalty charges points beyond the far wall."""
        if self.wall_penalty is not None:
            return self.wall_penalty
        return WALL_PENALTY_BY_TYPE[self._current_type]

    def _evaluate(self, obs: Mapping[str, FloatArray]) -> tuple[float, dict[str, Any]]:
        """This state's reward and info (``compute_reward`` recomputes the reward from the info)."""
        floor_z, wall_x = self._geometry()
        reward, terms = evaluate(
            obs["achieved_goal"],
            obs["desired_goal"],
            self._object_pose(),
            np.float64(floor_z),
            np.float64(wall_x),
            np.bool_(self._wall_counts()),
            self.weights,
        )
        return float(reward), {**row(terms, ()), **self._episode_info()}

    def _episode_info(self) -> dict[str, Any]:
        """The info entries that stay the same through the episode (until a step fails)."""
        info: dict[str, Any] = {
            "object_size": self._object_size.copy(),
            "occlusion_type": np.int64(OCCLUSION_TYPES.index(self._current_type)),
            "physics_error": np.bool_(False),
        }
        if self.lift_at_end:
            info["lift_success"] = np.bool_(False)
        return info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """Reward of (relabelled) transitions, batched over any leading dimensions.

        ``info`` is the transitions' info: one dict, a dict of arrays, or a sequence of dicts.
        The geometry (box pose, floor height, wall x, whether the wall counts) comes from it,
        never from the env's state.
        """
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        if achieved.shape[-1:] != (7,) or desired.shape != achieved.shape:
            raise ValueError(
                f"goals must have the same shape (..., 7); got {achieved.shape} and {desired.shape}"
            )
        geometry = geometry_from_info(info, achieved.shape[:-1])
        return reward_terms(achieved, desired, **geometry, weights=self.weights)["reward"]

    def _update_target(self) -> None:
        """Move the see-through goal gripper onto the box (once per step; cosmetic)."""
        data, ids = self.data, self.ids
        obj = self._object_pose()
        pos = obj[:3] + _rotate(obj[3:], self._goal[:3])
        data.mocap_pos[ids.target_mocap] = pos
        data.mocap_quat[ids.target_mocap] = quat_mul(obj[3:], self._goal[3:])

    # --- rendering and lifecycle -------------------------------------------------------------

    def render(self) -> Any:
        """The current frame (or depth map) in ``render_mode``; it never changes the simulation."""
        if self.render_mode is None:
            raise ValueError(
                f"render() needs render_mode; create the env with render_mode=one of {list(RENDER_MODES)}"
            )
        model, data = self.model, self.data
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._render_data = mujoco.MjData(model)
            self._renderer = MujocoRenderer(
                model, self._render_data, width=self.width, height=self.height, camera_name=self.camera
            )
        # Draw a forwarded copy: mj_forward on the live data would refresh the quantities the
        # controller reads between steps, and a rendered episode would drift from an unrendered one.
        mujoco.mj_copyData(self._render_data, model, data)
        mujoco.mj_forward(model, self._render_data)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_render_data"] = None
        return state


#: Loose bounds: positions within this many metres of the origin (the arm reaches about 0.9 m).
POSITION_BOUND: Final = 5.0


def _observation_space(controller: str) -> spaces.Dict:
    """Finite bounds (quaternion parts within ±1, angles within ±π) so checkers see real limits."""
    pose_low = np.array([-POSITION_BOUND] * 3 + [-1.0] * 4)
    if controller == "osc6d":
        obs_low = np.tile(pose_low, 3)
    else:
        obs_low = np.tile([-POSITION_BOUND, -POSITION_BOUND, -math.pi], 3)

    def box(low: FloatArray) -> spaces.Box:
        return spaces.Box(low, -low, dtype=np.float64)

    return spaces.Dict(
        {"observation": box(obs_low), "achieved_goal": box(pose_low), "desired_goal": box(pose_low)}
    )


def _rotate(quat: FloatArray, vec: FloatArray) -> FloatArray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, vec, quat)
    return out


def _copy_obs(obs: Mapping[str, FloatArray]) -> dict[str, FloatArray]:
    return {key: value.copy() for key, value in obs.items()}


def _copy_info(info: Mapping[str, Any]) -> dict[str, Any]:
    """A copy the caller may keep or change (arrays included)."""
    return {key: (value.copy() if isinstance(value, np.ndarray) else value) for key, value in info.items()}
