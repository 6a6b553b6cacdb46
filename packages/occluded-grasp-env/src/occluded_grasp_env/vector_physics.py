"""The physics of one env step for many worlds at once: MuJoCo's batch on its thread pool, the
torque law batched in numpy.

Why: one env step of the fast preset is 50 torque updates of 2 physics steps each. A single env
pays Python's cost on every update and world; here each update is one numpy evaluation of the
law for all worlds and one call of ``mujoco.batch.Batch.step``, which steps every world on
MuJoCo's own thread pool with the GIL released for the whole batch. (Threads of our own, each
calling MuJoCo per world, scaled 1.4× on two cores: every short call handed the GIL over.)

Bitwise parity with the single env (``tests/test_vector.py`` holds it to that): the batch is a
loop of ``mj_step`` per world, bit for bit; the batched impedance law does, world by world, the
floating-point operations of ``OperationalSpaceController.torques`` in the same order (numpy's
stacked ``matmul`` calls the same BLAS kernel per world as ``@`` on one); the grip-site Jacobian
is ``mj_jac``'s arithmetic on the batch's ``cdof`` and ``subtree_com`` (``Batch.jac`` would run
the kinematics again per world and update). Contact makes these dynamics chaotic: a relative
difference of 1e-15 in a torque grows to 1e-7 in the observation within 30 steps, so anything
less than bitwise equality would break parity.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from mujoco import batch as mujoco_batch

from occluded_grasp_env.grasp import LIFT_PHASE_STEPS, LiftOutcome, begin_lift, lift_phases
from occluded_grasp_env.scene import _contiguous

if TYPE_CHECKING:
    from occluded_grasp_env.env import OccludedGraspEnv

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_VEL = mujoco.mjtStage.mjSTAGE_VEL
_NONE = mujoco.mjtStage.mjSTAGE_NONE
#: What the torque law reads, per world (the Jacobian's inputs included).
_LAW_INPUTS = ("site_xpos", "site_xmat", "qvel", "qfrc_bias", "cdof", "subtree_com")


class WorldStepper:
    """The physics of the vector env's worlds: env steps and grasp-and-lifts, batched; world i
    is simulation i of one MuJoCo batch."""

    def __init__(self, num_threads: int) -> None:
        if not (isinstance(num_threads, int) and num_threads >= 1):
            raise ValueError(f"num_threads={num_threads!r} must be an int >= 1")
        self.num_threads = num_threads
        self._batch: mujoco_batch.Batch | None = None

    def close(self) -> None:
        self._batch = None

    def step(self, envs: Sequence[OccludedGraspEnv]) -> list[bool]:
        """Simulate one env step of every env (their controllers hold the goals); per env,
        whether its physics blew up (then reset, as ``OccludedGraspEnv`` does)."""
        return self.simulate(envs, envs[0].ticks_per_step)

    def grasp_and_lift(self, envs: Sequence[OccludedGraspEnv], worlds: Sequence[int]) -> list[LiftOutcome]:
        """``OccludedGraspEnv.grasp_and_lift`` for the worlds ``worlds`` of ``envs``, batched:
        each phase of the lift is one batched simulation of the worlds still lifting."""
        phases = {w: lift_phases(begin_lift(envs[w].controller), envs[w].ticks_per_step) for w in worlds}
        failed: set[int] = set()
        for k in range(len(LIFT_PHASE_STEPS)):
            lifting = [w for w in worlds if w not in failed]
            if not lifting:
                break
            count = phases[lifting[0]][k][0]
            errors = self.simulate(envs, count, [phases[w][k][1] for w in lifting], only=lifting)
            failed.update(w for w, error in zip(lifting, errors, strict=True) if error)
        return [
            LiftOutcome(lifted=False, physics_error=True)
            if w in failed
            else LiftOutcome(lifted=envs[w]._box_lifted(), physics_error=False)
            for w in worlds
        ]

    def simulate(
        self,
        envs: Sequence[OccludedGraspEnv],
        ticks: int,
        goals: Sequence[Callable[[int], np.ndarray]] | None = None,
        only: Sequence[int] | None = None,
    ) -> list[bool]:
        """``OccludedGraspEnv._simulate(ticks, goal_at)`` for the worlds ``only`` of ``envs`` (all
        by default), with ``goals[k](tick)`` the goal position of the k-th of them at each tick
        (default: their controllers' goals, held); per simulated world, whether it blew up."""
        chosen = list(range(len(envs))) if only is None else list(only)
        worlds = [envs[w] for w in chosen]
        first = worlds[0]
        same = all(
            e.ticks_per_step == first.ticks_per_step
            and e.control_substeps == first.control_substeps
            and e.osc_kinematics == first.osc_kinematics
            for e in worlds
        )
        if not same:
            raise ValueError("all worlds must share the physics preset, control rate and osc_kinematics")
        if goals is not None and len(goals) != len(worlds):
            raise ValueError(f"{len(goals)} goal schedules for {len(worlds)} worlds")
        if not all(env.controller.law == "impedance" for env in worlds):
            # The operational-space law (matrix inverses per world): each world's own loop.
            return [env._simulate(ticks, None if goals is None else goals[k]) for k, env in enumerate(worlds)]
        before = [env._warning_counts() for env in worlds]
        self._ticks_batched(envs, chosen, ticks, goals)
        return [env._blew_up(counts) for env, counts in zip(worlds, before, strict=True)]

    def _batch_for(self, models: list[mujoco.MjModel]) -> mujoco_batch.Batch:
        """The batch, one persistent simulation per world, running on the worlds' own models
        (their box sizes and masses differ; the layout is the scene's)."""
        if self._batch is None or self._batch.nsim != len(models):
            self._batch = mujoco_batch.Batch(models[0], len(models), self.num_threads, persistent=True)
            for name in _LAW_INPUTS:
                self._batch.bind(name)
        # Cheap (microseconds), and a reset may have recompiled or re-massed any world's model.
        self._batch.set_models(models)
        return self._batch

    def _ticks_batched(
        self,
        envs: Sequence[OccludedGraspEnv],
        chosen: list[int],
        ticks: int,
        goals: Sequence[Callable[[int], np.ndarray]] | None,
    ) -> None:
        ids = envs[0].ids
        if any(env.ids.grip_site != ids.grip_site or env.ids.arm_dofs != ids.arm_dofs for env in envs):
            raise ValueError("all worlds must share the scene's layout")
        if any(not np.array_equal(env.ids.arm_ctrl, ids.arm_ctrl) for env in envs):
            raise ValueError("all worlds must share the scene's layout")
        # Simulation i of the batch is world i; a subset steps through MuJoCo's ids (the rows
        # of the bound arrays are then picked by index: copies, read once per update).
        batch = self._batch_for([env.model for env in envs])
        every = chosen == list(range(len(envs)))
        rows: slice | np.ndarray = slice(None) if every else np.array(chosen)
        sims = None if every else rows
        worlds = [envs[w] for w in chosen]
        for w, env in zip(chosen, worlds, strict=True):
            mujoco.mj_getState(env.model, env.data, batch.state[w], _STATE)
        jacobian = _SiteJacobian(envs[0].model, ids.grip_site, len(worlds))
        controllers = [env.controller for env in worlds]
        law = _ImpedanceLaw(
            arm=ids.arm_dofs,
            goal_pos=np.stack([c.goal_pos for c in controllers]),
            goal_rot=np.stack([c.goal_rot for c in controllers]),
            kp=np.stack([c._kp for c in controllers]),
            kd=np.stack([c._kd for c in controllers]),
            low=np.stack([env.ids.arm_ctrl_low for env in worlds]),
            high=np.stack([env.ids.arm_ctrl_high for env in worlds]),
        )
        ctrl = batch.bind("ctrl")
        live = [batch.bind(name) for name in _LAW_INPUTS]
        arm_ctrl = _contiguous([int(a) for a in ids.arm_ctrl])  # basic indexing: cheaper than a fancy index
        site = ids.grip_site
        substeps = envs[0].control_substeps
        if envs[0].osc_kinematics == "current":
            # As OccludedGraspEnv._simulate: each update reads the kinematics of the state it
            # acts on (mj_step1's, here the batch's velocity stage, which its next step continues
            # from), and the simulation ends with that stage at the final state, what the
            # observation reads.
            batch.forward(ids=sims, stage=_VEL)
            source: Sequence[np.ndarray] = [array[rows] for array in live]
            stage = _VEL
        else:
            # "previous" kinematics: the first update reads what the worlds' last mj_step left
            # (one substep behind), which only their own MjData hold; later ones the batch's.
            source = [np.stack([getattr(env.data, name) for env in worlds]) for name in _LAW_INPUTS]
            stage = _NONE
        for tick in range(ticks):
            if goals is not None:
                law.goal_pos = np.stack([goal_at(tick) for goal_at in goals])
            xpos, xmat, qvel, bias, cdof, subtree_com = source
            pos = xpos[:, site]
            jac = jacobian(pos, cdof, subtree_com)
            ctrl[rows, arm_ctrl] = law(pos, xmat[:, site].reshape(-1, 3, 3), qvel, bias, jac)
            batch.step(ids=sims, nstep=substeps, stage=stage)
            # Bound once: live arrays the batch refreshes after every call.
            source = live if every else [array[rows] for array in live]
        for w, env in zip(chosen, worlds, strict=True):
            batch.get_data(w, env.data)
        for controller, goal in zip(controllers, law.goal_pos, strict=True):
            if goals is not None:  # as _simulate leaves it: the last tick's goal
                controller.goal_pos = goal.copy()


class _SiteJacobian:
    """``mj_jacSite`` of one site for every world, as ``mj_jac`` computes it: per dof of the
    site's body chain, rotation = cdof's angular part, translation = its linear part plus
    angular × (site − subtree com of the chain's root)."""

    def __init__(self, model: mujoco.MjModel, site: int, worlds: int) -> None:
        body = int(model.site_bodyid[site])
        self._root = int(model.body_rootid[body])
        while body and not model.body_dofnum[body]:
            body = int(model.body_parentid[body])
        chain = []
        dof = int(model.body_dofadr[body] + model.body_dofnum[body] - 1) if body else -1
        while dof >= 0:
            chain.append(dof)
            dof = int(model.dof_parentid[dof])
        chain.sort()
        # A slice where the chain is contiguous (the arm's): it writes without fancy indexing.
        contiguous = chain == list(range(chain[0], chain[0] + len(chain))) if chain else False
        self._chain: slice | np.ndarray = (
            slice(chain[0], chain[-1] + 1) if contiguous else np.array(chain, dtype=int)
        )
        self._jac = np.zeros((worlds, 6, model.nv))  # off the chain, zero for good

    def __call__(self, point: np.ndarray, cdof: np.ndarray, subtree_com: np.ndarray) -> np.ndarray:
        """(worlds, 6, nv): translation rows, then rotation rows; zero off the chain."""
        offset = point - subtree_com[:, self._root]
        motion = cdof[:, self._chain]
        ang = motion[:, :, :3]
        # mju_cross(ang, offset) = (a1 o2 − a2 o1, a2 o0 − a0 o2, a0 o1 − a1 o0), then mj_jac's
        # sum with the linear part, in that order.
        cross = ang[:, :, _NEXT] * offset[:, None, _AFTER] - ang[:, :, _AFTER] * offset[:, None, _NEXT]
        self._jac[:, :3, self._chain] = (motion[:, :, 3:] + cross).transpose(0, 2, 1)
        self._jac[:, 3:, self._chain] = ang.transpose(0, 2, 1)
        return self._jac


_NEXT = np.array([1, 2, 0])
_AFTER = np.array([2, 0, 1])
_VEE_PLUS = np.array([7, 2, 3])
_VEE_MINUS = np.array([5, 6, 1])


class _ImpedanceLaw:
    """``OperationalSpaceController.torques`` (impedance law) for every world, bit for bit."""

    def __init__(
        self,
        *,
        arm: slice,
        goal_pos: np.ndarray,
        goal_rot: np.ndarray,
        kp: np.ndarray,
        kd: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
    ) -> None:
        self.arm, self.goal_pos, self.goal_rot = arm, goal_pos, goal_rot
        self.kp, self.kd, self.low, self.high = kp, kd, low, high

    def __call__(
        self, pos: np.ndarray, rot: np.ndarray, qvel: np.ndarray, bias: np.ndarray, jac: np.ndarray
    ) -> np.ndarray:
        error = np.empty((len(pos), 6))
        error[:, :3] = self.goal_pos - pos
        # orientation_error's vee of A − Aᵀ (A = G Rᵀ): A[2,1] − A[1,2], A[0,2] − A[2,0], A[1,0] − A[0,1].
        a = np.matmul(self.goal_rot, rot.transpose(0, 2, 1)).reshape(-1, 9)
        np.subtract(a[:, _VEE_PLUS], a[:, _VEE_MINUS], out=error[:, 3:])
        error[:, 3:] *= 0.5
        wrench = self.kp * error - self.kd * np.matmul(jac, qvel[:, :, None])[:, :, 0]
        tau = np.matmul(jac[:, :, self.arm].transpose(0, 2, 1), wrench[:, :, None])[:, :, 0]
        tau += bias[:, self.arm]
        result: np.ndarray = np.minimum(np.maximum(tau, self.low), self.high)
        return result
