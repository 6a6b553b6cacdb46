"""Deterministic evaluation episodes, success rates with Wilson intervals, optional video."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

#: Evaluation episodes use seeds from here on, apart from any training seed.
EVAL_SEED_BASE = 1_000_000
VIDEO_SUFFIXES = (".mp4", ".gif")

ActFn = Callable[[Mapping[str, np.ndarray]], np.ndarray]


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
class EpisodeResult:
    seed: int
    success: bool
    final_reward: float
    occlusion_penalty: float
    pos_diff_cm: float
    rot_diff_deg: float
    lift_success: bool | None
    occlusion_type: int


@dataclass(frozen=True)
class EvalSummary:
    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    mean_final_reward: float
    lift_rate: float | None
    lift_ci95: tuple[float, float] | None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def summarize(results: list[EpisodeResult]) -> EvalSummary:
    n = len(results)
    wins = sum(r.success for r in results)
    lifts = [r.lift_success for r in results if r.lift_success is not None]
    return EvalSummary(
        episodes=n,
        success_rate=wins / n,
        success_ci95=wilson_interval(wins, n),
        mean_final_reward=float(np.mean([r.final_reward for r in results])),
        lift_rate=(sum(lifts) / len(lifts)) if lifts else None,
        lift_ci95=wilson_interval(sum(lifts), len(lifts)) if lifts else None,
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
) -> list[EpisodeResult]:
    """``episodes`` deterministic episodes with seeds ``seed_base + i``.

    ``ranges`` overrides randomization ranges (a curriculum's current ones) before the first reset.
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video {video}: the file name must end in one of {list(VIDEO_SUFFIXES)}")
    kwargs = dict(env_kwargs)
    if lift:
        kwargs["lift_at_end"] = True
    if video is not None:
        kwargs.update(render_mode="rgb_array", camera=camera, width=352, height=352)
    env = gymnasium.make(env_id, **kwargs)
    if ranges:
        env.unwrapped.set_randomization_ranges(dict(ranges))  # type: ignore[attr-defined]
    frames: list[np.ndarray] = []
    results = []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed_base + i)
            if video is not None:
                frames.append(np.asarray(env.render()))
            done = False
            reward = 0.0
            while not done:
                obs, reward_value, terminated, truncated, info = env.step(act(obs))
                reward = float(reward_value)
                done = terminated or truncated
                if video is not None:
                    frames.append(np.asarray(env.render()))
            results.append(
                EpisodeResult(
                    seed=seed_base + i,
                    success=bool(info["is_success"]),
                    final_reward=reward,
                    occlusion_penalty=float(info["occlusion_penalty"]),
                    pos_diff_cm=float(info["pos_diff"]),
                    rot_diff_deg=float(info["rot_diff"]),
                    lift_success=bool(info["lift_success"]) if lift else None,
                    occlusion_type=int(info["occlusion_type"]),
                )
            )
    finally:
        env.close()
    if video is not None:
        write_video(Path(video), frames)
    return results


def write_video(path: Path, frames: list[np.ndarray], fps: int = 4) -> None:
    """MP4 or GIF by suffix, written to a temporary sibling and renamed."""
    import imageio.v3 as iio

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
    if path.suffix.lower() == ".gif":
        iio.imwrite(tmp, np.stack(frames), duration=1000 / fps, loop=0, extension=".gif")
    else:
        iio.imwrite(tmp, np.stack(frames), fps=fps, extension=".mp4")
    os.replace(tmp, path)
