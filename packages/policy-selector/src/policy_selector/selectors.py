"""Rules that decide which policy runs: by the box's size, by Q-values, or by the true type."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any, Final, Protocol

import numpy as np

from occluded_grasp_agents.envelope import GraspEnvelope
from occluded_grasp_env import OCCLUSION_TYPES
from policy_selector.protocol import Policy

#: The Panda gripper's full opening (finger inner faces at ±0.04 m).
GRIPPER_OPENING = 0.08
#: The policy that should serve each occlusion type (the DeepRob report's pairing): the ground
#: policy for ground occlusion, the top-grasp policy otherwise.
POLICY_FOR_OCCLUSION: Final[dict[str, str]] = {"ground": "ground", "side": "side", "none": "side"}


@dataclass(frozen=True)
class Decision:
    """A selector's choice: a policy name, or None for an explicit give-up, and why."""

    name: str | None
    reason: str


class Selector(Protocol):
    """Chooses at the episode's start; ``redecide`` may change the choice at later steps."""

    def decide(
        self, observation: Mapping[str, Any], info: Mapping[str, Any], policies: Mapping[str, Policy]
    ) -> Decision: ...

    def redecide(
        self, observation: Mapping[str, Any], current: Decision, policies: Mapping[str, Policy]
    ) -> Decision: ...


class _DecideOnce:
    def redecide(
        self, observation: Mapping[str, Any], current: Decision, policies: Mapping[str, Policy]
    ) -> Decision:
        return current


class SizeSelector(_DecideOnce):
    """Algorithm 1 of the DeepRob report with its bugs fixed (quirk D3), its limits measured.

    The box's full extents (``info["object_size"]``, the stand-in for perception) decide. The top
    grasp (the side/none policy) is tried first, then the ground policy; a box neither takes is a
    reported give-up.

    ``limits="measured"`` (the default): a policy takes a box that lies inside the grasp envelope
    a held-out grid measured for it (``occluded_grasp_agents.envelope``; recorded in its manifest
    by ``occluded-grasp-eval FOLDER --grid ... --record-envelope``). A policy without one is an
    error, not a guess. ``limits="gripper"``: the report's geometric rule, the extents against
    the gripper's opening minus ``margin`` (x for the top grasp, which straddles the box along
    x; the height for the ground grasp, which holds the box across it). (The report tested
    "x or y", with half extents against 0.07.)
    """

    def __init__(
        self,
        *,
        top: str = "side",
        ground: str = "ground",
        limits: str = "measured",
        opening: float = GRIPPER_OPENING,
        margin: float = 0.01,
    ) -> None:
        if limits not in SIZE_LIMITS:
            raise ValueError(f"limits={limits!r}; allowed: {list(SIZE_LIMITS)}")
        if not 0.0 <= margin < opening:
            raise ValueError(f"margin={margin} must be in [0, opening={opening})")
        self.top, self.ground, self.limits, self.limit = top, ground, limits, opening - margin

    def decide(
        self, observation: Mapping[str, Any], info: Mapping[str, Any], policies: Mapping[str, Policy]
    ) -> Decision:
        if "object_size" not in info:
            raise ValueError("SizeSelector needs info['object_size'] (the box's full extents)")
        size = tuple(float(v) for v in np.asarray(info["object_size"]).reshape(3))
        for name in (self.top, self.ground):
            if name not in policies:
                raise ValueError(f"SizeSelector needs a policy named {name!r}; have {sorted(policies)}")
        if self.limits == "gripper":
            return self._by_gripper(size)
        reasons = []
        for name in (self.top, self.ground):
            verdict = _envelope(name, policies[name]).judge(size)
            if verdict.inside:
                return Decision(name, f"box {_extents(size)}: {name} {verdict.reason}")
            reasons.append(f"{name}: {verdict.reason}")
        return Decision(None, f"box {_extents(size)} is in neither measured envelope ({'; '.join(reasons)})")

    def _by_gripper(self, size: tuple[float, ...]) -> Decision:
        x, _, z = size
        if x <= self.limit:
            return Decision(self.top, f"box x {x:.3f} m fits the {self.limit:.3f} m grip: top grasp")
        if z <= self.limit:
            return Decision(self.ground, f"box x {x:.3f} m too wide, height {z:.3f} m fits: side-face grasp")
        return Decision(None, f"box x {x:.3f} m and height {z:.3f} m both exceed the {self.limit:.3f} m grip")


#: What ``SizeSelector`` compares the box with.
SIZE_LIMITS: Final = ("measured", "gripper")


