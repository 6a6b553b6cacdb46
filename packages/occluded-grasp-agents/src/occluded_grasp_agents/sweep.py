"""One training recipe over several seeds: local runs, resumable, summarised as a paper would.

``occluded-grasp-sweep --out DIR --seeds 0-4 --parallel 2 -- <occluded-grasp-train options>``
runs ``occluded-grasp-train`` once per seed, each in ``DIR/seed-<s>/`` and in its own process
(``--parallel`` at a time), with its output in ``DIR/seed-<s>/train.log``. Killing the sweep
kills its runs; running the same command again skips the finished runs and resumes the others
from their last checkpoint, so a sweep can span sessions. At the end it writes
``DIR/summary.json`` (per seed: env steps and minutes to the first evaluation at or above the
threshold, the lowest evaluation after it, the final one; the IQM of the steps to the threshold
with a stratified-bootstrap 95 % interval, from ``rliable``) and ``DIR/curves.png``.
"""

from __future__ import annotations

import functools
import math
import shlex
import statistics
import subprocess
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.io import atomic_path, read_json, write_json
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_agents.ray_sweep import run_on_ray
from occluded_grasp_agents.recipes import config_from_argv
from occluded_grasp_agents.training_state import STATE_DIR, STATE_FILE

SUMMARY_FILE: Final = "summary.json"
CURVES_FILE: Final = "curves.png"
#: Options the sweep sets for every run itself.
SWEEP_OWNED: Final = ("--seed", "--out", "--resume")
#: Bootstrap resamples for the interval of the IQM.
BOOTSTRAP_REPS: Final = 2000


def parse_seeds(text: str) -> list[int]:
    """``"0-4"``, ``"0,2,7"`` or ``"0-2,9"`` → the seeds, in order, without repeats."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            low, _, high = part.strip().partition("-")
            first, last = int(low), int(high) if high else int(low)
            if first < 0 or last < first:
                raise ValueError
            seeds.extend(s for s in range(first, last + 1) if s not in seeds)
    except ValueError:
        raise ValueError(
            f"--seeds {text!r}: expected non-negative seeds and ranges such as 0-4 or 0,2,7"
        ) from None
    return seeds


def check_train_args(train_args: Sequence[str]) -> None:
    owned = [arg for arg in train_args if arg.split("=")[0] in SWEEP_OWNED]
    if owned:
        raise ValueError(f"{owned}: the sweep sets {list(SWEEP_OWNED)} for each run; leave them out")


def run_folder(out: Path, seed: int) -> Path:
    return out / f"seed-{seed}"


def requested(train_args: Sequence[str]) -> TrainConfig:
    """The config the runs are asked for (the flags over the task's or the named recipe)."""
    return config_from_argv(train_args)


def train_command(out: Path, seed: int, train_args: Sequence[str]) -> list[str]:
    """The command that starts the seed's run, or resumes it if it has a checkpoint.

    A resume passes on only the run-time options (a longer ``--total-steps`` extends a run);
    the run keeps the rest of the settings it was started with.
    """
    folder = run_folder(out, seed)
    base = [sys.executable, "-m", "occluded_grasp_agents.cli", "train"]
    if (folder / STATE_DIR / STATE_FILE).is_file():
        config = requested(train_args)
        runtime = [f"--total-steps={config.total_steps}", f"--checkpoint-minutes={config.checkpoint_minutes}"]
        runtime.append("--progress" if config.progress else "--no-progress")
        if config.keep_eval_policies:
            runtime.append("--keep-eval-policies")
        return [*base, "--resume", str(folder), *runtime]
    return [*base, *train_args, "--seed", str(seed), "--out", str(folder)]


def is_finished(folder: Path, total_steps: int) -> bool:
    """The run's last checkpoint is at (or past) ``total_steps``."""
    state = folder / STATE_DIR / STATE_FILE
    return state.is_file() and int(read_json(state)["progress"]["env_steps"]) >= total_steps


@dataclass(frozen=True)
class SeedResult:
    seed: int
    #: env steps at the first evaluation at or above the threshold; None if never.
    steps_to_90: int | None
    minutes_to_90: float | None
    #: the lowest evaluation after that one; None if none came after it or it never came.
    min_after_90: float | None
    final_success: float | None
    evaluations: int
    #: env steps of the last evaluation (below the budget for a run stopped early)
    last_eval_steps: int | None = None


def seed_result(seed: int, history: Sequence[dict[str, Any]], threshold: float = 0.9) -> SeedResult:
    """What the summary records of one run, from its ``history.json`` rows."""
    first = next((i for i, row in enumerate(history) if row["success_rate"] >= threshold), None)
    later = [row["success_rate"] for row in history[first + 1 :]] if first is not None else []
    return SeedResult(
        seed=seed,
        steps_to_90=int(history[first]["env_steps"]) if first is not None else None,
        minutes_to_90=round(history[first]["wall_seconds"] / 60.0, 2) if first is not None else None,
        min_after_90=min(later) if later else None,
        final_success=history[-1]["success_rate"] if history else None,
        evaluations=len(history),
        last_eval_steps=int(history[-1]["env_steps"]) if history else None,
    )


def iqm_with_interval(values: Sequence[float], seed: int = 0) -> tuple[float, tuple[float, float]]:
    """The interquartile mean and its stratified-bootstrap 95 % interval (``rliable``)."""
    try:
        from rliable import library, metrics
    except ImportError as err:
        raise ImportError(
            f"the sweep summary needs rliable ({err}); pip install 'occluded-grasp-agents[sweep]'"
        ) from None
    scores = {"recipe": np.asarray(values, dtype=np.float64).reshape(-1, 1)}

    def aggregate(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x)])

    # rliable hands arch a legacy RandomState, but its StratifiedBootstrap draws the resampled
    # indices from numpy's global generator instead (rliable 1.2), so the global one is seeded for
    # the call, which makes the interval repeatable, and put back as it was afterwards.
    random_state = np.random.RandomState(seed)
    global_state = np.random.get_state()  # noqa: NPY002 (rliable draws from the global generator)
    np.random.seed(seed)  # noqa: NPY002 (rliable draws from the global generator)
    try:
        with warnings.catch_warnings():  # arch 7.2 deprecates the RandomState that rliable passes it
            warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
            point, interval = library.get_interval_estimates(
                scores, aggregate, reps=BOOTSTRAP_REPS, random_state=random_state
            )
    finally:
        np.random.set_state(global_state)  # noqa: NPY002 (rliable draws from the global generator)
    low, high = interval["recipe"][:, 0]
    return float(point["recipe"][0]), (float(low), float(high))


