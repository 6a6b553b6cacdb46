"""Choose a checkpoint among finished training runs, evaluate it, and ship it as a named policy.

    python scripts/ship_policy.py RUN_DIR [RUN_DIR ...] --name ground
        [--checkpoint best_policy policy evaluations] [--min-training-success 0.9]
        [--validation-episodes 50] [--episodes 100]
        [--also OccludedGrasp-None-v1] [--command "occluded-grasp-train ... --seed {seed} ..."]
        [--dry-run]

Candidates are each run's ``--checkpoint`` folders: ``best_policy``, the final ``policy``, and with
``evaluations`` every evaluation's policy a run kept (``--keep-eval-policies``) whose training
evaluation reached ``--min-training-success``; the same weights count once. With more than one
candidate, each is scored on validation episodes of its own
(``occluded_grasp_agents.checkpoint_choice``: seeds 3,000,000 + i, in every case below) and the
best by its rule is shipped; the choice never sees the evaluation episodes.
The chosen one then runs the evaluations the results page reports, each with grasp-and-lift
after the policy phase (the trained env with fast physics, the same under
``physics="reference"``, and any ``--also`` envs; seeds 1,000,000 + i), and the script writes,
each atomically:

* ``packages/occluded-grasp-agents/src/occluded_grasp_agents/pretrained/NAME/``: the weights and
  the manifest, extended with the evaluation, the training summary and the machine;
* ``docs/results/NAME/``: the checkpoint's training settings, the run's scalar CSV logs, its
  curves and the evaluation JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "packages/occluded-grasp-agents/src/occluded_grasp_agents/pretrained"
DOCS = ROOT / "docs/results"
SHIPPED_SCALARS = (
    "eval/success_rate",
    "eval/mean_final_reward",
    "time/wall_seconds",
    "train/train_final_reward",
    "train/alpha",
)


def training_summary(run: Path, threshold: float = 0.9) -> dict[str, Any]:
    """Env steps and wall time of the first evaluation at or above ``threshold``, from history.json."""
    history = json.loads((run / "history.json").read_text())
    first = next((row for row in history if row["success_rate"] >= threshold), None)
    last = history[-1]
    return {
        "evaluations": len(history),
        "eval_episodes": last["episodes"],
        "first_at_or_above": threshold,
        "first_env_steps": first["env_steps"] if first else None,
        "first_wall_minutes": round(first["wall_seconds"] / 60, 1) if first else None,
        "final_env_steps": last["env_steps"],
        "final_wall_minutes": round(last["wall_seconds"] / 60, 1),
        "final_success_rate": last["success_rate"],
    }


def evaluate(policy: Any, episodes: int, also: list[str]) -> dict[str, Any]:
    from occluded_grasp_agents.checkpoint_choice import evaluation_cases
    from occluded_grasp_agents.evaluate import run_episodes, summarize

    # The policy-phase success is decided before the lift starts, so one run gives both numbers.
    out = {}
    for case in evaluation_cases(policy.env_id, policy.env_kwargs, also):
        name, env_id, kwargs = case.name, case.env_id, dict(case.env_kwargs)
        start = time.perf_counter()
        results = run_episodes(policy.act, env_id, kwargs, episodes, lift=True)
        summary = summarize(results)
        out[name] = {
            "env_id": env_id,
            "env_kwargs": kwargs,
            **summary.to_json(),
            "first_seed": results[0].seed,
            "failed_seeds": [r.seed for r in results if not r.success],
            "lift_failed_seeds": [r.seed for r in results if not r.lift_success],
        }
        lift_text = f", lift {summary.lift_rate:.0%}" if summary.lift_rate is not None else ""
        seconds = time.perf_counter() - start
        print(
            f"{name:15s} {env_id}: success {summary.success_rate:.0%}{lift_text} ({seconds:.0f} s)",
            flush=True,
        )
    return out


def list_candidates(
    runs: list[Path], checkpoints: list[str], min_training_success: float
) -> list[tuple[Path, str]]:
    """(run, checkpoint folder) pairs, each set of actor weights once; SystemExit names a
    missing folder."""
    from occluded_grasp_agents.trainer import EVALUATIONS_DIR

    candidates, seen = [], set()
    for run in runs:
        for name in dict.fromkeys(checkpoints):
            if name == "evaluations":
                kept = sorted((run / EVALUATIONS_DIR).glob("*/manifest.json"))
                if not kept:
                    raise SystemExit(f"{run}: no {EVALUATIONS_DIR}/ (train with --keep-eval-policies)")
                folders = [
                    f"{EVALUATIONS_DIR}/{m.parent.name}"
                    for m in kept
                    if json.loads(m.read_text())["last_eval"]["success_rate"] >= min_training_success
                ]
            else:
                folders = [name]
            for folder in folders:
                manifest = run / folder / "manifest.json"
                if not manifest.is_file():
                    raise SystemExit(f"{run}: no {folder}/manifest.json (not a training run folder)")
                actor = json.loads(manifest.read_text())["files"]["actor.safetensors"]
                if actor not in seen:
                    seen.add(actor)
                    candidates.append((run, folder))
    if not candidates:
        raise SystemExit(f"no candidates: no kept evaluation reached {min_training_success:.0%}")
    return candidates


def choose_candidate(
    candidates: list[tuple[Path, str]], episodes: int, also: list[str]
) -> tuple[Path, str, dict[str, Any] | None]:
    """The candidate to ship and the record of the choice (None with one candidate)."""
    from occluded_grasp_agents.checkpoint_choice import (
        RULE,
        VALIDATION_SEED_BASE,
        choose,
        evaluation_cases,
        score_candidate,
    )
    from occluded_grasp_agents.policy import load_policy

    if len(candidates) == 1:
        return (*candidates[0], None)
    scores = []
    for run, checkpoint in candidates:
        policy = load_policy(run / checkpoint)
        start = time.perf_counter()
        cases = evaluation_cases(policy.env_id, policy.env_kwargs, also)
        score = score_candidate(
            policy.act, str(run / checkpoint), policy.manifest["env_steps"], cases, episodes
        )
        scores.append(score)
        worst = score.key()
        print(
            f"validate {run / checkpoint} ({score.env_steps} steps): worst success {worst[0]:.0%}, "
            f"worst lift {worst[1]:.0%} ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    best = choose(scores)
    chosen = candidates[scores.index(best)]
    record = {
        "rule": RULE,
        "validation_episodes": episodes,
        "validation_first_seed": VALIDATION_SEED_BASE,
        "chosen": best.checkpoint,
        "candidates": [score.to_json() for score in scores],
    }
    return (*chosen, record)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "runs", type=Path, nargs="+", help="finished run folders (occluded-grasp-train --out)"
    )
    parser.add_argument("--name", required=True, help="pretrained policy name, e.g. ground")
    parser.add_argument(
        "--checkpoint",
        nargs="+",
        default=["best_policy"],
        choices=("best_policy", "policy", "evaluations"),
        help="candidates per run: its best evaluated policy, its latest one, every kept evaluation's",
    )
    parser.add_argument(
        "--min-training-success",
        type=float,
        default=0.9,
        help="with --checkpoint evaluations: the kept evaluations' least training success",
    )
    parser.add_argument(
        "--validation-episodes", type=int, default=50, help="validation episodes per case and candidate"
    )
    parser.add_argument("--episodes", type=int, default=100, help="episodes per evaluation")
    parser.add_argument("--also", nargs="*", default=[], help="more env ids to evaluate on (with lift)")
    parser.add_argument(
        "--command",
        default="",
        help="the training command, recorded in the manifest ({seed} becomes the chosen run's seed)",
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="choose and evaluate, print what would be shipped as JSON, write nothing",
    )
    args = parser.parse_args(argv)
    if not args.name.isidentifier():
        parser.error(f"--name {args.name!r}: must be a plain identifier")
    if args.validation_episodes < 1:
        parser.error(f"--validation-episodes {args.validation_episodes}: must be >= 1")
    if not 0.0 <= args.min_training_success <= 1.0:
        parser.error(f"--min-training-success {args.min_training_success}: must be within [0, 1]")
    candidates = list_candidates(args.runs, args.checkpoint, args.min_training_success)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from occluded_grasp_agents.checkpoint import ACTOR_FILE, CRITIC_FILE
    from occluded_grasp_agents.io import write_folder_atomically, write_json
    from occluded_grasp_agents.machine import describe_machine
    from occluded_grasp_agents.plot import plot_runs
    from occluded_grasp_agents.policy import load_policy

    run, checkpoint, selection = choose_candidate(candidates, args.validation_episodes, args.also)
    source = run / checkpoint
    policy = load_policy(source)
    evaluation = evaluate(policy, args.episodes, args.also)
    seed = policy.manifest["train_config"]["seed"]
    extra = {
        "evaluation": evaluation,
        "training": {
            **training_summary(run),
            "checkpoint": checkpoint,
            "checkpoint_env_steps": policy.manifest["env_steps"],
            "command": args.command.replace("{seed}", str(seed)),
            **({"selection": selection} if selection is not None else {}),
        },
        "machine": describe_machine(),
    }

    if args.dry_run:
        print(json.dumps({"would_ship": str(source), **extra}, indent=2))
        return 0

    def fill_policy(tmp: Path) -> None:
        for name in (ACTOR_FILE, CRITIC_FILE):
            shutil.copy2(source / name, tmp / name)
        write_json(tmp / "manifest.json", {**policy.manifest, **extra})

    def fill_docs(tmp: Path) -> None:
        # The checkpoint's own settings: a run resumed with a new --total-steps keeps the
        # config.json it was started with.
        write_json(tmp / "config.json", policy.manifest["train_config"])
        for scalar in SHIPPED_SCALARS:
            csv = run / "logs" / "csv" / "scalars" / f"{scalar}.csv"
            if csv.is_file():
                shutil.copy2(csv, tmp / (scalar.replace("/", "_") + ".csv"))
        plot_runs([run], tmp / "curves.png")
        write_json(tmp / "evaluation.json", extra)

    write_folder_atomically(PRETRAINED / args.name, fill_policy)
    write_folder_atomically(DOCS / args.name, fill_docs)
    load_policy(PRETRAINED / args.name)  # the shipped folder must load (hashes, shapes)
    print(f"shipped {PRETRAINED / args.name} and {DOCS / args.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
