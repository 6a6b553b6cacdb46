"""Copy a sweep's results (not its checkpoints) into the docs: summary, plot, and per seed the
config, evaluation history, machines and every CSV scalar log (``<group>_<name>.csv``).

    python scripts/publish_sweep.py runs/sweeps/NAME docs/results/recipes/NAME [--log runs/sweeps/NAME.log]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

RUN_FILES = ("config.json", "history.json", "machines.json")
SWEEP_FILES = ("summary.json", "curves.png")


def publish(sweep: Path, dest: Path, log: Path | None) -> list[Path]:
    if not (sweep / "summary.json").is_file():
        raise SystemExit(f"{sweep}: no summary.json (run occluded-grasp-sweep ... --report-only first)")
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for name in SWEEP_FILES:
        if (sweep / name).is_file():
            written.append(Path(shutil.copy2(sweep / name, dest / name)))
    if log is not None:
        written.append(Path(shutil.copy2(log, dest / "sweep.log")))
    for run in sorted(sweep.glob("seed-*")):
        target = dest / run.name
        target.mkdir(exist_ok=True)
        for name in RUN_FILES:
            if (run / name).is_file():
                written.append(Path(shutil.copy2(run / name, target / name)))
        for csv in sorted((run / "logs" / "csv" / "scalars").glob("*/*.csv")):
            written.append(Path(shutil.copy2(csv, target / f"{csv.parent.name}_{csv.name}")))
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("dest", type=Path)
    parser.add_argument("--log", type=Path, help="the sweep command's own output")
    args = parser.parse_args()
    print(f"{len(publish(args.sweep, args.dest, args.log))} files in {args.dest}")


if __name__ == "__main__":
    main()
