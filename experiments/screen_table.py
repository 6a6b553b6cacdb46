"""One markdown row per run of recipe screens, from the runs' CSV logs (live runs or published copies).

    python experiments/screen_table.py docs/results/recipes/NAME/seed-0 [...] [--label NAME=LABEL ...]

Columns: env steps logged, evaluations (success; with ``--actor-ema``, the averaged actor's,
then the live actor's on the same episodes), first and count of successful training
episodes that began at the task's start, best mean final reward of an evaluation, and, where
the run used the start-state curriculum, the share of restarted training episodes (and how many
of them succeeded; logs from before the per-episode flag are realigned, see ``row``), and the
wall minutes at the last evaluation (``history.json``). Assumes one training episode per logged
batch (``--num-envs 1``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def read_csv(run: Path, name: str) -> list[tuple[int, float]]:
    """``(env_step, value)`` rows of one scalar; published copies flatten ``group/name.csv``."""
    group, scalar = name.split("/")
    for path in (run / "logs" / "csv" / "scalars" / group / f"{scalar}.csv", run / f"{group}_{scalar}.csv"):
        if path.is_file():
            rows = [line.split(",") for line in path.read_text().split()]
            return [(int(step), float(value)) for step, value in rows]
    return []


def wall_minutes(run: Path) -> str:
    """Wall minutes at the run's last evaluation, or a dash without a history."""
    path = run / "history.json"
    if not path.is_file():
        return "—"
    evaluations = json.loads(path.read_text())  # the trainer's list of evaluation rows
    return f"{evaluations[-1]['wall_seconds'] / 60:.1f}" if evaluations else "—"


def restart_flags(run: Path) -> list[tuple[int, float]]:
    """Per logged training episode, 1.0 if it began from a restart state (the start-state
    curriculum), else 0.0; empty for a run without the curriculum."""
    restarted = read_csv(run, "train/train_episode_restarted")
    if restarted:
        return restarted
    # Logs written before the trainer logged each episode's own flag: ``train_restarted`` of
    # batch b is the flag of the episode that began after it, b + 1 (the collector had already
    # reset the env). Shifted back; the first episode's flag is unknown (counted as a start
    # from the task's start).
    older = read_csv(run, "train/train_restarted")
    return [(step, 0.0) for step, _ in older[:1]] + [
        (step, value) for (step, _), (_, value) in zip(older[1:], older[:-1], strict=True)
    ]


def row(run: Path, label: str) -> str:
    evals = read_csv(run, "eval/success_rate")
    rewards = read_csv(run, "eval/mean_final_reward")
    train = read_csv(run, "train/train_success")
    restarted = restart_flags(run)
    steps = max((s for s, _ in train), default=0)
    # With the curriculum, count the episodes that started from the task's start (one per batch).
    was_restarted = {s: v > 0 for s, v in restarted}
    successes = [s for s, v in train if v > 0 and not was_restarted.get(s, False)]
    restarted_successes = sum(1 for s, v in train if v > 0 and was_restarted.get(s, False))
    best = max(rewards, key=lambda r: r[1]) if rewards else None
    series = ", ".join(f"{100 * v:.0f}" for _, v in evals) + " %"
    live = dict(read_csv(run, "eval/live_success_rate"))  # from the step a run began logging it
    if live:
        aligned = (f"{100 * live[step]:.0f}" if step in live else "–" for step, _ in evals)
        series += " (live actor: " + ", ".join(aligned) + ")"
    cells = [
        label,
        f"{steps:,}",
        series if evals else "—",
        f"{successes[0]:,}" if successes else "none",
        str(len(successes)),
        f"{best[1]:.2f} ({best[0] // 1000}k)" if best else "—",
        f"{sum(v for _, v in restarted) / len(restarted):.0%} ({restarted_successes} successful)"
        if restarted
        else "—",
        wall_minutes(run),
    ]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--label", action="append", default=[], help="RUN=LABEL for the first column")
    args = parser.parse_args()
    labels = dict(item.split("=", 1) for item in args.label)
    print(
        "| run | env steps | evaluations (success, every 4k) | first successful training episode "
        "from the start | successful ones from the start | best eval final reward | restarted episodes "
        "| wall minutes |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for run in args.runs:
        print(row(run, labels.get(str(run), str(run))))


if __name__ == "__main__":
    main()
