"""``SelectorPolicy``: several policies behind the one ``Policy`` interface.

Pure: it knows no env, checkpoint or file; ``policy_selector.loading`` builds one from
checkpoints or the pretrained policies.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from policy_selector.protocol import Policy
from policy_selector.selectors import Decision, Selector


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
