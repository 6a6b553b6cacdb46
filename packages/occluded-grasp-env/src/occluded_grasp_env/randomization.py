"""Everything that may vary between episodes, as (min, max) ranges a curriculum can edit live.

One ``Randomization`` holds the ranges of one task. The env samples one value of each range
at every reset (uniformly; a range with ``low == high`` is a constant). Changing any field on a
live env takes effect at the next reset; only a change of the box size recompiles the model.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from occluded_grasp_env.goals import FIXED_GOAL, OcclusionType, goal_range_for


@dataclass(frozen=True)
class Range:
    """A closed interval ``[low, high]`` sampled uniformly."""

    low: float
    high: float

    def __post_init__(self) -> None:
        low, high = float(self.low), float(self.high)
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ValueError(f"Range bounds must be finite, got ({self.low}, {self.high})")
        if low > high:
            raise ValueError(f"Range low must be <= high, got ({self.low}, {self.high})")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @classmethod
    def of(cls, value: float | tuple[float, float] | Range) -> Range:
        """A range from a constant, a ``(low, high)`` pair or a range."""
        if isinstance(value, Range):
            return value
        if isinstance(value, (int, float)):
            return cls(float(value), float(value))
        low, high = value
        return cls(low, high)

    def sample(self, rng: np.random.Generator) -> float:
        return self.low if self.low == self.high else float(rng.uniform(self.low, self.high))

    def as_tuple(self) -> tuple[float, float]:
        return (self.low, self.high)


def _r(low: float, high: float | None = None) -> Any:
    return field(default_factory=lambda: Range(low, low if high is None else high))


@dataclass
class Randomization:
    """Per-episode ranges of one task (defaults: the original ground task, no randomization).

    Lengths in metres, angles in radians, densities in kg/m³, friction as sliding coefficients.
    """

    object_size_x: Range = _r(0.15)  #: full box extent along x (towards the wall)
    object_size_y: Range = _r(0.20)  #: full box extent along y
    object_size_z: Range = _r(0.05)  #: full box height
    object_density: Range = _r(86.0)  #: box density; mass = density × volume
    wall_gap: Range = _r(0.0)  #: gap between the box's +x face and the far wall
    object_y: Range = _r(0.0)  #: lateral offset of the box centre
    object_yaw: Range = _r(0.0)  #: box rotation about z
    table_offset_x: Range = _r(0.5)  #: x of the bin floor centre (moves bin and table)
    table_offset_z: Range = _r(0.065)  #: height of the bin floor's top surface
    table_friction: Range = _r(0.3)  #: sliding friction of the bin floor and walls
    gripper_friction: Range = _r(3.0)  #: sliding friction of every gripper collision geom
    max_translation: Range = _r(0.03)  #: controller step per unit action (m)
    max_rotation: Range = _r(0.2)  #: controller rotation step per unit action (rad)
    object_pos_noise: Range = _r(0.0)  #: std of the observed box position noise (m)
    object_ori_noise: Range = _r(0.0)  #: std of the observed box orientation noise (rad)
    goal: Range = _r(FIXED_GOAL)  #: perimeter parameter u of the goal grasp (see goals.py)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def set_range(self, name: str, low: float, high: float) -> None:
        """Set one range by name (what a curriculum such as ADR calls)."""
        if name not in self.names():
            raise ValueError(f"unknown randomization {name!r}; allowed: {list(self.names())}")
        setattr(self, name, Range(low, high))

    def get_range(self, name: str) -> Range:
        if name not in self.names():
            raise ValueError(f"unknown randomization {name!r}; allowed: {list(self.names())}")
        value: Range = getattr(self, name)
        return value

    def to_dict(self) -> dict[str, list[float]]:
        return {f.name: list(getattr(self, f.name).as_tuple()) for f in fields(self)}

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], base: Randomization | None = None) -> Randomization:
        """Build from ``{name: value | (low, high)}``; unnamed fields keep ``base``'s ranges."""
        result = dataclasses.replace(base) if base is not None else cls()
        for name, value in values.items():
            if name not in cls.names():
                raise ValueError(f"unknown randomization {name!r}; allowed: {list(cls.names())}")
            try:
                setattr(result, name, Range.of(value))
            except (TypeError, ValueError) as err:
                raise ValueError(f"randomization {name}={value!r}: {err}") from None
        return result

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        """Draw one value of every range, in field order (so a seed fixes the draw)."""
        return {f.name: getattr(self, f.name).sample(rng) for f in fields(self)}


