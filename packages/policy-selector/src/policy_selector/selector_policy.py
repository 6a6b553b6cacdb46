"""``SelectorPolicy``: several policies behind the one ``Policy`` interface."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from policy_selector.protocol import Policy
from policy_selector.selectors import Decision, OracleSelector, QValueSelector, Selector, SizeSelector

SELECTORS = ("size", "qvalue", "oracle")


class SelectorPolicy:
    """A ``Policy`` that runs, each episode, the policy its selector chooses.

    ``chosen`` names the policy running this episode (None after a give-up) and ``reason`` says
    why. After a give-up, ``act`` returns the zero action (the arm holds still), so an episode
    runner needs no special case; the episode counts as a failure.
    """

    def __init__(self, policies: Mapping[str, Policy], selector: Selector) -> None:
        if not policies:
            raise ValueError("SelectorPolicy needs at least one policy")
        self.policies = dict(policies)
        self.selector = selector
        self.decision: Decision | None = None
        self._info: Mapping[str, Any] = {}
        self._action_dim: int | None = None

    @property
    def chosen(self) -> str | None:
        return self.decision.name if self.decision is not None else None

    @property
    def reason(self) -> str:
        return self.decision.reason if self.decision is not None else "no episode started"

    def reset(self, info: Mapping[str, Any]) -> None:
        self._info = dict(info)
        self.decision = None
        for policy in self.policies.values():
            policy.reset(info)

    def _decide(self, observation: Mapping[str, Any]) -> Decision:
        if self.decision is None:
            self.decision = self.selector.decide(observation, self._info, self.policies)
        else:
            self.decision = self.selector.redecide(observation, self.decision, self.policies)
        return self.decision

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        decision = self._decide(observation)
        if decision.name is None:
            if self._action_dim is None:
                first = next(iter(self.policies.values()))
                self._action_dim = int(np.asarray(first.act(observation)).shape[-1])
            return np.zeros(self._action_dim)
        action = np.asarray(self.policies[decision.name].act(observation))
        self._action_dim = int(action.shape[-1])
        return action

    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        name = self.chosen
        if name is None:
            raise ValueError(f"no policy chosen ({self.reason}); call act() after reset() first")
        return self.policies[name].q_value(observation, action)

    @classmethod
    def from_pretrained(cls, selector: str, *, calibrated: bool = True) -> SelectorPolicy:
        """Over the pretrained ``ground`` and ``side`` policies of occluded-grasp-agents.

        With ``calibrated`` (the default), their critics are the shipped re-fit on all three
        scenarios (``policy_selector.calibration``), which the Q-value rule needs; the actions
        are the same either way.
        """
        from occluded_grasp_agents import pretrained_names
        from policy_selector.calibration import shipped_calibration

        missing = [n for n in ("ground", "side") if n not in pretrained_names()]
        if missing:
            raise FileNotFoundError(
                f"pretrained policies {missing} are not shipped with this occluded-grasp-agents; "
                f"available: {pretrained_names()}"
            )
        return cls.from_checkpoints(
            selector,
            {"ground": "ground", "side": "side"},
            calibration=shipped_calibration() if calibrated else None,
        )

    @classmethod
    def from_checkpoints(
        cls, selector: str, sources: Mapping[str, str | Path], *, calibration: Path | None = None
    ) -> SelectorPolicy:
        """Over ``load_policy(source)`` for each name (a checkpoint folder or a pretrained name).

        ``calibration``: a folder written by ``policy-selector calibrate`` whose critics replace
        the trained ones (checked to belong to the same actors).
        """
        from occluded_grasp_agents import load_policy
        from policy_selector.calibration import apply_calibration

        policies = {name: load_policy(source) for name, source in sources.items()}
        if calibration is not None:
            apply_calibration(policies, calibration)
        return cls(policies, make_selector(selector))


def make_selector(name: str) -> Selector:
    if name == "size":
        return SizeSelector()
    if name == "qvalue":
        return QValueSelector()
    if name == "oracle":
        return OracleSelector()
    raise ValueError(f"selector={name!r}; allowed: {list(SELECTORS)}")
