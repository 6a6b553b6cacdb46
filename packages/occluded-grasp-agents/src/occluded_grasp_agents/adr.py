"""Automatic domain randomization as in the original code (``rlkit_utils/adr.py``), driving the
env's live ranges.

Each *boundary* is one end of one randomization range. With probability ``probability`` a
collection round becomes a *trial* of one unfinished boundary: the range collapses to that
boundary's value for ``trial_episodes`` episodes, and their mean final success is appended to
the boundary's score buffer. A full buffer whose worst score reaches ``upper_threshold`` moves
the boundary one step outwards (towards its target); one whose mean falls below
``lower_threshold`` moves it one step back (never inside its start). Values are compared with a
tolerance, so 0.2 − 0.05 − 0.05 counts as 0.1 (quirk Q12).
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from occluded_grasp_env import Randomization

BUILTIN = ("multigrasp", "physics", "robust-ground", "robust-side")
_TOL = 1e-9


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=_TOL, abs_tol=_TOL)


@dataclass
class Boundary:
    """One end of one randomization range."""

    param: str
    side: Literal["low", "high"]
    target: float
    step: float
    start: float = math.nan
    value: float = math.nan
    scores: deque[float] = field(default_factory=deque)
    finished: bool = False

    @property
    def name(self) -> str:
        return f"{self.param}_{self.side}"


@dataclass(frozen=True)
class Trial:
    """A running trial: which boundary and how many episodes it still needs."""

    boundary: int
    episodes: int


class ADR:
    """The curriculum state; pure bookkeeping (the trainer applies ``ranges``)."""

    def __init__(self, config: dict[str, Any], randomization: Randomization, seed: int = 0) -> None:
        self.config = _validated(config)
        self.probability = float(self.config["probability"])
        self.buffer_length = int(self.config["buffer_length"])
        self.trial_episodes = int(self.config["trial_episodes"])
        self.upper = float(self.config["upper_threshold"])
        self.lower = float(self.config["lower_threshold"])
        self.base = randomization
        self.boundaries: list[Boundary] = []
        for entry in self.config["boundaries"]:
            boundary = Boundary(entry["param"], entry["side"], float(entry["target"]), float(entry["step"]))
            current = getattr(randomization.get_range(boundary.param), boundary.side)
            boundary.start = boundary.value = float(current)
            _check_target_outwards(boundary)
            boundary.scores = deque(maxlen=self.buffer_length)
            self.boundaries.append(boundary)
        self.rng = np.random.default_rng(seed)
        self.expansions = 0
        self.shrinks = 0

    # --- what the env should use ------------------------------------------------------------

    def ranges(self, trial: Trial | None = None) -> dict[str, tuple[float, float]]:
        """The ranges for the next episodes; a trial collapses its parameter to the boundary."""
        out = {name: self.base.get_range(name).as_tuple() for name in {b.param for b in self.boundaries}}
        for b in self.boundaries:
            low, high = out[b.param]
            out[b.param] = (b.value, high) if b.side == "low" else (low, b.value)
        if trial is not None:
            b = self.boundaries[trial.boundary]
            out[b.param] = (b.value, b.value)
        return out

    # --- the algorithm ----------------------------------------------------------------------

    def propose(self) -> Trial | None:
        """Start a trial with probability ``probability`` if any boundary is unfinished."""
        open_ = [i for i, b in enumerate(self.boundaries) if not b.finished]
        if not open_ or self.rng.random() >= self.probability:
            return None
        return Trial(boundary=int(self.rng.choice(open_)), episodes=self.trial_episodes)

    def record(self, trial: Trial, success_rate: float) -> str | None:
        """Score a finished trial; returns "expand", "shrink", "finished" or None."""
        if not 0.0 <= success_rate <= 1.0:
            raise ValueError(f"success_rate={success_rate} must be in [0, 1]")
        b = self.boundaries[trial.boundary]
        b.scores.append(float(success_rate))
        if len(b.scores) < self.buffer_length:
            return None
        if min(b.scores) >= self.upper:
            b.scores.clear()
            if _close(b.value, b.target):
                b.finished = True
                return "finished"
            b.value = self._towards(b.value + b.step, b)
            self.expansions += 1
            return "expand"
        if float(np.mean(b.scores)) < self.lower and not _close(b.value, b.start):
            b.scores.clear()
            moved = b.value - b.step
            b.value = b.start if (moved - b.start) * math.copysign(1.0, b.step) < 0 else moved
            self.shrinks += 1
            return "shrink"
        return None

    @staticmethod
    def _towards(value: float, b: Boundary) -> float:
        """Clip at the target, and snap to it when within tolerance."""
        if (value - b.target) * math.copysign(1.0, b.step) >= 0 or _close(value, b.target):
            return b.target
        return value

    # --- checkpointing ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "boundaries": [
                {"name": b.name, "value": b.value, "scores": list(b.scores), "finished": b.finished}
                for b in self.boundaries
            ],
            "rng": self.rng.bit_generator.state,
            "expansions": self.expansions,
            "shrinks": self.shrinks,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        names = [b.name for b in self.boundaries]
        saved = [entry["name"] for entry in state["boundaries"]]
        if saved != names:
            raise ValueError(f"ADR state has boundaries {saved}, this config has {names}")
        for b, entry in zip(self.boundaries, state["boundaries"], strict=True):
            b.value = float(entry["value"])
            b.scores = deque(entry["scores"], maxlen=self.buffer_length)
            b.finished = bool(entry["finished"])
        self.rng.bit_generator.state = state["rng"]
        self.expansions = int(state["expansions"])
        self.shrinks = int(state["shrinks"])

    def values(self) -> dict[str, float]:
        """Each boundary's current value, for logging as ``adr/<param>_<side>``."""
        return {b.name: b.value for b in self.boundaries}


