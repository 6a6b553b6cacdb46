"""Redraw the results page's comparison plot from the CSVs kept under docs/results/.

    python scripts/plot_results.py --out docs/results/ablation.png docs/results/side docs/results/ground ... \
        [--labels "Side, 3 updates/step" "Ground, 3 updates/step" ...]

Each folder holds flattened scalar CSVs (``eval_success_rate.csv`` for ``eval/success_rate``, as
``scripts/ship_policy.py`` writes them); they are laid back out as a run folder's
``logs/csv/scalars`` tree in a temporary folder, so the plot is the one ``occluded-grasp-plot``
draws for live runs.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

GROUPS = ("eval", "train", "time", "adr")


def as_run_folder(results: Path, root: Path, label: str) -> Path:
    run = root / label
    scalars = run / "logs" / "csv" / "scalars"
    for csv in sorted(results.glob("*.csv")):
        group, _, name = csv.name.partition("_")
        if group not in GROUPS or not name:
            raise ValueError(f"{csv}: expected <group>_<name>.csv with group in {GROUPS}")
        (scalars / group).mkdir(parents=True, exist_ok=True)
        shutil.copy2(csv, scalars / group / name)
    if not scalars.is_dir():
        raise FileNotFoundError(f"{results}: no <group>_<name>.csv files")
    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("folders", nargs="+", type=Path, help="docs/results/<run> folders")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--labels", nargs="+", help="legend labels, one per folder (default: folder names)")
    args = parser.parse_args(argv)
    labels = args.labels or [folder.name for folder in args.folders]
    if len(labels) != len(args.folders) or len(set(labels)) != len(labels):
        parser.error(f"--labels: need {len(args.folders)} distinct labels, got {labels}")
    if any("/" in label for label in labels):
        parser.error(f"--labels {labels}: a label cannot contain '/'")
    from occluded_grasp_agents.plot import plot_runs

    with tempfile.TemporaryDirectory() as tmp:
        runs = [
            as_run_folder(folder, Path(tmp), label)
            for folder, label in zip(args.folders, labels, strict=True)
        ]
        plot_runs(runs, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
