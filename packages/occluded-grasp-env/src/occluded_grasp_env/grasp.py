"""The scripted grasp-and-lift that ends an evaluation episode (the original's rollout check).

The fingers close with their saturated 20 N servos while the arm holds its pose (1 s), then the
grip-site goal moves up and slightly back over 1.5 s and is held for 1 s. The pose goal is held
between control updates, unlike the original, which re-targeted it to the current pose every
millisecond (quirks Q3/Q4 in docs/differences.md). The box must rise ``LIFT_HEIGHT`` above its
resting height for the lift to count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import numpy as np

from occluded_grasp_env.controllers import OperationalSpaceController
from occluded_grasp_env.rotations import FloatArray
from occluded_grasp_env.scene import FINGER_CLOSED

#: The box must rise this far above its resting height for a lift to count.
LIFT_HEIGHT: Final = 0.11
#: Where the grip-site goal ends up relative to where the grasp closed (m): up and slightly back.
LIFT_OFFSET: Final = np.array([-0.03, 0.0, 0.15])

#: Runs ``ticks`` control periods with the goal position ``goal_at(tick)``; True on a blow-up.
Simulate = Callable[[int, Callable[[int], FloatArray]], bool]


@dataclass(frozen=True)
class LiftOutcome:
    lifted: bool
    #: The physics blew up during the lift (then ``lifted`` is False).
    physics_error: bool


#: The lift's phases in env steps: close while holding, ramp the goal up, hold it there.
LIFT_PHASE_STEPS: Final = (2, 3, 2)


def begin_lift(controller: OperationalSpaceController) -> FloatArray:
    """Close the fingers and hold the current pose; returns the grip-site position held."""
    _, data, ids = controller.scene
    data.ctrl[ids.finger_ctrl] = FINGER_CLOSED
    controller.hold_current_pose()
    return controller.goal_pos.copy()


def lift_phases(
    start: FloatArray, ticks_per_step: int
) -> tuple[tuple[int, Callable[[int], FloatArray]], ...]:
    """Per phase, its control periods and the goal position at each of them."""
    hold, ramp, top = (steps * ticks_per_step for steps in LIFT_PHASE_STEPS)
    return (
        (hold, lambda t: start),
        (ramp, lambda t: start + LIFT_OFFSET * min(1.0, (t + 1) / ramp)),
        (top, lambda t: start + LIFT_OFFSET),
    )


def grasp_and_lift(
    controller: OperationalSpaceController, simulate: Simulate, ticks_per_step: int, rest_z: float
) -> LiftOutcome:
    """Close, lift and hold; ``ticks_per_step`` control periods last one 0.5 s env step, and
    ``rest_z`` is the box's resting height of this episode."""
    _, data, ids = controller.scene
    for count, goal_at in lift_phases(begin_lift(controller), ticks_per_step):
        if simulate(count, goal_at):
            return LiftOutcome(lifted=False, physics_error=True)
    return LiftOutcome(lifted=box_lifted(data.xpos[ids.object_body, 2], rest_z), physics_error=False)


def box_lifted(box_z: float, rest_z: float) -> bool:
    """Whether the box rose ``LIFT_HEIGHT`` above its resting height."""
    return bool(box_z - rest_z >= LIFT_HEIGHT)
