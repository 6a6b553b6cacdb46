"""Deterministic evaluation episodes, success rates with Wilson intervals, optional video."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from occluded_grasp_agents.media import VIDEO_SUFFIXES, write_video
from occluded_grasp_agents.rollout import ActFn, EpisodeEnd, WorldAgent, run_episode, run_vector_episodes

#: Evaluation episodes use seeds from here on, apart from any training seed.
EVAL_SEED_BASE = 1_000_000


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % (z = 1.96) Wilson score interval of a success rate; well-behaved at 0 and n."""
    if n <= 0:
        raise ValueError(f"n={n} must be > 0")
    if not 0 <= successes <= n:
        raise ValueError(f"successes={successes} must be within [0, {n}]")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # At 0 or n successes one bound is exactly 0 or 1; rounding would leave it a hair inside.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


@dataclass(frozen=True)
class Rate:
    """``hits`` of ``n`` as a rate with its 95 % Wilson interval."""

    hits: int
    n: int

    @property
    def rate(self) -> float:
        return self.hits / self.n

    @property
    def ci95(self) -> tuple[float, float]:
        return wilson_interval(self.hits, self.n)

    @classmethod
    def of(cls, flags: Iterable[bool | None]) -> Rate | None:
        """The rate of the True flags among the non-None ones; None if every flag is None."""
        known = [bool(f) for f in flags if f is not None]
        return cls(sum(known), len(known)) if known else None


@dataclass(frozen=True)
class EpisodeResult:
    seed: int
    success: bool
    final_reward: float
    occlusion_penalty: float
    pos_diff_cm: float
    rot_diff_deg: float
    lift_success: bool | None
    occlusion_type: int
    #: The episode was cut short by a physics blow-up (then never a success nor a lift).
    physics_error: bool = False


@dataclass(frozen=True)
class EvalSummary:
    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    mean_final_reward: float
    lift_rate: float | None
    lift_ci95: tuple[float, float] | None
    physics_errors: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def summarize(results: Sequence[EpisodeResult]) -> EvalSummary:
    if not results:
        raise ValueError("no episodes to summarize")
    success = Rate.of(r.success for r in results)
    lift = Rate.of(r.lift_success for r in results)
    assert success is not None
    return EvalSummary(
        episodes=len(results),
        success_rate=success.rate,
        success_ci95=success.ci95,
        mean_final_reward=float(np.mean([r.final_reward for r in results])),
        lift_rate=lift.rate if lift else None,
        lift_ci95=lift.ci95 if lift else None,
        physics_errors=sum(r.physics_error for r in results),
    )


def episode_result(end: EpisodeEnd, *, lift: bool) -> EpisodeResult:
    """What an evaluation records of one finished episode."""
    info = end.final_info
    return EpisodeResult(
        seed=end.seed,
        success=bool(info["is_success"]),
        final_reward=end.final_reward,
        occlusion_penalty=float(info["occlusion_penalty"]),
        pos_diff_cm=float(info["pos_diff_cm"]),
        rot_diff_deg=float(info["rot_diff_deg"]),
        lift_success=bool(info["lift_success"]) if lift else None,
        occlusion_type=int(info["occlusion_type"]),
        physics_error=end.physics_error,
    )


def run_episodes(
    act: ActFn,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    episodes: int,
    *,
    lift: bool = False,
    video: Path | None = None,
    camera: str = "sideview",
    seed_base: int = EVAL_SEED_BASE,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    num_envs: int = 1,
) -> list[EpisodeResult]:
    """``episodes`` deterministic episodes with seeds ``seed_base + i``.

    ``ranges`` overrides randomization ranges (a curriculum's current ones) before the first reset.
    ``num_envs > 1`` runs the episodes ``num_envs`` at a time in the batched vector env (the
    physics of a round on its threads); world i seeded s is the single env seeded s, so the
    results are the same episodes (no video there: the vector env does not render).
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    if not (isinstance(num_envs, int) and num_envs >= 1):
        raise ValueError(f"num_envs={num_envs!r} must be an int >= 1")
    if num_envs > 1 and video is not None:
        raise ValueError(f"video {video}: recording needs num_envs=1 (the vector env does not render)")
    if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video {video}: the file name must end in one of {list(VIDEO_SUFFIXES)}")
    kwargs = dict(env_kwargs)
    if lift:
        kwargs["lift_at_end"] = True
    if num_envs > 1:
        return _run_batched(act, env_id, kwargs, episodes, lift, seed_base, ranges, num_envs)
    if video is not None:
        kwargs.update(render_mode="rgb_array", camera=camera, width=352, height=352)
    env = gymnasium.make(env_id, **kwargs)
    if ranges:
        env.unwrapped.set_randomization_ranges(dict(ranges))  # type: ignore[attr-defined]
    frames: list[np.ndarray] = []

    def record(*_: Any) -> None:
        frames.append(np.asarray(env.render()))

    hooks = {"on_reset": record, "on_step": record} if video is not None else {}
    try:
        results = [
            episode_result(run_episode(env, act, seed_base + i, **hooks), lift=lift) for i in range(episodes)
        ]
    finally:
        env.close()
    if video is not None:
        write_video(Path(video), frames)
    return results


def _run_batched(
    act: ActFn,
    env_id: str,
    kwargs: Mapping[str, Any],
    episodes: int,
    lift: bool,
    seed_base: int,
    ranges: Mapping[str, tuple[float, float]] | None,
    num_envs: int,
) -> list[EpisodeResult]:
    """``run_episodes`` on the vector env: rounds of ``num_envs`` episodes, stepped together
    (``rollout.run_vector_episodes``)."""
    worlds = min(num_envs, episodes)
    # Any: Gymnasium's VectorEnv.reset is typed for one int seed; ours (as Gymnasium's own vector
    # envs at run time) takes one per world.
    env: Any = gymnasium.make_vec(
        env_id, num_envs=worlds, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kwargs
    )
    if ranges:
        env.unwrapped.set_randomization_ranges(dict(ranges))
    seeds = [seed_base + i for i in range(episodes)]
    agents = [WorldAgent(act)] * worlds
    try:
        ends = run_vector_episodes(env, agents, seeds, spare_seed=seed_base + episodes)
    finally:
        env.close()
    return [episode_result(end, lift=lift) for end in ends]