#: Table I of the DeepRob report: box full sizes and wall gaps per occlusion type.
TASK_DEFAULTS: dict[OcclusionType, dict[str, tuple[float, float]]] = {
    "ground": {
        "object_size_x": (0.15, 0.15),
        "object_size_y": (0.20, 0.20),
        "object_size_z": (0.05, 0.05),
        "wall_gap": (0.0, 0.0),
    },
    "side": {
        "object_size_x": (0.06, 0.06),
        "object_size_y": (0.20, 0.20),
        "object_size_z": (0.06, 0.06),
        "wall_gap": (0.0, 0.0),
    },
    "none": {
        "object_size_x": (0.06, 0.06),
        "object_size_y": (0.20, 0.20),
        "object_size_z": (0.06, 0.06),
        "wall_gap": (0.05, 0.10),
    },
}


def default_randomization(occlusion: OcclusionType) -> Randomization:
    """The ranges of one occlusion type's task as in Table I, nothing else randomized."""
    return Randomization.from_dict(TASK_DEFAULTS[occlusion])


def task_randomizations(
    occlusion_types: tuple[OcclusionType, ...],
    *,
    goal_range: object = "fixed",
    object_size: Any = None,
    wall_gap: Any = None,
    randomization: Randomization | Mapping[str, Any] | None = None,
) -> dict[OcclusionType, Randomization]:
    """Each task's ranges: Table I, then ``randomization``, then the env's shorthand arguments.

    ``object_size`` (full extents or per-axis ranges) and ``wall_gap`` override the table; a
    mixed env (several types) refuses them, since Table I fixes them per type.
    """
    if len(occlusion_types) > 1 and (object_size is not None or wall_gap is not None):
        raise ValueError(
            "object_size and wall_gap are fixed per occlusion type for occlusion='mixed' "
            "(Table I); set them through randomization= on a single-type env instead"
        )
    overrides: dict[str, Any] = {}
    if object_size is not None:
        overrides.update(object_size_ranges(object_size))
    if wall_gap is not None:
        try:
            gap = Range.of(wall_gap)
        except (TypeError, ValueError) as err:
            raise ValueError(f"wall_gap={wall_gap!r}: {err}") from None
        if gap.low < 0.0:
            raise ValueError(f"wall_gap={wall_gap!r} must be >= 0")
        overrides["wall_gap"] = gap
    result: dict[OcclusionType, Randomization] = {}
    for kind in occlusion_types:
        base = default_randomization(kind)
        if isinstance(randomization, Randomization):
            base = dataclasses.replace(randomization)
        elif randomization is not None:
            base = Randomization.from_dict(randomization, base)
        base = Randomization.from_dict(overrides, base)
        base.goal = Range(*goal_range_for(kind, goal_range))
        result[kind] = base
    return result


def object_size_ranges(object_size: Any) -> dict[str, Range]:
    """``(x, y, z)`` or ``((lo, hi), (lo, hi), (lo, hi))`` → per-axis ranges, validated."""
    try:
        axes = list(object_size)
        if len(axes) != 3:
            raise ValueError
        ranges = [Range.of(axis) for axis in axes]
    except (TypeError, ValueError):
        raise ValueError(
            f"object_size={object_size!r} must be full extents (x, y, z) or three (min, max) pairs"
        ) from None
    for axis, rng in zip("xyz", ranges, strict=True):
        if not (rng.low >= 0.01 and rng.high <= 0.4):
            raise ValueError(f"object_size {axis} range {rng.as_tuple()} must lie within [0.01, 0.4] m")
    return {f"object_size_{axis}": rng for axis, rng in zip("xyz", ranges, strict=True)}