def _check_target_outwards(boundary: Boundary) -> None:
    """Refuse a boundary whose target lies inside the env's range: it would move the range's
    end inwards, past its other end (e.g. the Ground box's 0.14 m length on the 0.06 m Side box)."""
    if (boundary.target - boundary.start) * math.copysign(1.0, boundary.step) < 0 and not _close(
        boundary.target, boundary.start
    ):
        raise ValueError(
            f"ADR boundary {boundary.name}: target {boundary.target:g} lies inside the env's "
            f"{boundary.side} end {boundary.start:g} (its step {boundary.step:g} moves outwards); "
            "this config does not fit this env's ranges"
        )


class RoundHolder(Protocol):
    """Where the running round is kept (``Progress`` in training)."""

    trial: dict[str, Any] | None


class _Holder:
    trial: dict[str, Any] | None = None


class Rounds:
    """Training in rounds of ``trial_episodes`` episodes, each a trial or a plain round.

    Rounds last ``trial_episodes`` episodes whether they are trials or not, as the original's
    10-episode collections do, so about ``probability`` of all episodes are trials; drawing per
    episode instead would make nearly all of them trials. ``state`` is the running round as
    JSON (its trial's boundary, None for a plain round; episodes left; the trial's successes);
    it lives in ``holder.trial`` (the trainer's checkpointed counters), so nothing keeps a copy.
    """

    def __init__(self, adr: ADR, holder: RoundHolder | None = None) -> None:
        self.adr = adr
        self.holder: RoundHolder = holder if holder is not None else _Holder()

    @property
    def state(self) -> dict[str, Any] | None:
        return self.holder.trial

    @state.setter
    def state(self, value: dict[str, Any] | None) -> None:
        self.holder.trial = value

    def current(self) -> Trial | None:
        """The running round's trial (a new round starts if none runs), or None in a plain round."""
        if self.state is None:
            proposed = self.adr.propose()
            self.state = {
                "boundary": None if proposed is None else proposed.boundary,
                "left": self.adr.trial_episodes,
                "successes": [],
            }
        if self.state["boundary"] is None:
            return None
        return Trial(boundary=int(self.state["boundary"]), episodes=int(self.state["left"]))

    def count(self, trial: Trial | None, final_success: Sequence[float]) -> float | None:
        """Count finished episodes; at a trial's end, record it and return its score."""
        if self.state is None:
            return None
        self.state["left"] -= len(final_success)
        if trial is not None:
            self.state["successes"].extend(float(s) for s in final_success)
        if self.state["left"] > 0:
            return None
        successes = self.state["successes"]
        self.state = None
        if trial is None:
            return None
        score = float(np.mean(successes))
        self.adr.record(trial, score)
        return score


def load_adr_config(name_or_path: str) -> dict[str, Any]:
    """A shipped config by name (``multigrasp``, ``physics``, ``robust-ground``, ``robust-side``)
    or a JSON file of the same form."""
    if name_or_path in BUILTIN:
        text = (resources.files("occluded_grasp_agents") / "adr_configs" / f"{name_or_path}.json").read_text()
        source = f"built-in ADR config {name_or_path!r}"
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ValueError(f"--adr {name_or_path!r}: not one of {['none', *BUILTIN]} and no such file")
        text, source = path.read_text(), str(path)
    try:
        config = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{source}: not valid JSON ({err.msg} at line {err.lineno})") from None
    return _validated(config, source)


def _validated(config: Any, source: str = "ADR config") -> dict[str, Any]:
    if not isinstance(config, dict):
        raise ValueError(f"{source}: expected a JSON object")
    required = (
        "probability",
        "buffer_length",
        "trial_episodes",
        "upper_threshold",
        "lower_threshold",
        "boundaries",
    )
    missing = [key for key in required if key not in config]
    if missing:
        raise ValueError(f"{source}: missing {missing}")
    if not 0.0 < float(config["probability"]) <= 1.0:
        raise ValueError(f"{source}: probability={config['probability']} must be in (0, 1]")
    for key in ("buffer_length", "trial_episodes"):
        if int(config[key]) < 1:
            raise ValueError(f"{source}: {key}={config[key]} must be >= 1")
    if not 0.0 <= float(config["lower_threshold"]) <= float(config["upper_threshold"]) <= 1.0:
        raise ValueError(f"{source}: need 0 <= lower_threshold <= upper_threshold <= 1")
    names = Randomization.names()
    for entry in config["boundaries"]:
        if entry.get("param") not in names:
            raise ValueError(f"{source}: unknown param {entry.get('param')!r}; allowed: {list(names)}")
        if entry.get("side") not in ("low", "high"):
            raise ValueError(f"{source}: side={entry.get('side')!r} must be 'low' or 'high'")
        step = float(entry["step"])
        if step == 0.0 or (entry["side"] == "low") != (step < 0):
            raise ValueError(f"{source}: {entry['param']} {entry['side']}: step {step} must move outwards")
    return config
