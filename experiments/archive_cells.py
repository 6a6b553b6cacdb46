"""Visits per tilt bin and per shift bin in runs' start-state archives (``state/start_states.json``).

python experiments/archive_cells.py runs/sweeps/NAME/seed-0 [...] [--json OUT]
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path


def cell_visits(run: Path) -> dict[str, object]:
    archive = json.loads((run / "state" / "start_states.json").read_text())
    tilt: collections.Counter[int] = collections.Counter()
    shift: collections.Counter[int] = collections.Counter()
    for item in archive["cells"]:
        t, s = item["cell"]
        tilt[t] += item["visits"]
        shift[s] += item["visits"]
    env_steps = json.loads((run / "state" / "trainer.json").read_text())["progress"]["env_steps"]
    return {
        "run": str(run),
        "env_steps": env_steps,
        "cells": len(archive["cells"]),
        "visits_by_tilt_bin": dict(sorted(tilt.items())),
        "visits_by_shift_bin": dict(sorted(shift.items())),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = [cell_visits(run) for run in args.runs]
    text = json.dumps(rows, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
