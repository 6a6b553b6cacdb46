"""The batched vector env's throughput under two versions of the env package, interleaved.

Why: a change to the env's Python path is worth a few per cent at most, less than the spread
between repeats on a shared VM; only interleaved repeats of both versions, on the same machine
at the same time, compare them. Each repeat runs ``benchmarks/bench_vector.py``'s pushing
episodes (16 worlds, Ground -v1) in a fresh process, once per version and thread count, and the
medians are printed.

    git worktree add /tmp/before REV
    python experiments/ab_vector_env.py /tmp/before/packages/occluded-grasp-env/src [--repeats 5]

The second version is the installed one (this checkout, with an editable install).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ONE_RUN = """
import json, sys
sys.path.insert(0, {benchmarks!r})
import gymnasium
import occluded_grasp_env
from bench_vector import run
env = gymnasium.make_vec("OccludedGrasp-Ground-v1", num_envs=16, vectorization_mode="vector_entry_point",
                         num_threads={threads})
print(json.dumps({{"steps_per_s": run(env, {steps}, 16), "package": occluded_grasp_env.__file__}}))
"""


def one_run(source: Path | None, threads: int, steps: int) -> float:
    """Env steps per second of one fresh process (``source``: the env package's ``src`` folder
    to import instead of the installed one)."""
    env = dict(os.environ)
    if source is not None:
        env["PYTHONPATH"] = str(source)
    code = ONE_RUN.format(benchmarks=str(ROOT / "benchmarks"), threads=threads, steps=steps)
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], env=env, capture_output=True, text=True, check=True
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if source is not None and not result["package"].startswith(str(source)):
        raise SystemExit(f"the run imported {result['package']}, not the package under {source}")
    return float(result["steps_per_s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the other version's occluded-grasp-env src folder")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats (>= 1)")
    parser.add_argument("--steps", type=int, default=80, help="vector steps per run (>= 1)")
    args = parser.parse_args()
    if args.repeats < 1 or args.steps < 1:
        parser.error("--repeats and --steps must be >= 1")
    if not (args.before / "occluded_grasp_env").is_dir():
        parser.error(f"{args.before}: no occluded_grasp_env package in it")
    versions = {"before": args.before.resolve(), "installed": None}
    rates: dict[tuple[str, int], list[float]] = {}
    for _ in range(args.repeats):
        for threads in (1, 2):
            for name, source in versions.items():
                rates.setdefault((name, threads), []).append(one_run(source, threads, args.steps))
    for (name, threads), values in rates.items():
        spread = ", ".join(f"{v:.0f}" for v in values)
        print(f"{name:9} {threads} thread(s): median {statistics.median(values):6.0f} env steps/s ({spread})")


if __name__ == "__main__":
    main()
