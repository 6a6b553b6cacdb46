"""The impedance law's control loop in machine code: torque update, physics substeps, repeat.

Why: one env step is 50 torque updates (fast preset) of ``τ = Jᵀ [kp e − kd J q̇] + bias``,
each followed by MuJoCo substeps. Written in numpy, an update costs about as much Python
(``mj_jacSite``, a dozen small array operations, the calls into MuJoCo) as its physics. Here
the whole loop is compiled with numba and calls MuJoCo's C API directly (the library the
``mujoco`` package loads), so an env step costs its physics and nothing else, and it runs
without the GIL: the vector env steps its worlds on a thread pool of its own.

``OperationalSpaceController.torques`` remains the readable definition of the law (and the
only implementation of the ``operational`` one); ``tests/test_control_loop.py`` holds this loop
to it. The arithmetic is the same formula in a fixed order, not numpy's BLAS calls, so results
agree with ``torques()`` to rounding, and the single env and every world of the vector env run
this same code: they agree bit for bit.
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import TYPE_CHECKING, Any

import llvmlite.binding
import mujoco
import numba
import numpy as np
from numba import types

from occluded_grasp_env.rotations import FloatArray

if TYPE_CHECKING:
    from occluded_grasp_env.controllers import OperationalSpaceController
    from occluded_grasp_env.scene import SceneIds


def _mujoco_library() -> ctypes.CDLL:
    """The MuJoCo shared library the ``mujoco`` package has loaded (the same instance: opening
    a loaded library again returns its handle)."""
    folder = os.path.dirname(mujoco.__file__)
    patterns = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
    found = sorted(path for pattern in patterns for path in glob.glob(os.path.join(folder, pattern)))
    if not found:
        raise RuntimeError(f"no MuJoCo shared library ({', '.join(patterns)}) in {folder}")
    return ctypes.CDLL(found[0])


_LIBRARY = _mujoco_library()
# The C functions are linked by name (not baked in as addresses), so that numba can cache the
# compiled loop on disk and reuse it in a process where the library sits elsewhere.
_MODEL_DATA = types.void(types.uint64, types.uint64)
for _name in ("mj_step", "mj_step1", "mj_step2", "mj_jacSite"):
    llvmlite.binding.add_symbol(_name, ctypes.cast(getattr(_LIBRARY, _name), ctypes.c_void_p).value)
_mj_step: Any = types.ExternalFunction("mj_step", _MODEL_DATA)
_mj_step1: Any = types.ExternalFunction("mj_step1", _MODEL_DATA)
_mj_step2: Any = types.ExternalFunction("mj_step2", _MODEL_DATA)
_mj_jac_site: Any = types.ExternalFunction(
    "mj_jacSite", types.void(types.uint64, types.uint64, types.uint64, types.uint64, types.intc)
)


def run_impedance_ticks(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    ids: SceneIds,
    controller: OperationalSpaceController,
    goals: FloatArray,
    substeps: int,
    current: bool,
    torque_log: FloatArray | None = None,
) -> None:
    """Run ``len(goals)`` control periods: the impedance law towards ``goals[t]`` (grip-site
    positions; the controller's goal rotation is held), then ``substeps`` physics steps.

    ``current``: each update reads the kinematics of the state it acts on (``mj_step1``, law,
    ``mj_step2``; the loop ends with ``mj_step1`` at the final state), else those MuJoCo left
    from the last physics step. ``torque_log``, if given, receives each update's arm torques
    (``(len(goals), 7)``; benchmarks replay them).
    """
    ticks = len(goals)
    arm = ids.arm_dofs
    log = np.empty((0, arm.stop - arm.start)) if torque_log is None else torque_log
    if log.shape[0] not in (0, ticks):
        raise ValueError(f"torque_log has {log.shape[0]} rows, expected {ticks}")
    _impedance_ticks(
        model._address,
        data._address,
        int(ids.grip_site),
        int(arm.start),
        int(arm.stop),
        np.ascontiguousarray(ids.arm_ctrl, dtype=np.int64),
        np.ascontiguousarray(goals, dtype=np.float64),
        np.ascontiguousarray(controller.goal_rot, dtype=np.float64),
        controller._kp,
        controller._kd,
        ids.arm_ctrl_low,
        ids.arm_ctrl_high,
        data.site_xpos,
        data.site_xmat,
        data.qvel,
        data.qfrc_bias,
        data.ctrl,
        np.empty((6, model.nv)),
        int(substeps),
        bool(current),
        log,
    )


@numba.njit(nogil=True, cache=True)
def _impedance_ticks(
    model: int,
    data: int,
    site: int,
    arm_start: int,
    arm_stop: int,
    arm_ctrl: Any,
    goals: Any,
    goal_rot: Any,
    kp: Any,
    kd: Any,
    low: Any,
    high: Any,
    site_xpos: Any,
    site_xmat: Any,
    qvel: Any,
    qfrc_bias: Any,
    ctrl: Any,
    jac: Any,
    substeps: int,
    current: bool,
    torque_log: Any,
) -> None:
    # The arrays are views of the MjData at ``data``: what MuJoCo writes, the law reads.
    nv = qvel.shape[0]
    jacp = jac.ctypes.data
    jacr = jacp + 3 * nv * 8
    error = np.empty(6)
    rot_error = np.empty((3, 3))
    wrench = np.empty(6)
    for tick in range(goals.shape[0]):
        if current:
            _mj_step1(model, data)
        _mj_jac_site(model, data, jacp, jacr, site)
        for i in range(3):
            error[i] = goals[tick, i] - site_xpos[site, i]
        # orientation_error: the vee of A − Aᵀ with A = G Rᵀ (site_xmat is R, row-major).
        for i in range(3):
            for j in range(3):
                total = 0.0
                for k in range(3):
                    total += goal_rot[i, k] * site_xmat[site, 3 * j + k]
                rot_error[i, j] = total
        error[3] = 0.5 * (rot_error[2, 1] - rot_error[1, 2])
        error[4] = 0.5 * (rot_error[0, 2] - rot_error[2, 0])
        error[5] = 0.5 * (rot_error[1, 0] - rot_error[0, 1])
        for r in range(6):
            twist = 0.0
            for c in range(nv):
                twist += jac[r, c] * qvel[c]
            wrench[r] = kp[r] * error[r] - kd[r] * twist
        for q in range(arm_stop - arm_start):
            tau = 0.0
            for r in range(6):
                tau += jac[r, arm_start + q] * wrench[r]
            tau += qfrc_bias[arm_start + q]
            if tau < low[q]:  # a NaN passes, as through np.minimum/np.maximum
                tau = low[q]
            elif tau > high[q]:
                tau = high[q]
            ctrl[arm_ctrl[q]] = tau
            if torque_log.shape[0]:
                torque_log[tick, q] = tau
        if current:
            _mj_step2(model, data)
            for _ in range(substeps - 1):
                _mj_step(model, data)
        else:
            for _ in range(substeps):
                _mj_step(model, data)
    if current:
        _mj_step1(model, data)
