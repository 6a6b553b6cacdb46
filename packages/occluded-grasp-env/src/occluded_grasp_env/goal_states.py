"""States in which the goal grasp is already held: the seeds of a reverse curriculum.

Why: a Ground learner succeeds only after tipping the box past about 40° against the far wall
and getting the lower finger under it, and most runs never once reach that, so they never see
a success to learn from. Starting some training episodes from states near the solved one (the
reverse curriculum of Florensa et al. 2017) puts successes in the replay buffer from the first
episodes; the start-state archive (``curriculum.RestartFromVisited``) then spreads the restarts
over the states the learner reaches from there.

A goal state is made without any action sequence: the box is placed leaning on the far wall at a
given tilt, the arm is put at the inverse-kinematics solution of the episode's goal grasp on it
(joint limits and the controller's margin respected, from the start posture), and the env's own
physics lets the box settle onto the lower finger for a few steps while the controller holds the
hand. From 45° to 70° of placed tilt this ends in a success on ``-v1`` (the box settles about 6°
lower). Evaluation never starts from these states.

Side (and None) goal states are made the same way with the box flat on the floor, slid
``SIDE_GOAL_GAPS_M`` away from the far wall: the Side learner has to pull the box out from the
wall before the top grasp fits, and until its first success it has no success to learn from
either. From 7 cm on the grasp's finger and hand are clear of the wall on ``-v1``.

``goal_snapshots`` makes either kind, as the env's task needs.

``walked_goal_snapshots`` adds states *near* the solved one, as Florensa et al. grow their start
set: a few uniformly random actions from each goal state, so the hand has left the grasp (the
box resting on the finger, sliding off it or fallen back) and has to find it again. Why: a learner
can settle in pressing a finger on the tipped box's face a few centimetres from the grasp, and
from there only backing away leads to it; restarts at the grasp itself never show that.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Final

import mujoco
import numpy as np

from occluded_grasp_env.controllers import orientation_error
from occluded_grasp_env.env import INITIAL_JOINTS, OccludedGraspEnv
from occluded_grasp_env.goals import GRIP_SITE_OFFSET
from occluded_grasp_env.rotations import FloatArray, compose_pose, quat_rotate
from occluded_grasp_env.snapshots import EpisodeSnapshot

IK_ITERATIONS: Final = 800
IK_DAMPING: Final = 1e-3
#: Placed tilts whose settled grasp is a success (see the module docstring).
GOAL_TILTS_DEG: Final = (45.0, 70.0)
#: Gaps (m) between the slid box's far face and the wall in Side goal states: from where the
#: goal grasp's hand clears the wall (6 cm; 7 cm leaves a centimetre) to 3 cm beyond that.
SIDE_GOAL_GAPS_M: Final = (0.07, 0.10)
#: Env steps with zero action that let the placed box come to rest on the finger.
SETTLE_STEPS: Final = 5
#: Seed of the random actions of ``walked_goal_snapshots`` (its own stream, so the walks are the
#: same in every run).
WALK_SEED: Final = 0x3A1C
#: Reset seeds of the episodes goal states are made in: disjoint from training (collector
#: seeds), evaluation (1,000,000 + i, 2,000,000 + i) and the probes (3,000,000 + i).
GOAL_STATE_SEED_BASE: Final = 4_000_000


def leaning_box_pose(tilt: float, half: FloatArray, wall_x: float, floor_z: float) -> FloatArray:
    """Box pose (pos, quat wxyz) tipped ``tilt`` rad about y, near edge up, far top edge on the wall."""
    cx = wall_x - (half[0] * math.cos(tilt) + half[2] * math.sin(tilt))
    cz = floor_z + half[0] * math.sin(tilt) + half[2] * math.cos(tilt)
    return np.array([cx, 0.0, cz, math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])


def goal_grip_pose(box: FloatArray, goal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """World grip-site position and rotation matrix of the goal hand pose ``goal`` on ``box``."""
    hand_pos, hand_quat = compose_pose(box[:3], box[3:], goal[:3], goal[3:])
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, hand_quat)
    site = hand_pos + GRIP_SITE_OFFSET * quat_rotate(hand_quat, (0.0, 0.0, 1.0))
    return site, rot.reshape(3, 3)


def clamped_ik(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    arm_qpos: np.ndarray,
    arm_dofs: slice,
    site_id: int,
    target: tuple[FloatArray, FloatArray],
    limits: tuple[FloatArray, FloatArray],
) -> tuple[FloatArray, float, float]:
    """Damped least squares from the start posture, the joints clamped to ``limits`` each step.

    Kinematics only (``data`` is scratch). Returns the joints and the remaining position (m) and
    rotation (rad) errors.
    """
    pos_goal, rot_goal = target
    data.qpos[arm_qpos] = INITIAL_JOINTS
    jac_pos, jac_rot = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    error = np.zeros(6)
    for _ in range(IK_ITERATIONS):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.site_xmat[site_id].reshape(3, 3)
        error[:3] = pos_goal - data.site_xpos[site_id]
        error[3:] = orientation_error(rot_goal, rot)  # the controller's own error, |e| = sin(angle)
        mujoco.mj_jacSite(model, data, jac_pos, jac_rot, site_id)
        jac = np.vstack((jac_pos, jac_rot))[:, arm_dofs]
        step = jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING * np.eye(6), error)
        data.qpos[arm_qpos] = np.clip(data.qpos[arm_qpos] + 0.5 * step, *limits)
    rot_err = math.asin(min(1.0, float(np.linalg.norm(error[3:]))))
    return data.qpos[arm_qpos].copy(), float(np.linalg.norm(error[:3])), rot_err


def place_goal_grasp(
    env: OccludedGraspEnv,
    reset: tuple[dict[str, FloatArray], dict[str, Any]],
    tilt: float,
    *,
    margin: float = 0.1,
) -> None:
    """Put the episode's box leaning on the wall at ``tilt`` rad and the arm at its goal grasp
    (inverse kinematics within ``margin`` of the joint limits); the controller then holds the
    hand where it is. ``reset`` is what the episode's ``reset()`` returned; it must be Ground's."""
    if env.occlusion_type != "ground":
        raise ValueError(f"goal grasps are placed on Ground episodes; this one is {env.occlusion_type!r}")
    obs, info = reset
    half = 0.5 * np.asarray(info["object_size"], dtype=np.float64)
    # 1 mm off the wall and floor, so the box starts free of contact and drops into place.
    box = leaning_box_pose(tilt, half, float(info["wall_x"]) - 0.001, float(info["floor_z"]) + 0.001)
    _place_box_and_arm(env, box, np.asarray(obs["desired_goal"], dtype=np.float64), margin)


def place_side_goal_grasp(
    env: OccludedGraspEnv,
    reset: tuple[dict[str, FloatArray], dict[str, Any]],
    gap: float,
    *,
    margin: float = 0.1,
) -> None:
    """Slide the episode's box (as it lies at the start) until its far face is ``gap`` m from
    the far wall and put the arm at its goal grasp, as ``place_goal_grasp`` does. ``reset`` is
    what a Side or None episode's ``reset()`` returned."""
    if env.occlusion_type not in ("side", "none"):
        raise ValueError(
            f"side goal grasps are placed on Side or None episodes; this one is {env.occlusion_type!r}"
        )
    obs, info = reset
    box = np.asarray(info["object_pose"], dtype=np.float64).copy()
    box[0] = float(info["wall_x"]) - gap - 0.5 * float(info["object_size"][0])
    _place_box_and_arm(env, box, np.asarray(obs["desired_goal"], dtype=np.float64), margin)


