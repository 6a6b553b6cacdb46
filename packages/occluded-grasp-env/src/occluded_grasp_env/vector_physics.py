"""The physics of one env step for many worlds at once: torque law batched, MuJoCo on threads.

Why: one env step of the fast preset is 50 torque updates of 2 physics steps each. A single env
pays Python's cost (about 20 µs) on every update; here one numpy evaluation of the law per
update covers a block of worlds. Each thread of the pool takes one block through the whole env
step (MuJoCo releases the GIL while it steps, so one thread's MuJoCo calls overlap another's
numpy work), and the threads meet once per env step.

The batched impedance law does, world by world, the same floating-point operations in the same
order as ``OperationalSpaceController.torques`` (numpy's stacked ``matmul`` calls the same BLAS
kernel per world as ``@`` does on one), so world i's physics is bit for bit a single env's
(``tests/test_vector.py`` holds it to that). Contact makes these dynamics chaotic: a relative
difference of 1e-15 in a torque grows to 1e-7 in the observation within 30 steps, so anything
less than bitwise equality would break parity with the single env.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from occluded_grasp_env.scene import _contiguous

if TYPE_CHECKING:
    from occluded_grasp_env.env import OccludedGraspEnv


class WorldStepper:
    """Runs the physics of one env step for a list of envs (the vector env's worlds)."""

    def __init__(self, num_threads: int) -> None:
        if not (isinstance(num_threads, int) and num_threads >= 1):
            raise ValueError(f"num_threads={num_threads!r} must be an int >= 1")
        self.num_threads = num_threads
        self._pool: ThreadPoolExecutor | None = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def step(self, envs: Sequence[OccludedGraspEnv]) -> list[bool]:
        """Simulate one env step of every env (their controllers hold the goals); per env,
        whether its physics blew up (then reset, as ``OccludedGraspEnv`` does)."""
        first = envs[0]
        same = all(
            e.ticks_per_step == first.ticks_per_step
            and e.control_substeps == first.control_substeps
            and e.osc_kinematics == first.osc_kinematics
            for e in envs
        )
        if not same:
            raise ValueError("all worlds must share the physics preset, control rate and osc_kinematics")
        if not all(env.controller.law == "impedance" for env in envs):
            # The operational-space law (matrix inverses per world): each world's own loop.
            return [env._simulate(env.ticks_per_step) for env in envs]
        before = [env._warning_counts() for env in envs]
        self._ticks_batched(envs)
        return [env._blew_up(counts) for env, counts in zip(envs, before, strict=True)]

    # --- the batched loop --------------------------------------------------------------------

    def _chunks(self, count: int) -> list[range]:
        size = math.ceil(count / min(self.num_threads, count))
        return [range(start, min(start + size, count)) for start in range(0, count, size)]

    def _run(self, work: list[range], job: Callable[[range], None]) -> None:
        """``job`` on every chunk of worlds: the first on this thread, the others on the pool's."""
        if len(work) > 1 and self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.num_threads - 1, thread_name_prefix="mujoco")
        futures = [self._pool.submit(job, chunk) for chunk in work[1:]] if self._pool else []
        job(work[0])
        for future in futures:
            future.result()

    def _ticks_batched(self, envs: Sequence[OccludedGraspEnv]) -> None:
        n = len(envs)
        models = [env.model for env in envs]
        datas = [env.data for env in envs]
        ids = [env.ids for env in envs]
        nv = models[0].nv
        if any(m.nv != nv for m in models):
            raise ValueError("all worlds must have the same number of dofs")
        site = [i.grip_site for i in ids]
        arm = ids[0].arm_dofs
        ctrl_index = [i.arm_ctrl for i in ids]
        current = envs[0].osc_kinematics == "current"
        extra = envs[0].control_substeps - 1
        ticks = envs[0].ticks_per_step
        controllers = [env.controller for env in envs]
        goal_pos = np.stack([c.goal_pos for c in controllers])
        goal_rot = np.stack([c.goal_rot for c in controllers])
        kp = np.stack([c._kp for c in controllers])
        kd = np.stack([c._kd for c in controllers])
        low = np.stack([i.arm_ctrl_low for i in ids])
        high = np.stack([i.arm_ctrl_high for i in ids])
        jac = np.zeros((n, 6, nv))
        torques = np.zeros((n, 7))
        # A slice gives a view to write through (a fancy index would write into a copy).
        ctrl_views = [
            d.ctrl[_contiguous([int(a) for a in c])] for d, c in zip(datas, ctrl_index, strict=True)
        ]
        # Per world, everything a tick passes to MuJoCo, bound once: the loop then only calls.
        calls = [
            (models[w], datas[w], ctrl_views[w], torques[w], jac[w, :3], jac[w, 3:], site[w])
            for w in range(n)
        ]
        step1, step2, step, jac_site = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step, mujoco.mj_jacSite

        def simulate(chunk: range) -> None:
            """The whole env step of a contiguous block of worlds. One pool task per block and
            step: a thread's numpy work (which holds the GIL) overlaps the other threads' MuJoCo
            calls (which release it), and the threads meet once per env step, not per update."""
            rows = slice(chunk.start, chunk.stop)
            state = _StateGather(datas[rows], site[rows], arm, nv)
            law = (jac[rows], goal_pos[rows], goal_rot[rows], kp[rows], kd[rows], low[rows], high[rows])
            block_torques = torques[rows]
            block = calls[rows]
            # As OccludedGraspEnv._simulate: with "current" kinematics each update reads
            # mj_step1's results for the state it acts on, and the step ends with one more
            # mj_step1 (what the observation reads); the last Jacobian is not used.
            for model, data, _, _, jac_pos, jac_rot, world_site in block:
                if current:
                    step1(model, data)
                jac_site(model, data, jac_pos, jac_rot, world_site)
            for _ in range(ticks):
                block_torques[:] = _impedance_torques(state.gather(), arm, *law)
                if current:
                    for model, data, ctrl, tau, jac_pos, jac_rot, world_site in block:
                        ctrl[:] = tau
                        step2(model, data)
                        if extra:
                            step(model, data, extra)
                        step1(model, data)
                        jac_site(model, data, jac_pos, jac_rot, world_site)
                else:
                    for model, data, ctrl, tau, jac_pos, jac_rot, world_site in block:
                        ctrl[:] = tau
                        step(model, data, extra + 1)
                        jac_site(model, data, jac_pos, jac_rot, world_site)

        self._run(self._chunks(n), simulate)


