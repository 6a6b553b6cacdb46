"""One episode of a policy in a Gymnasium env: the loop every evaluation and rollout shares.

Evaluation (``occluded_grasp_agents.evaluate``), the fitted-Q rollouts
(``occluded_grasp_agents.fqe``) and the selector's scenarios all run the same loop; they
differ only in what they record, which they do through the ``on_step`` callback.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

ActFn = Callable[[Mapping[str, np.ndarray]], np.ndarray]


@dataclass(frozen=True)
class Transition:
    """One env step as ``on_step`` sees it (``step`` counts from 0)."""

    step: int
    observation: Mapping[str, np.ndarray]
    action: np.ndarray
    next_observation: Mapping[str, np.ndarray]
    reward: float
    terminated: bool
    truncated: bool
    info: Mapping[str, Any]


@dataclass(frozen=True)
class EpisodeEnd:
    """How an episode ended: its reset seed, length, last reward and last info."""

    seed: int
    steps: int
    final_reward: float
    reset_info: Mapping[str, Any]
    final_info: Mapping[str, Any]

    @property
    def physics_error(self) -> bool:
        """Whether the episode was cut short by a physics blow-up (never a success)."""
        return bool(self.final_info.get("physics_error", False))


def run_episode(
    env: gymnasium.Env[Any, Any],
    act: ActFn,
    seed: int,
    *,
    on_reset: Callable[[Mapping[str, np.ndarray], Mapping[str, Any]], None] | None = None,
    on_step: Callable[[Transition], None] | None = None,
) -> EpisodeEnd:
    """Reset with ``seed`` and step ``act`` until the env terminates or truncates."""
    obs, info = env.reset(seed=seed)
    reset_info = info
    if on_reset is not None:
        on_reset(obs, info)
    done, step, reward = False, 0, 0.0
    while not done:
        action = act(obs)
        next_obs, reward_value, terminated, truncated, info = env.step(action)
        reward, done = float(reward_value), bool(terminated or truncated)
        if on_step is not None:
            on_step(
                Transition(
                    step, obs, np.asarray(action), next_obs, reward, bool(terminated), bool(truncated), info
                )
            )
        obs, step = next_obs, step + 1
    return EpisodeEnd(seed=seed, steps=step, final_reward=reward, reset_info=reset_info, final_info=info)