def _place_box_and_arm(env: OccludedGraspEnv, box: FloatArray, goal: FloatArray, margin: float) -> None:
    """Set the box to ``box`` (pose, wxyz), the arm to the IK solution of ``goal`` on it, and
    let the controller hold the hand there."""
    model, data, ids = env.model, env.data, env.ids
    target = goal_grip_pose(box, goal)
    limits = (ids.arm_joint_low + margin, ids.arm_joint_high - margin)
    scratch = mujoco.MjData(model)
    joints, _, _ = clamped_ik(model, scratch, ids.arm_qpos, ids.arm_dofs, ids.grip_site, target, limits)
    data.qpos[ids.arm_qpos] = joints
    data.qpos[ids.object_qpos : ids.object_qpos + 7] = box
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    env.controller.hold_current_pose()


def goal_snapshots(env: OccludedGraspEnv, count: int) -> list[tuple[EpisodeSnapshot, FloatArray]]:
    """``count`` settled goal-grasp states of the env's task: Ground's (``ground_goal_snapshots``)
    where the env has Ground episodes (Mixed included), else Side's (``side_goal_snapshots``)."""
    if "ground" in env.occlusion_types:
        return ground_goal_snapshots(env, count)
    return side_goal_snapshots(env, count)


def ground_goal_snapshots(env: OccludedGraspEnv, count: int) -> list[tuple[EpisodeSnapshot, FloatArray]]:
    """``count`` settled goal-grasp states, the placed tilts spread evenly over ``GOAL_TILTS_DEG``,
    each with the position the box began its episode at (as the start-state archive keeps them).

    Each is made in a fresh Ground episode (reset seed ``GOAL_STATE_SEED_BASE + i``, so the
    episode's drawn parameters vary as in training) and kept only if the env reports a success
    after settling; raises ``ValueError`` if none does (e.g. a box or arm this does not fit).
    The env is left mid-episode: reset it before use.
    """
    if "ground" not in env.occlusion_types:
        raise ValueError(f"goal states need Ground episodes; this env has {list(env.occlusion_types)}")
    low, high = GOAL_TILTS_DEG

    def place_at_degrees(env: OccludedGraspEnv, reset: Any, tilt_deg: float) -> None:
        place_goal_grasp(env, reset, math.radians(tilt_deg))

    return _settled_goals(env, "ground", _spread(low, high, count), place_at_degrees, unit="° of tilt")


