"""Success of one policy across goal grasps: deterministic episodes at each perimeter value u.

A multi-grasp curriculum reports the goal range it has reached; this measures what the policy
does at each grasp of that range (and beyond it), with the same episode seeds at every u.
u runs round the box's perimeter (see ``occluded_grasp_env.goals``); the fixed Ground grasp is
u = 1.5, the middle of the front face.

    python scripts/goal_sweep.py POLICY --goals 1.0 1.25 1.5 1.75 2.0 --episodes 20 --lift \\
        --json sweep.json --png sweep.png [--compare earlier.json --labels new earlier]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from _demo_options import atomic_path

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.evaluate import run_episodes, summarize
from occluded_grasp_agents.io import write_json


def sweep(
    policy_name: str, env_id: str | None, goals: list[float], episodes: int, lift: bool
) -> dict[str, Any]:
    policy = load_policy(policy_name)
    env_id = env_id or policy.env_id
    rows = []
    for u in goals:
        kwargs = {**policy.env_kwargs, "goal_range": [u, u]}
        summary = summarize(run_episodes(policy.act, env_id, kwargs, episodes, lift=lift))
        rows.append({"u": u, **summary.to_json()})
        lift_text = "" if summary.lift_rate is None else f"  lift {summary.lift_rate:6.1%}"
        print(
            f"u = {u:5.3f}: success {summary.success_rate:6.1%}{lift_text}  "
            f"final reward {summary.mean_final_reward:7.3f}",
            flush=True,
        )
    return {
        "policy": policy_name,
        "env_id": env_id,
        "episodes_per_goal": episodes,
        "lift": lift,
        "goals": rows,
    }


def plot(results: list[dict[str, Any]], labels: list[str], path: Path) -> None:
    """Success against u, one line per sweep (the first is this run's, then any ``--compare``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    for result, label in zip(results, labels, strict=True):
        rows = result["goals"]
        u = [row["u"] for row in rows]
        ax.plot(u, [100 * row["success_rate"] for row in rows], "o-", label=label)
    ax.set(
        xlabel="goal grasp u (1.5: the fixed Ground grasp)", ylabel="success, % of episodes", ylim=(-3, 103)
    )
    episodes = sorted({result["episodes_per_goal"] for result in results})
    ax.set_title(f"{' / '.join(map(str, episodes))} deterministic episodes per goal", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("policy", help="checkpoint folder or pretrained policy name")
    parser.add_argument("--goals", type=float, nargs="+", required=True, help="perimeter values u in [0, 4]")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per goal (seeds 1000000 + i)")
    parser.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    parser.add_argument("--env-id", help="evaluate on this env instead of the one trained on")
    parser.add_argument("--json", type=Path, help="write the table here")
    parser.add_argument("--png", type=Path, help="plot success against u here")
    parser.add_argument(
        "--compare", type=Path, nargs="*", default=[], help="earlier --json sweeps to draw beside this one"
    )
    parser.add_argument("--labels", nargs="*", help="legend labels: this sweep's, then each --compare's")
    args = parser.parse_args(argv)
    bad = [u for u in args.goals if not 0.0 <= u <= 4.0]
    if bad:
        parser.error(f"--goals {bad}: each u must be in [0, 4]")
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    labels = args.labels or [args.policy, *(path.stem for path in args.compare)]
    if len(labels) != 1 + len(args.compare):
        parser.error(
            f"--labels: {len(labels)} given, need {1 + len(args.compare)} (this sweep and each --compare)"
        )
    try:
        earlier = [json.loads(path.read_text()) for path in args.compare]
    except (OSError, json.JSONDecodeError) as err:
        parser.error(f"--compare: {err}")
    result = sweep(args.policy, args.env_id, args.goals, args.episodes, args.lift)
    if args.json is not None:
        write_json(args.json, result)
    if args.png is not None:
        plot([result, *earlier], labels, args.png)
    if args.json is None:
        print(json.dumps(result["goals"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
