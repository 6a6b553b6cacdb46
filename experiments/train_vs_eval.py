"""The stochastic policy's success in training beside the deterministic evaluations, per run.

    python experiments/train_vs_eval.py docs/results/recipes/NAME/seed-0 [...] [--from-step 24000]

For each evaluation: the share of the training episodes that began at the task's start and
ended in success over the interval before it (what the sampling actor achieves), and the
evaluation's success (the deterministic actor on the run's held-out evaluation seeds). Then, over the
evaluations from ``--from-step`` on, how far consecutive values move: the mean absolute change
from one evaluation to the next, for each series, beside what sampling alone would give if the
success probability held still at the series' mean (``sampling_change``). A deterministic actor
that follows what the sampling actor has learnt moves about as much as its sampling noise; one
that swings far more flips on something the training share averages over. Assumes one training
episode per logged batch (``--num-envs 1``), as ``screen_table.py``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
from pathlib import Path

from screen_table import read_csv, restart_flags


def interval_rates(run: Path) -> list[tuple[int, int, int, float]]:
    """``(eval_step, start_episodes, start_successes, eval_success)`` for each evaluation."""
    evals = read_csv(run, "eval/success_rate")
    was_restarted = {step: value > 0 for step, value in restart_flags(run)}
    train = [
        (step, value > 0)
        for step, value in read_csv(run, "train/train_success")
        if not was_restarted.get(step)
    ]
    rows, previous = [], 0
    for step, success in evals:
        window = [won for logged, won in train if previous < logged <= step]
        rows.append((step, len(window), sum(window), success))
        previous = step
    return rows


def mean_step_change(values: list[float]) -> float:
    """Mean absolute change between consecutive values (0 for fewer than two)."""
    changes = [abs(b - a) for a, b in itertools.pairwise(values)]
    return sum(changes) / len(changes) if changes else 0.0


def sampling_change(probability: float, episodes: float) -> float:
    """Expected absolute difference of two success shares of ``episodes`` episodes each, drawn
    with the same ``probability`` (normal approximation: E|X − Y| = σ·√2·√(2/π))."""
    sigma = math.sqrt(probability * (1.0 - probability) / episodes)
    return sigma * math.sqrt(2.0) * math.sqrt(2.0 / math.pi)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument(
        "--from-step", type=int, default=0, help="first evaluation step of the change summary"
    )
    args = parser.parse_args()
    for run in args.runs:
        rows = interval_rates(run)
        if not rows:
            raise SystemExit(f"{run}: no eval/success_rate log (a run folder or a published copy of one)")
        print(f"{run}\n  eval step | training from the start | evaluation")
        for step, episodes, successes, success in rows:
            share = (
                f"{successes:>2}/{episodes:<2} = {100 * successes / episodes:3.0f} %" if episodes else "none"
            )
            print(f"  {step:>9,} | {share:>22} | {100 * success:5.0f} %")
        late = [(n, won / n, success) for step, n, won, success in rows if step >= args.from_step and n]
        if not late:
            continue
        shares, evaluations = [share for _, share, _ in late], [success for _, _, success in late]
        train_episodes = sum(n for n, _, _ in late) / len(late)
        eval_episodes = json.loads((run / "config.json").read_text())["eval_episodes"]
        print(
            f"  from {args.from_step:,}: mean change between evaluations, in points (sampling alone): "
            f"training share {100 * mean_step_change(shares):.0f} "
            f"({100 * sampling_change(statistics.fmean(shares), train_episodes):.0f}), "
            f"evaluation {100 * mean_step_change(evaluations):.0f} "
            f"({100 * sampling_change(statistics.fmean(evaluations), eval_episodes):.0f})"
        )


if __name__ == "__main__":
    main()