def side_goal_snapshots(env: OccludedGraspEnv, count: int) -> list[tuple[EpisodeSnapshot, FloatArray]]:
    """``count`` settled Side (or None) goal-grasp states, the box's gaps to the wall spread
    evenly over ``SIDE_GOAL_GAPS_M``; otherwise as ``ground_goal_snapshots``."""
    kinds = [kind for kind in ("side", "none") if kind in env.occlusion_types]
    if not kinds:
        raise ValueError(
            f"side goal states need Side or None episodes; this env has {list(env.occlusion_types)}"
        )
    gaps = _spread(*SIDE_GOAL_GAPS_M, count)
    return _settled_goals(env, kinds[0], gaps, place_side_goal_grasp, unit="m of gap")


def _spread(low: float, high: float, count: int) -> FloatArray:
    if count < 1:
        raise ValueError(f"count={count!r} must be >= 1")
    return np.linspace(low, high, count) if count > 1 else np.array([0.5 * (low + high)])


def _settled_goals(
    env: OccludedGraspEnv,
    kind: str,
    placements: FloatArray,
    place: Callable[..., None],
    unit: str,
) -> list[tuple[EpisodeSnapshot, FloatArray]]:
    """One goal state per placement value (each in a fresh ``kind`` episode, settled for
    ``SETTLE_STEPS``), kept where the env reports a success."""
    snapshots: list[tuple[EpisodeSnapshot, FloatArray]] = []
    zero = np.zeros(env.action_space.shape)
    for i, value in enumerate(placements):
        reset = env.reset(seed=GOAL_STATE_SEED_BASE + i, options={"occlusion_type": kind})
        origin = np.array(reset[1]["object_pose"][:3], dtype=np.float64)
        place(env, reset, float(value))
        for _ in range(SETTLE_STEPS):
            _, _, _, _, info = env.step(zero)
        if bool(info["is_success"]):
            snapshots.append((env.snapshot(), origin))
    if not snapshots:
        raise ValueError(
            f"none of the {len(placements)} {kind} goal grasps placed at {placements.tolist()} "
            f"({unit}) settled into a success"
        )
    return snapshots


def walked_goal_snapshots(
    env: OccludedGraspEnv,
    goal_states: list[tuple[EpisodeSnapshot, FloatArray]],
    walks: int,
    max_steps: int,
) -> list[tuple[EpisodeSnapshot, FloatArray]]:
    """``walks`` states per goal state, each where 1 to ``max_steps`` uniformly random actions
    (the count drawn uniformly too) took the settled grasp, with the goal state's origin.

    A walk whose physics fails is dropped. The random stream is fixed (``WALK_SEED``), so the
    same goal states give the same walked states. The env is left mid-episode: reset it before use.
    """
    if walks < 1 or max_steps < 1:
        raise ValueError(f"walks={walks!r} and max_steps={max_steps!r} must be >= 1")
    rng = np.random.default_rng(WALK_SEED)
    low, high = env.action_space.low, env.action_space.high
    walked: list[tuple[EpisodeSnapshot, FloatArray]] = []
    for snapshot, origin in goal_states:
        for _ in range(walks):
            env.reset(options={"start_from": snapshot})
            for _ in range(int(rng.integers(1, max_steps + 1))):
                if env.step(rng.uniform(low, high))[4]["physics_error"]:
                    break
            else:
                walked.append((env.snapshot(), origin))
    return walked
