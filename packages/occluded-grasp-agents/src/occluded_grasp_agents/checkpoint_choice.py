"""Choosing the checkpoint to ship among several runs, on validation episodes of its own.

Three sets of episode seeds stay apart. A run's training evaluations (the recipes: seeds
2,000,000 + i) choose its ``best_policy/``; the shipped numbers come from 1,000,000 + i
(``EVAL_SEED_BASE``). Choosing among runs on either set would let the choice see the episodes it
is judged by, or keep the luck that made one run's 20 evaluation episodes look best, so every
candidate is scored here on a third set, ``VALIDATION_SEED_BASE + i``, in every case it will be
reported in (the task under fast and reference physics, and any other task it must serve).
The selector's critic calibration rolls out on the same third set; neither reports a number.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from occluded_grasp_agents.evaluate import EvalSummary, run_episodes, summarize
from occluded_grasp_agents.rollout import ActFn

#: Validation episodes use seeds from here on: apart from the evaluation seeds (1,000,000 + i)
#: and the recipes' training evaluations (2,000,000 + i).
VALIDATION_SEED_BASE: Final[int] = 3_000_000
#: How the best candidate is chosen, as recorded in a shipped manifest.
RULE: Final[str] = (
    "highest worst-case success over the cases, then highest worst-case lift, "
    "then highest mean final reward; ties go to the candidate listed first"
)


@dataclass(frozen=True)
class EvaluationCase:
    """One setting a policy is evaluated in: a name (``fast``, ``reference``, an env id)."""

    name: str
    env_id: str
    env_kwargs: Mapping[str, Any]


def evaluation_cases(
    env_id: str, env_kwargs: Mapping[str, Any], also: Sequence[str] = ()
) -> list[EvaluationCase]:
    """The task under fast and reference physics, then each of ``also`` with the same settings."""
    cases = [
        EvaluationCase("fast", env_id, dict(env_kwargs)),
        EvaluationCase("reference", env_id, {**env_kwargs, "physics": "reference"}),
    ]
    if len(set(also)) != len(also) or env_id in also:
        raise ValueError(f"also={list(also)}: each env id once, and not the policy's own ({env_id})")
    return cases + [EvaluationCase(other, other, dict(env_kwargs)) for other in also]


@dataclass(frozen=True)
class CandidateScore:
    """A candidate checkpoint's validation summaries, one per case."""

    checkpoint: str
    env_steps: int
    cases: Mapping[str, EvalSummary]

    def key(self) -> tuple[float, float, float]:
        """What ``choose`` ranks by (``RULE``): worst success, worst lift, mean final reward."""
        summaries = list(self.cases.values())
        if not summaries:
            raise ValueError(f"{self.checkpoint}: no validation cases")
        lifts = [s.lift_rate if s.lift_rate is not None else 0.0 for s in summaries]
        rewards = [s.mean_final_reward for s in summaries]
        return (min(s.success_rate for s in summaries), min(lifts), sum(rewards) / len(rewards))

    def to_json(self) -> dict[str, Any]:
        return {
            "checkpoint": self.checkpoint,
            "env_steps": self.env_steps,
            "cases": {
                name: {
                    "success_rate": s.success_rate,
                    "lift_rate": s.lift_rate,
                    "mean_final_reward": s.mean_final_reward,
                }
                for name, s in self.cases.items()
            },
        }


def score_candidate(
    act: ActFn,
    checkpoint: str,
    env_steps: int,
    cases: Sequence[EvaluationCase],
    episodes: int,
    *,
    num_envs: int = 1,
) -> CandidateScore:
    """``episodes`` validation episodes with grasp-and-lift per case (seeds ``VALIDATION_SEED_BASE + i``)."""
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"validation episodes={episodes!r} must be an int >= 1")
    summaries = {
        case.name: summarize(
            run_episodes(
                act,
                case.env_id,
                case.env_kwargs,
                episodes,
                lift=True,
                seed_base=VALIDATION_SEED_BASE,
                num_envs=num_envs,
            )
        )
        for case in cases
    }
    return CandidateScore(checkpoint, env_steps, summaries)


def choose(scores: Sequence[CandidateScore]) -> CandidateScore:
    """The best candidate by ``CandidateScore.key``; the first listed among equals."""
    if not scores:
        raise ValueError("no candidates to choose from")
    best = scores[0]
    for score in scores[1:]:
        if score.key() > best.key():
            best = score
    return best
