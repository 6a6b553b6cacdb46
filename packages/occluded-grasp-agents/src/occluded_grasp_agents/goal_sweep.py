"""Success of one policy across goal grasps: deterministic episodes at each perimeter value u.

A multi-grasp curriculum reports the goal range it has reached; a sweep measures what the policy
does at each grasp of that range (and beyond it), with the same episode seeds at every u. u runs
round the box's perimeter (see ``occluded_grasp_env.goals``); the fixed Ground grasp is u = 1.5,
the middle of the front face. ``occluded-grasp-eval POLICY --goals U [U ...]`` runs one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from occluded_grasp_agents.evaluate import run_episodes, summarize
from occluded_grasp_agents.io import atomic_path
from occluded_grasp_agents.rollout import ActFn

#: u covers the perimeter once: [0, 4].
PERIMETER: Final = (0.0, 4.0)


def check_goals(goals: Sequence[float]) -> None:
    bad = [u for u in goals if not PERIMETER[0] <= u <= PERIMETER[1]]
    if bad:
        raise ValueError(f"--goals {bad}: each u must be in [{PERIMETER[0]:g}, {PERIMETER[1]:g}]")


def check_labels(labels: Sequence[str], sweeps: int) -> None:
    """One legend label per sweep drawn (this one and each ``--compare``)."""
    if len(labels) != sweeps:
        raise ValueError(f"--labels: {len(labels)} given, need {sweeps} (this sweep and each --compare)")


def sweep(
    act: ActFn,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    goals: Sequence[float],
    episodes: int,
    *,
    lift: bool = False,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """One evaluation summary per goal u (``goal_range=[u, u]``), each with its ``u``."""
    check_goals(goals)
    rows = []
    for u in goals:
        summary = summarize(
            run_episodes(act, env_id, {**env_kwargs, "goal_range": [u, u]}, episodes, lift=lift)
        )
        rows.append({"u": u, **summary.to_json()})
        if log is not None:
            lift_text = "" if summary.lift_rate is None else f"  lift {summary.lift_rate:6.1%}"
            log(
                f"u = {u:5.3f}: success {summary.success_rate:6.1%}{lift_text}  "
                f"final reward {summary.mean_final_reward:7.3f}"
            )
    return rows


def plot_sweeps(results: Sequence[Mapping[str, Any]], labels: Sequence[str], path: Path) -> None:
    """Success against u, one line per sweep (each a ``--json`` payload of a goal sweep)."""
    check_labels(labels, len(results))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    for result, label in zip(results, labels, strict=True):
        rows = result["goals"]
        ax.plot([row["u"] for row in rows], [100 * row["success_rate"] for row in rows], "o-", label=label)
    ax.set(
        xlabel="goal grasp u (1.5: the fixed Ground grasp)", ylabel="success, % of episodes", ylim=(-3, 103)
    )
    episodes = sorted({row["episodes"] for result in results for row in result["goals"]})
    ax.set_title(f"{' / '.join(map(str, episodes))} deterministic episodes per goal", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
