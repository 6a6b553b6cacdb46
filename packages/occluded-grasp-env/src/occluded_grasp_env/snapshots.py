"""Snapshots of a running episode, so that a later episode can start where it stood.

A start-state curriculum (``curriculum.RestartFromVisited``) restarts training episodes from
states that earlier episodes reached: a partly tipped box, a box pushed against the wall. A
snapshot holds everything that state depends on: the episode's drawn parameters (box size,
friction, goal, ...), MuJoCo's integration state (``mjSTATE_INTEGRATION``: time, positions,
velocities, actuator and warm-start values) and the controller's goal and reference pose, so
the restarted episode continues the physics exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from occluded_grasp_env.goals import OCCLUSION_TYPES, OcclusionType
from occluded_grasp_env.rotations import FloatArray

#: The controller state a snapshot carries (see ``OperationalSpaceController.state``).
CONTROLLER_FIELDS = ("goal_pos", "goal_rot", "initial_pos", "initial_rot", "posture")


@dataclass(frozen=True)
class EpisodeSnapshot:
    """One moment of an episode; pass it as ``env.reset(options={"start_from": snapshot})``."""

    occlusion_type: OcclusionType
    #: the episode's drawn parameters (``Randomization.sample``), goal included
    values: dict[str, float]
    #: ``mj_getState(..., mjSTATE_INTEGRATION)`` of the env's model
    physics: FloatArray
    #: the controller's goal and reference pose (``CONTROLLER_FIELDS``)
    controller: dict[str, FloatArray]

    def to_json(self) -> dict[str, Any]:
        """Plain lists and floats (Python's float repr round-trips exactly)."""
        return {
            "occlusion_type": self.occlusion_type,
            "values": dict(self.values),
            "physics": self.physics.tolist(),
            "controller": {k: v.tolist() for k, v in self.controller.items()},
        }

    @classmethod
    def from_json(cls, value: dict[str, Any]) -> EpisodeSnapshot:
        kind = value["occlusion_type"]
        if kind not in OCCLUSION_TYPES:
            raise ValueError(f"snapshot occlusion_type={kind!r}; allowed: {list(OCCLUSION_TYPES)}")
        missing = sorted(set(CONTROLLER_FIELDS) - set(value["controller"]))
        if missing:
            raise ValueError(f"snapshot controller state lacks {missing}")
        return cls(
            occlusion_type=kind,
            values={k: float(v) for k, v in value["values"].items()},
            physics=np.asarray(value["physics"], dtype=np.float64),
            controller={k: np.asarray(value["controller"][k], dtype=np.float64) for k in CONTROLLER_FIELDS},
        )
