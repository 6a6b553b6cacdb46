"""Where a training run's wall time went: updates, collection, and both against the machine's speed.

    python experiments/time_breakdown.py RUN_OR_DOCS_FOLDER... [--until 60000]

Reads the run's own logs (``logs/csv/scalars/train/*.csv`` in a run folder, or the flattened
``train_*.csv`` copies under ``docs/results/``). The machine's speed drifts by up to 30 % over
minutes, so besides the milliseconds per update it prints them divided by the seconds per
collected episode: collection runs the same code in every recipe, so that ratio compares
update costs of runs made at different times.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

NAMES = ("update_seconds", "updates", "collect_seconds")


def _scalar(folder: Path, name: str) -> dict[int, float]:
    for path in (folder / "logs/csv/scalars/train" / f"{name}.csv", folder / f"train_{name}.csv"):
        if path.is_file():
            with open(path, newline="") as handle:
                return {int(float(step)): float(value) for step, value in csv.reader(handle)}
    raise SystemExit(f"{folder}: no {name} log (logs/csv/scalars/train/{name}.csv or train_{name}.csv)")


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--until", type=int, default=None, help="only env steps up to this one")
    args = parser.parse_args()
    print(
        "run | env steps | updates | update min | ms/update | collection min | s/episode"
        " | ms/update per s/episode"
    )
    for run in args.runs:
        update_s, updates, collect_s = (_scalar(run, name) for name in NAMES)
        steps = sorted(s for s in update_s if args.until is None or s <= args.until)
        if not steps:
            raise SystemExit(f"{run}: no logged collections up to {args.until}")
        seconds = sum(update_s[s] for s in steps)
        count = sum(updates[s] for s in steps)
        collection = sum(collect_s[s] for s in steps)
        ms = 1e3 * seconds / count if count else float("nan")
        per_episode = collection / len(steps)
        print(
            f"{run} | {steps[-1]} | {count:.0f} | {seconds / 60:.1f} | {ms:.2f} | {collection / 60:.2f} | "
            f"{per_episode:.3f} | {ms / per_episode:.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
