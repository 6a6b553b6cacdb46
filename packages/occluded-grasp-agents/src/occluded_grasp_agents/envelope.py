"""The boxes a policy was measured to grasp: its grasp envelope, from a held-out size grid.

Why: a selector that knows only the gripper's opening sends a policy boxes it fails on and
gives up on boxes it handles. The envelope records what a grid evaluation
(``occluded-grasp-eval POLICY --grid object_size_z=... --record-envelope``) measured: the
success rate in every cell of box extents, and the trained extent along each size axis the
grid did not vary. ``judge(size)`` then says whether a box lies where the policy was measured
to succeed, and if not, why.

The rule is conservative and never extrapolates:

* an extent the grid did not vary must equal the trained one (within ``TOLERANCE``);
* an extent the grid varied must lie within the grid's span, and every measured cell around the
  box (the grid values just below and above it along each axis, or the value itself when it
  sits on one) must have succeeded in at least ``min_success`` of its episodes.

It is stored in the policy's manifest under ``"grasp_envelope"`` (JSON, no pickle).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from occluded_grasp_agents.checkpoint import MANIFEST_FILE, read_policy_checkpoint
from occluded_grasp_agents.io import write_json

#: The box extents a size grid may vary, in the order of ``info["object_size"]``.
SIZE_AXES: Final = ("object_size_x", "object_size_y", "object_size_z")
#: How close (m) an extent must come to a grid value or a trained extent to count as on it.
TOLERANCE: Final = 1e-4
#: The success a cell needs by default to count as graspable.
DEFAULT_MIN_SUCCESS: Final = 0.8
MANIFEST_KEY: Final = "grasp_envelope"


@dataclass(frozen=True)
class Verdict:
    """Whether a box lies inside the envelope, and why (for the selector's reason)."""

    inside: bool
    reason: str


@dataclass(frozen=True)
class GraspEnvelope:
    """Measured success over a grid of box extents, and the fixed extents off the grid."""

    axes: tuple[str, ...]
    #: per cell (the grid axes' values, in ``axes`` order): success rate and episodes
    cells: Mapping[tuple[float, ...], tuple[float, int]]
    #: the trained extent of each size axis the grid did not vary
    fixed: Mapping[str, float]
    min_success: float = DEFAULT_MIN_SUCCESS
    #: where the measurement came from (env id and kwargs, episodes, first seed), for the record
    source: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if not self.axes:
            raise ValueError("a grasp envelope needs at least one grid axis")
        bad = [a for a in (*self.axes, *self.fixed) if a not in SIZE_AXES]
        if bad:
            raise ValueError(f"grasp envelope axes {bad} are not box extents; allowed: {list(SIZE_AXES)}")
        if sorted((*self.axes, *self.fixed)) != sorted(SIZE_AXES):
            raise ValueError(
                f"grid axes {list(self.axes)} and fixed extents {sorted(self.fixed)} must cover "
                f"each of {list(SIZE_AXES)} exactly once"
            )
        if not 0.0 < self.min_success <= 1.0:
            raise ValueError(f"min_success={self.min_success} must be in (0, 1]")
        expected = math.prod(len(v) for v in self.values().values())
        if len(self.cells) != expected:
            raise ValueError(
                f"the grid has {len(self.cells)} cells, its axes' values make {expected}: "
                "a grasp envelope needs every cell of the grid"
            )

    def values(self) -> dict[str, list[float]]:
        """The measured values of each grid axis, ascending."""
        return {a: sorted({cell[i] for cell in self.cells}) for i, a in enumerate(self.axes)}

    @classmethod
    def from_grid(
        cls,
        result: Mapping[str, Any],
        trained: Mapping[str, Sequence[float]],
        min_success: float = DEFAULT_MIN_SUCCESS,
    ) -> GraspEnvelope:
        """From a grid evaluation's JSON (``occluded-grasp-eval --grid ... --json``) and the
        ranges the policy was trained on (``grid.trained_ranges``). Every grid axis must be a
        box extent, and each extent off the grid must have been trained at one value."""
        axes = tuple(result["axes"])
        others = [a for a in axes if a not in SIZE_AXES]
        if others:
            raise ValueError(
                f"a grasp envelope is measured over box extents only; this grid also varies "
                f"{others} (allowed: {list(SIZE_AXES)})"
            )
        fixed = {}
        for name in SIZE_AXES:
            if name in axes:
                continue
            low, high = (float(v) for v in trained[name])
            if high - low > TOLERANCE:
                raise ValueError(
                    f"{name} was trained over [{low}, {high}] and the grid does not vary it: "
                    "add it to the grid to measure the envelope along it"
                )
            fixed[name] = low
        cells = _cells(axes, result["cells"])
        kept = ("env_id", "env_kwargs", "episodes_per_cell", "first_seed")
        source = {k: result[k] for k in kept if k in result}
        return cls(axes, cells, fixed, min_success, source)

    def judge(self, size: Sequence[float]) -> Verdict:
        """Whether a box of full extents ``size`` (x, y, z in m) lies inside the envelope."""
        extents = dict(zip(SIZE_AXES, (float(v) for v in size), strict=True))
        for name, trained in self.fixed.items():
            if abs(extents[name] - trained) > TOLERANCE:
                where = f"{_short(name)} {extents[name]:.3f} m"
                return Verdict(False, f"{where} not measured (trained {trained:.3f})")
        around = []
        for name, values in self.values().items():
            value = extents[name]
            if value < values[0] - TOLERANCE or value > values[-1] + TOLERANCE:
                return Verdict(
                    False,
                    f"{_short(name)} {value:.3f} m outside the measured {values[0]:.3f}-{values[-1]:.3f}",
                )
            on = [v for v in values if abs(v - value) <= TOLERANCE]
            around.append(on or [max(v for v in values if v < value), min(v for v in values if v > value)])
        for cell in itertools.product(*around):
            rate, _ = self.cells[cell]
            if rate < self.min_success:
                where = ", ".join(f"{_short(a)} {v:g}" for a, v in zip(self.axes, cell, strict=True))
                return Verdict(False, f"measured {rate:.0%} at {where} (needs {self.min_success:.0%})")
        return Verdict(True, f"inside the measured envelope (>= {self.min_success:.0%})")

    def to_json(self) -> dict[str, Any]:
        return {
            "axes": list(self.axes),
            "cells": [
                {"cell": dict(zip(self.axes, cell, strict=True)), "success_rate": rate, "episodes": n}
                for cell, (rate, n) in sorted(self.cells.items())
            ],
            "fixed": dict(self.fixed),
            "min_success": self.min_success,
            "source": dict(self.source) if self.source is not None else None,
        }

    @classmethod
    def from_json(cls, value: Mapping[str, Any]) -> GraspEnvelope:
        axes = tuple(value["axes"])
        cells = _cells(axes, value["cells"])
        fixed = {k: float(v) for k, v in value["fixed"].items()}
        return cls(axes, cells, fixed, float(value["min_success"]), value.get("source"))


def record_envelope(folder: Path, envelope: GraspEnvelope) -> None:
    """Store ``envelope`` in the manifest of the policy checkpoint ``folder`` (atomically; the
    weights and their hashes stay as they are)."""
    checkpoint = read_policy_checkpoint(Path(folder))  # a real, intact checkpoint first
    write_json(Path(folder) / MANIFEST_FILE, {**checkpoint.manifest, MANIFEST_KEY: envelope.to_json()})


def manifest_envelope(manifest: Mapping[str, Any]) -> GraspEnvelope | None:
    """The envelope a policy manifest records, or None if it records none."""
    value = manifest.get(MANIFEST_KEY)
    return None if value is None else GraspEnvelope.from_json(value)


def _cells(
    axes: tuple[str, ...], rows: Sequence[Mapping[str, Any]]
) -> dict[tuple[float, ...], tuple[float, int]]:
    """Per cell (its values in ``axes`` order): success rate and episodes, from JSON rows (a grid
    result's or an envelope's own)."""
    return {
        tuple(float(row["cell"][a]) for a in axes): (float(row["success_rate"]), int(row["episodes"]))
        for row in rows
    }


def _short(name: str) -> str:
    return name.removeprefix("object_size_")