def histories(out: Path, seeds: Sequence[int]) -> dict[int, list[dict[str, Any]]]:
    """Each run's evaluation rows (``history.json``; none for a run that has not evaluated yet)."""
    paths = {seed: run_folder(out, seed) / "history.json" for seed in seeds}
    return {seed: read_json(path) if path.is_file() else [] for seed, path in paths.items()}


def summarize_sweep(
    out: Path, train_args: Sequence[str], rows: Mapping[int, Sequence[dict[str, Any]]]
) -> dict[str, Any]:
    """``summary.json``'s contents, from the runs' evaluation rows (see ``histories``)."""
    config = requested(train_args)
    results = [seed_result(seed, history) for seed, history in rows.items()]
    reached = [r for r in results if r.steps_to_90 is not None]
    # A run that never reached the threshold counts at its budget: a lower bound on its steps.
    steps = [
        float(r.steps_to_90) if r.steps_to_90 is not None else float(config.total_steps) for r in results
    ]
    iqm, interval = iqm_with_interval(steps)
    minutes = [math.inf if r.minutes_to_90 is None else r.minutes_to_90 for r in results]
    median_minutes = statistics.median(minutes)
    # The placeholders stay unquoted so that the command reads as a template.
    one_run = shlex.join(["occluded-grasp-train", *train_args])
    one_run += f" --seed {{seed}} --out {shlex.quote(str(out / 'seed-'))}{{seed}}"
    return {
        "env_id": config.env_id,
        "command": one_run,
        "machine": describe_machine(),
        "total_steps": config.total_steps,
        "seeds": [asdict(r) for r in results],
        "reached_90": len(reached),
        "runs": len(results),
        "steps_to_90_iqm": iqm,
        "steps_to_90_iqm_ci95": list(interval),
        "steps_to_90_note": "a run that never reached 90 % counts at total_steps, so with any such run "
        "the IQM and its interval are lower bounds",
        "median_minutes_to_90": None if math.isinf(median_minutes) else median_minutes,
    }