class _StateGather:
    """What the torque law reads of every world, copied into one preallocated array per update.

    One ``np.concatenate`` of all the worlds' views costs a third of four ``np.stack`` calls;
    the law then reads column blocks of it (views)."""

    def __init__(self, datas: Sequence[mujoco.MjData], site: Sequence[int], arm: slice, nv: int) -> None:
        self._views = [
            view
            for d, s in zip(datas, site, strict=True)
            for view in (d.site_xpos[s], d.site_xmat[s], d.qvel, d.qfrc_bias[arm])
        ]
        n_arm = arm.stop - arm.start
        self._flat = np.empty(len(datas) * (12 + nv + n_arm))
        table = self._flat.reshape(len(datas), -1)
        self._state = (
            table[:, :3],
            table[:, 3:12].reshape(-1, 3, 3),
            table[:, 12 : 12 + nv],
            table[:, 12 + nv :],
        )

    def gather(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        np.concatenate(self._views, out=self._flat)
        return self._state


_VEE_PLUS = np.array([7, 2, 3])
_VEE_MINUS = np.array([5, 6, 1])


def _impedance_torques(
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    arm: slice,
    jac: np.ndarray,
    goal_pos: np.ndarray,
    goal_rot: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
) -> np.ndarray:
    """``OperationalSpaceController.torques`` (impedance law) for every world, bit for bit."""
    pos, rot, qvel, bias = state
    error = np.empty((len(pos), 6))
    error[:, :3] = goal_pos - pos
    # orientation_error's vee of A − Aᵀ (A = G Rᵀ): A[2,1] − A[1,2], A[0,2] − A[2,0], A[1,0] − A[0,1].
    a = np.matmul(goal_rot, rot.transpose(0, 2, 1)).reshape(-1, 9)
    np.subtract(a[:, _VEE_PLUS], a[:, _VEE_MINUS], out=error[:, 3:])
    error[:, 3:] *= 0.5
    wrench = kp * error - kd * np.matmul(jac, qvel[:, :, None])[:, :, 0]
    tau = np.matmul(jac[:, :, arm].transpose(0, 2, 1), wrench[:, :, None])[:, :, 0]
    tau += bias
    result: np.ndarray = np.minimum(np.maximum(tau, low), high)
    return result
