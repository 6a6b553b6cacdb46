"""The one interface every runnable policy offers (the agents' loaded policies satisfy it)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    """A goal-conditioned policy over the occluded-grasp env's Dict observation."""

    def reset(self, info: Mapping[str, Any]) -> None:
        """Start of an episode; ``info`` is what ``env.reset`` returned."""

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The (deterministic) action for one observation."""

    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        """The policy's own value estimate of taking ``action`` in ``observation``."""
