"""Evaluating a selector over scenarios: the DeepRob report's Tables II/III for our system.

Each scenario is one registered env (``mixed`` draws the occlusion type per episode). An episode
records which policy the selector chose, which one it should have chosen (the ground policy for
ground occlusion, the top-grasp policy otherwise), success, lift success and the final reward.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Final

import gymnasium
import numpy as np

from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, wilson_interval, write_video
from occluded_grasp_env import OCCLUSION_TYPES
from policy_selector.selector_policy import SelectorPolicy

SCENARIOS: Final[dict[str, str]] = {
    "ground": "OccludedGrasp-Ground-v0",
    "side": "OccludedGrasp-Side-v0",
    "none": "OccludedGrasp-None-v0",
    "mixed": "OccludedGrasp-Mixed-v0",
}
#: The policy that should serve each occlusion type (the report's pairing).
EXPECTED_POLICY: Final[dict[str, str]] = {"ground": "ground", "side": "side", "none": "side"}


@dataclass(frozen=True)
class SelectorEpisode:
    seed: int
    occlusion: str
    chosen: str | None
    expected: str
    reason: str
    success: bool
    lift_success: bool | None
    final_reward: float


@dataclass(frozen=True)
class ScenarioSummary:
    scenario: str
    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    lift_rate: float | None
    lift_ci95: tuple[float, float] | None
    selection_accuracy: float
    selection_ci95: tuple[float, float]
    gave_up: int
    mean_final_reward: float
    final_reward_ci95: tuple[float, float]

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def shared_env_kwargs(policy: SelectorPolicy) -> dict[str, Any]:
    """The env arguments every candidate policy was trained with; they must agree.

    One env runs whichever policy is chosen, so the controller and observation layout must be
    the same for all of them.
    """
    kwargs_by_name: dict[str, dict[str, Any]] = {}
    for name, candidate in policy.policies.items():
        kwargs = getattr(candidate, "env_kwargs", None)
        kwargs_by_name[name] = dict(kwargs) if isinstance(kwargs, Mapping) else {}
    first_name, first = next(iter(kwargs_by_name.items()))
    for name, kwargs in kwargs_by_name.items():
        if kwargs != first:
            raise ValueError(
                f"policies {first_name!r} and {name!r} were trained with different env arguments "
                f"({first} vs {kwargs}); one env cannot run both"
            )
    return first


def run_scenario(
    policy: SelectorPolicy,
    scenario: str,
    episodes: int,
    *,
    lift: bool = False,
    video: Path | None = None,
    camera: str = "sideview",
    size: int = 352,
    video_episodes: int | None = None,
    frames: list[np.ndarray] | None = None,
    seed_base: int = EVAL_SEED_BASE,
    env_kwargs: Mapping[str, Any] | None = None,
) -> list[SelectorEpisode]:
    """``episodes`` deterministic episodes (seeds ``seed_base + i``) of one scenario.

    With ``video``, the first ``video_episodes`` episodes (all by default) are rendered, captioned
    with the chosen policy, and written there; ``frames``, if given, receives the same frames.
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario={scenario!r}; allowed: {list(SCENARIOS)}")
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    kwargs = {**shared_env_kwargs(policy), **(env_kwargs or {})}
    if lift:
        kwargs["lift_at_end"] = True
    if video is not None:
        kwargs.update(render_mode="rgb_array", camera=camera, width=size, height=size)
    env = gymnasium.make(SCENARIOS[scenario], **kwargs)
    recorded: list[np.ndarray] = [] if frames is None else frames
    to_record = episodes if video_episodes is None else video_episodes
    results: list[SelectorEpisode] = []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed_base + i)
            policy.reset(info)
            occlusion = OCCLUSION_TYPES[int(info["occlusion_type"])]
            record = video is not None and i < to_record
            done, reward, step = False, 0.0, 0
            while not done:
                action = policy.act(obs)  # the first call makes the selector's decision
                label = f"{scenario} #{i}: {policy.chosen}"
                if record and step == 0:
                    recorded.append(caption(np.asarray(env.render()), label))
                obs, reward_value, terminated, truncated, info = env.step(action)
                reward, done, step = float(reward_value), terminated or truncated, step + 1
                if record:
                    recorded.append(caption(np.asarray(env.render()), label))
            results.append(
                SelectorEpisode(
                    seed=seed_base + i,
                    occlusion=occlusion,
                    chosen=policy.chosen,
                    expected=EXPECTED_POLICY[occlusion],
                    reason=policy.reason,
                    success=bool(info["is_success"]),
                    lift_success=bool(info["lift_success"]) if lift else None,
                    final_reward=reward,
                )
            )
    finally:
        env.close()
    if video is not None and recorded:
        write_video(Path(video), recorded)
    return results


def summarize_scenario(scenario: str, results: Sequence[SelectorEpisode]) -> ScenarioSummary:
    n = len(results)
    if n == 0:
        raise ValueError("no episodes to summarize")
    wins = sum(r.success for r in results)
    right = sum(r.chosen == r.expected for r in results)
    lifts = [r.lift_success for r in results if r.lift_success is not None]
    rewards = np.array([r.final_reward for r in results])
    return ScenarioSummary(
        scenario=scenario,
        episodes=n,
        success_rate=wins / n,
        success_ci95=wilson_interval(wins, n),
        lift_rate=sum(lifts) / len(lifts) if lifts else None,
        lift_ci95=wilson_interval(sum(lifts), len(lifts)) if lifts else None,
        selection_accuracy=right / n,
        selection_ci95=wilson_interval(right, n),
        gave_up=sum(r.chosen is None for r in results),
        mean_final_reward=float(rewards.mean()),
        final_reward_ci95=mean_interval(rewards),
    )


def mean_interval(values: np.ndarray, z: float = 1.96) -> tuple[float, float]:
    """Normal-approximation 95 % interval of a mean (a single value gives a zero-width one)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return (mean, mean)
    half = z * float(np.std(values, ddof=1)) / math.sqrt(len(values))
    return (mean - half, mean + half)


def format_table(selector: str, summaries: Sequence[ScenarioSummary]) -> str:
    """A plain-text table in the layout of the report's Tables II/III, with 95 % intervals."""

    def rate(value: float | None, ci: tuple[float, float] | None) -> str:
        if value is None or ci is None:
            return "—"
        return f"{value:6.1%} ({ci[0]:.0%}–{ci[1]:.0%})"

    header = ["scenario", "episodes", "success", "lift success", "right policy", "final reward"]
    rows = [
        [
            s.scenario,
            str(s.episodes),
            rate(s.success_rate, s.success_ci95),
            rate(s.lift_rate, s.lift_ci95),
            rate(s.selection_accuracy, s.selection_ci95),
            f"{s.mean_final_reward:6.2f} ({s.final_reward_ci95[0]:.2f}…{s.final_reward_ci95[1]:.2f})",
        ]
        for s in summaries
    ]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [f"selector: {selector}"]
    lines += [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)) for row in [header, *rows]
    ]
    return "\n".join(lines)


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """The frame with ``text`` drawn on a dark strip at its top (for the videos)."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(image)
    draw.rectangle((0, 0, image.width, 14), fill=(0, 0, 0))
    draw.text((4, 2), text, fill=(255, 255, 255))
    return np.asarray(image)
