"""One episode of a policy in a Gymnasium env: the loop every evaluation and rollout shares.

Evaluation (``occluded_grasp_agents.evaluate``), the fitted-Q rollouts
(``occluded_grasp_agents.fqe``) and the selector's scenarios all run the same loop; they
differ only in what they record, which they do through the ``on_step`` callback.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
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


@dataclass(frozen=True)
class WorldAgent:
    """What drives one world of a vector env: its policy and the hooks of its episodes.

    ``on_reset(obs, info)`` runs at each of the world's resets (also the spare ones, whose
    episodes nobody reads); ``on_end(end)`` when one of its reported episodes ends, before the
    world is reset again.
    """

    act: ActFn
    on_reset: Callable[[Mapping[str, np.ndarray], Mapping[str, Any]], None] | None = None
    on_end: Callable[[EpisodeEnd], None] | None = None


def run_vector_episodes(
    env: Any, agents: Sequence[WorldAgent], seeds: Sequence[int], spare_seed: int
) -> list[EpisodeEnd]:
    """``run_episode`` for every seed, ``env.num_envs`` at a time, in a vector env whose
    ``autoreset_mode`` is disabled and whose ``reset`` takes one seed per world.

    World i seeded s plays the episode a single env seeded s plays, if the policy does (each
    world's ``act`` gets that world's observation alone: a batched forward pass rounds
    differently from a single one, and the episodes would drift). A world whose episode ends
    before its round's others is reset to seed ``spare_seed + i`` and stepped on unread, as are
    the spare worlds of the last round. Returns the ends in the order of ``seeds``.
    """
    worlds = env.num_envs
    if len(agents) != worlds:
        raise ValueError(f"{len(agents)} agents for {worlds} worlds: give one per world")
    spares = [spare_seed + w for w in range(worlds)]
    results: list[EpisodeEnd] = []
    for first in range(0, len(seeds), worlds):
        round_seeds = list(seeds[first : first + worlds])
        reset_seeds = round_seeds + spares[len(round_seeds) :]
        obs, infos = env.reset(seed=reset_seeds)
        reset_infos = [_world(infos, w) for w in range(worlds)]
        _started(agents, obs, reset_infos, range(worlds))
        ends: dict[int, EpisodeEnd] = {}
        steps = np.zeros(worlds, dtype=np.int64)
        while len(ends) < worlds:
            actions = np.stack([agents[w].act(_world(obs, w)) for w in range(worlds)])
            obs, rewards, terminated, truncated, infos = env.step(actions)
            steps += 1
            done = [int(w) for w in np.flatnonzero(terminated | truncated) if int(w) not in ends]
            for w in done:
                ends[w] = EpisodeEnd(
                    seed=reset_seeds[w],
                    steps=int(steps[w]),
                    final_reward=float(rewards[w]),
                    reset_info=reset_infos[w],
                    final_info=_world(infos, w),
                )
                hook = agents[w].on_end
                if hook is not None and w < len(round_seeds):
                    hook(ends[w])
            if done and len(ends) < worlds:
                mask = np.zeros(worlds, dtype=bool)
                mask[done] = True
                obs, infos = env.reset(seed=spares, options={"reset_mask": mask})
                _started(agents, obs, [_world(infos, w) for w in range(worlds)], done)
        results.extend(ends[w] for w in range(len(round_seeds)))
    return results


def _world(batch: Mapping[str, Any], w: int) -> dict[str, Any]:
    """World ``w``'s entries of a vector env's observation or info (without the ``_key`` masks)."""
    return {key: value[w] for key, value in batch.items() if not key.startswith("_")}


def _started(
    agents: Sequence[WorldAgent],
    obs: Mapping[str, np.ndarray],
    infos: Sequence[Mapping[str, Any]],
    worlds: Iterable[int],
) -> None:
    for w in worlds:
        hook = agents[w].on_reset
        if hook is not None:
            hook(_world(obs, w), infos[w])