def _envelope(name: str, policy: Policy) -> GraspEnvelope:
    envelope = getattr(policy, "envelope", None)
    if not isinstance(envelope, GraspEnvelope):
        raise ValueError(
            f"policy {name!r} records no grasp envelope: measure one with occluded-grasp-eval FOLDER "
            "--grid object_size_z=... --lift --record-envelope, or use SizeSelector(limits='gripper') "
            "(on the command lines: --selector size-gripper)"
        )
    return envelope


def _extents(size: tuple[float, ...]) -> str:
    return "x".join(f"{v:.3f}" for v in size) + " m"


class QValueSelector:
    """The candidate whose own critic rates its own action highest: argmax_k Q_k(o, π_k(o)).

    By default it decides once, at the episode's first step. With ``redecide=True`` it re-decides
    every step but switches only when another candidate is better by more than ``hysteresis``.
    (The DeepRob code negated both values and took the larger, i.e. the lower Q: quirk D2.)
    The values are only comparable if every critic was fitted on the states it is asked about;
    a training critic is optimistic off its own task (``policy_selector.calibration``).
    """

    def __init__(
        self, candidates: Sequence[str] | None = None, *, redecide: bool = False, hysteresis: float = 0.5
    ):
        if hysteresis < 0:
            raise ValueError(f"hysteresis={hysteresis} must be >= 0")
        self.candidates = list(candidates) if candidates is not None else None
        self.every_step = redecide
        self.hysteresis = hysteresis

    def _values(self, observation: Mapping[str, Any], policies: Mapping[str, Policy]) -> dict[str, float]:
        names = self.candidates if self.candidates is not None else sorted(policies)
        missing = [n for n in names if n not in policies]
        if missing:
            raise ValueError(f"QValueSelector candidates {missing} are not among {sorted(policies)}")
        return {n: policies[n].q_value(observation, policies[n].act(observation)) for n in names}

    def decide(
        self, observation: Mapping[str, Any], info: Mapping[str, Any], policies: Mapping[str, Policy]
    ) -> Decision:
        values = self._values(observation, policies)
        best = max(values, key=lambda n: values[n])
        return Decision(best, "highest Q: " + ", ".join(f"{n} {v:.2f}" for n, v in values.items()))

    def redecide(
        self, observation: Mapping[str, Any], current: Decision, policies: Mapping[str, Policy]
    ) -> Decision:
        if not self.every_step or current.name is None:
            return current
        values = self._values(observation, policies)
        best = max(values, key=lambda n: values[n])
        if best != current.name and values[best] > values.get(current.name, -np.inf) + self.hysteresis:
            return Decision(
                best,
                f"switched: Q {best} {values[best]:.2f} > {current.name} "
                f"{values.get(current.name, float('nan')):.2f} + {self.hysteresis}",
            )
        return current


class OracleSelector(_DecideOnce):
    """Uses the true occlusion type from ``info`` (the evaluation reference, not a real selector)."""

    def __init__(self, by_type: Mapping[str, str] | None = None) -> None:
        self.by_type = dict(by_type or POLICY_FOR_OCCLUSION)
        unknown = sorted(set(self.by_type) - set(OCCLUSION_TYPES))
        if unknown:
            raise ValueError(f"unknown occlusion types {unknown}; allowed: {list(OCCLUSION_TYPES)}")

    def decide(
        self, observation: Mapping[str, Any], info: Mapping[str, Any], policies: Mapping[str, Policy]
    ) -> Decision:
        kind = OCCLUSION_TYPES[int(info["occlusion_type"])]
        name = self.by_type.get(kind)
        if name is None:
            return Decision(None, f"no policy for occlusion {kind!r}")
        return Decision(name, f"true occlusion type {kind!r}")


class FixedSelector(_DecideOnce):
    """Always the policy ``name``: one candidate alone, as a baseline for the rules (a grid
    evaluation runs each candidate so to measure the best any rule could do)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def decide(
        self, observation: Mapping[str, Any], info: Mapping[str, Any], policies: Mapping[str, Policy]
    ) -> Decision:
        if self.name not in policies:
            raise ValueError(f"FixedSelector: policy {self.name!r} is not among {sorted(policies)}")
        return Decision(self.name, f"always {self.name!r}")


#: Selector name → a factory of it with its settings, for command lines and ``make_selector``.
#: ``size-gripper`` is the size rule without measured envelopes (for policies that have none).
SELECTORS: Final[dict[str, Callable[[], Selector]]] = {
    "size": SizeSelector,
    "size-gripper": partial(SizeSelector, limits="gripper"),
    "qvalue": QValueSelector,
    "oracle": OracleSelector,
}


def make_selector(name: str) -> Selector:
    """The selector registered as ``name`` (see ``SELECTORS``), with its default settings."""
    try:
        return SELECTORS[name]()
    except KeyError:
        raise ValueError(f"selector={name!r}; allowed: {list(SELECTORS)}") from None