def plot_sweep(out: Path, rows: Mapping[int, Sequence[dict[str, Any]]]) -> None:
    """Every seed's evaluation curve, and the median and interquartile band across seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = {
        seed: {int(row["env_steps"]): 100 * row["success_rate"] for row in history}
        for seed, history in rows.items()
    }
    steps = sorted({s for curve in curves.values() for s in curve})
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for seed, curve in curves.items():
        xs = sorted(curve)
        ax.plot(xs, [curve[x] for x in xs], lw=0.8, alpha=0.6, label=f"seed {seed}")
    common = [s for s in steps if all(s in curve for curve in curves.values())]
    if common:
        table = np.array([[curve[s] for curve in curves.values()] for s in common])
        ax.plot(common, np.median(table, axis=1), "k-", lw=2, label="median")
        q25, q75 = np.percentile(table, [25, 75], axis=1)
        ax.fill_between(common, q25, q75, color="k", alpha=0.12, label="interquartile range")
    ax.set(xlabel="env steps", ylabel="evaluation success, %", ylim=(-3, 103))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with atomic_path(out / CURVES_FILE) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class RunOutcome:
    """What one seed's run left: its exit code, evaluation rows, and whether it is finished."""

    seed: int
    code: int
    history: list[dict[str, Any]]
    finished: bool


def log_line(message: str) -> None:
    """Print one whole line and flush it. Why not ``print``: it writes the text and the newline
    separately, so two seeds' threads logging at once ran their lines together."""
    sys.stdout.write(message + "\n")
    sys.stdout.flush()


def run_seed(
    out: Path,
    seed: int,
    train_args: Sequence[str],
    log: Callable[[str], None] | None = None,
    child_setup: Callable[[], None] | None = None,
) -> RunOutcome:
    """Start, resume or skip one seed's run in ``out/seed-<s>/`` (its output in ``train.log``).

    ``child_setup`` runs in the training process before it starts (the Ray tasks use it to
    tie the run's life to theirs).
    """
    log = log or log_line
    folder = run_folder(out, seed)
    total_steps = requested(train_args).total_steps
    code = 0
    if is_finished(folder, total_steps):
        log(f"seed {seed}: finished before, skipped")
    else:
        command = train_command(out, seed, train_args)
        folder.mkdir(parents=True, exist_ok=True)
        log(f"seed {seed}: {shlex.join(command[3:])}")
        with open(folder / "train.log", "a") as handle:
            code = subprocess.run(
                command, stdout=handle, stderr=subprocess.STDOUT, check=False, preexec_fn=child_setup
            ).returncode
        outcome = "done" if code == 0 else f"failed with exit code {code}, see {folder / 'train.log'}"
        log(f"seed {seed}: {outcome}")
    history = histories(out, [seed])[seed]
    return RunOutcome(seed, code, history, is_finished(folder, total_steps))


def run_sweep(
    out: Path,
    seeds: Sequence[int],
    train_args: Sequence[str],
    *,
    parallel: int = 1,
    train: bool = True,
    ray_address: str = "",
    ray_retries: int = 3,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) every seed's training, then write the summary and the plot.

    The runs are local processes, ``parallel`` at a time, or with ``ray_address`` Ray tasks on a
    cluster (see ``ray_sweep``), each retried up to ``ray_retries`` times from its checkpoint if
    its worker is lost. ``train=False`` only summarises the runs as their last checkpoints left
    them (a sweep stopped early); ``summary.json`` then says so (``complete``) and each seed's
    ``last_eval_steps``.
    """
    log = log or log_line
    if parallel < 1:
        raise ValueError(f"--parallel {parallel}: must be >= 1")
    if ray_retries < 0:
        raise ValueError(f"--ray-retries {ray_retries}: must be >= 0")
    check_train_args(train_args)
    config = requested(train_args)
    out.mkdir(parents=True, exist_ok=True)
    if not train:
        rows = histories(out, seeds)
        finished = {seed: is_finished(run_folder(out, seed), config.total_steps) for seed in seeds}
    else:
        if ray_address:
            one_run = functools.partial(run_seed, out, train_args=list(train_args))
            cpus = max(1, config.threads) * max(1, config.collectors)
            outcomes = run_on_ray(
                one_run, seeds, address=ray_address, retries=ray_retries, cpus_per_run=cpus, log=log
            )
        else:
            with ThreadPoolExecutor(max_workers=parallel) as pool:
                outcomes = list(pool.map(lambda seed: run_seed(out, seed, train_args, log), seeds))
        failed = [o.seed for o in outcomes if o.code != 0]
        if failed:
            raise RuntimeError(f"seeds {failed} failed; their train.log says why (rerun the sweep to resume)")
        rows = {o.seed: o.history for o in outcomes}
        finished = {o.seed: o.finished for o in outcomes}
        for seed, history in rows.items():  # runs on other nodes' disks: keep what they reported
            if history and not (run_folder(out, seed) / "history.json").is_file():
                write_json(run_folder(out, seed) / "history.json", history)
    summary = summarize_sweep(out, train_args, rows)
    summary["complete"] = all(finished.values())
    write_json(out / SUMMARY_FILE, summary)
    plot_sweep(out, rows)
    return summary
