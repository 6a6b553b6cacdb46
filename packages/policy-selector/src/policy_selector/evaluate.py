"""Evaluating a selector over scenarios: the DeepRob report's Tables II/III for our system.

Each scenario is one registered env (``policy_selector.scenarios``). An episode records which
policy the selector chose, which one it should have chosen, success, lift success, the final
reward and whether the physics blew up.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, Rate
from occluded_grasp_agents.media import write_video
from occluded_grasp_agents.rollout import EpisodeEnd, WorldAgent, run_episode, run_vector_episodes
from occluded_grasp_env import OCCLUSION_TYPES, REWARD_ARGUMENTS
from policy_selector.scenarios import SCENARIOS, expected_policy, scenario_env_id, shared_version
from policy_selector.selector_policy import SelectorPolicy

__all__ = ["SCENARIOS", "ScenarioSummary", "SelectorEpisode", "run_scenario", "summarize_scenario"]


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
    #: The episode was cut short by a physics blow-up (then never a success nor a lift).
    physics_error: bool = False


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
    physics_errors: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def shared_env_kwargs(policy: SelectorPolicy) -> dict[str, Any]:
    """The env arguments every candidate policy was trained with; they must agree.

    One env runs whichever policy is chosen, so the controller and observation layout must be
    the same for all of them. Arguments that only weigh the reward
    (``occluded_grasp_env.REWARD_ARGUMENTS``) do not change what a policy does; they are left
    out of the comparison and of the result (the env runs with its default reward).
    """
    kwargs_by_name: dict[str, dict[str, Any]] = {}
    for name, candidate in policy.policies.items():
        kwargs = getattr(candidate, "env_kwargs", None)
        given = dict(kwargs) if isinstance(kwargs, Mapping) else {}
        kwargs_by_name[name] = {k: v for k, v in given.items() if k not in REWARD_ARGUMENTS}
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
    num_envs: int = 1,
    ranges: Mapping[str, tuple[float, float]] | None = None,
) -> list[SelectorEpisode]:
    """``episodes`` deterministic episodes (seeds ``seed_base + i``) of one scenario.

    ``ranges`` overrides the scenario's randomization ranges (``occluded_grasp_env.Randomization``
    names; a range of one value fixes it, as a grid cell does).

    With ``video``, the first ``video_episodes`` episodes (all by default) are rendered, captioned
    with the chosen policy, and written there; ``frames``, if given, receives the same frames.
    ``num_envs > 1`` plays them ``num_envs`` at a time in the batched vector env, each world with
    its own copy of ``policy``: the same episodes, faster (no video there).
    """
    env_id = scenario_env_id(scenario, shared_version(policy.policies.values()))
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    if not (isinstance(num_envs, int) and num_envs >= 1):
        raise ValueError(f"num_envs={num_envs!r} must be an int >= 1")
    if num_envs > 1 and (video is not None or frames is not None):
        raise ValueError("video needs num_envs=1 (the vector env does not render)")
    kwargs = {**shared_env_kwargs(policy), **(env_kwargs or {})}
    if lift:
        kwargs["lift_at_end"] = True
    if num_envs > 1:
        return _run_batched(policy, env_id, kwargs, episodes, lift, seed_base, num_envs, ranges)
    if video is not None:
        kwargs.update(render_mode="rgb_array", camera=camera, width=size, height=size)
    env = gymnasium.make(env_id, **kwargs)
    if ranges:
        env.unwrapped.set_randomization_ranges(dict(ranges))  # type: ignore[attr-defined]
    recorded: list[np.ndarray] = [] if frames is None else frames
    to_record = episodes if video_episodes is None else video_episodes
    results: list[SelectorEpisode] = []

    def reset(_: object, info: Mapping[str, Any]) -> None:
        policy.reset(info)

    try:
        for i in range(episodes):
            if video is not None and i < to_record:
                camera_man = _CaptionedFrames(env, policy, f"{scenario} #{i}", recorded)
                end = run_episode(
                    env, camera_man.act, seed_base + i, on_reset=reset, on_step=camera_man.on_step
                )
            else:
                end = run_episode(env, policy.act, seed_base + i, on_reset=reset)
            results.append(_episode(end, policy, lift))
    finally:
        env.close()
    if video is not None and recorded:
        write_video(Path(video), recorded)
    return results


def _run_batched(
    policy: SelectorPolicy,
    env_id: str,
    kwargs: Mapping[str, Any],
    episodes: int,
    lift: bool,
    seed_base: int,
    num_envs: int,
    ranges: Mapping[str, tuple[float, float]] | None = None,
) -> list[SelectorEpisode]:
    """``run_scenario`` on the vector env. Each world runs its own deep copy of the policy: a
    selector (and any policy) keeps per-episode state, which worlds must not share."""
    worlds = min(num_envs, episodes)
    env: Any = gymnasium.make_vec(
        env_id, num_envs=worlds, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kwargs
    )
    if ranges:
        env.unwrapped.set_randomization_ranges(dict(ranges))
    recorded: dict[int, SelectorEpisode] = {}

    def agent(world_policy: SelectorPolicy) -> WorldAgent:
        def on_reset(_: object, info: Mapping[str, Any]) -> None:
            world_policy.reset(info)

        def on_end(end: EpisodeEnd) -> None:
            recorded[end.seed] = _episode(end, world_policy, lift)

        return WorldAgent(world_policy.act, on_reset=on_reset, on_end=on_end)

    seeds = [seed_base + i for i in range(episodes)]
    try:
        run_vector_episodes(
            env, [agent(copy.deepcopy(policy)) for _ in range(worlds)], seeds, spare_seed=seed_base + episodes
        )
    finally:
        env.close()
    return [recorded[seed] for seed in seeds]


def _episode(end: EpisodeEnd, policy: SelectorPolicy, lift: bool) -> SelectorEpisode:
    """The record of an episode that just ended, with the choice ``policy`` made in it."""
    info = end.final_info
    occlusion = OCCLUSION_TYPES[int(end.reset_info["occlusion_type"])]
    return SelectorEpisode(
        seed=end.seed,
        occlusion=occlusion,
        chosen=policy.chosen,
        expected=expected_policy(occlusion),
        reason=policy.reason,
        success=bool(info["is_success"]),
        lift_success=bool(info["lift_success"]) if lift else None,
        final_reward=end.final_reward,
        physics_error=end.physics_error,
    )


class _CaptionedFrames:
    """Renders an episode's frames, each captioned with the policy the selector has chosen."""

    def __init__(
        self, env: gymnasium.Env[Any, Any], policy: SelectorPolicy, title: str, frames: list[np.ndarray]
    ) -> None:
        self.env, self.policy, self.title, self.frames = env, policy, title, frames

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        first = self.policy.decision is None
        action = self.policy.act(observation)  # the first call makes the selector's decision
        if first:
            self.frames.append(self._frame())
        return action

    def on_step(self, _: object) -> None:
        self.frames.append(self._frame())

    def _frame(self) -> np.ndarray:
        return caption(np.asarray(self.env.render()), f"{self.title}: {self.policy.chosen}")


def summarize_scenario(scenario: str, results: Sequence[SelectorEpisode]) -> ScenarioSummary:
    if not results:
        raise ValueError("no episodes to summarize")
    success = Rate.of(r.success for r in results)
    right = Rate.of(r.chosen == r.expected for r in results)
    lift = Rate.of(r.lift_success for r in results)
    assert success is not None and right is not None
    rewards = np.array([r.final_reward for r in results])
    return ScenarioSummary(
        scenario=scenario,
        episodes=len(results),
        success_rate=success.rate,
        success_ci95=success.ci95,
        lift_rate=lift.rate if lift else None,
        lift_ci95=lift.ci95 if lift else None,
        selection_accuracy=right.rate,
        selection_ci95=right.ci95,
        gave_up=sum(r.chosen is None for r in results),
        mean_final_reward=float(rewards.mean()),
        final_reward_ci95=mean_interval(rewards),
        physics_errors=sum(r.physics_error for r in results),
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
