"""Training curves from run folders' CSV logs: eval success, reward, ADR boundaries."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from occluded_grasp_agents.io import atomic_path

PANELS = (
    ("eval/success_rate", "eval success"),
    ("eval/mean_final_reward", "eval mean final reward"),
    ("train/train_final_reward", "final reward (training episodes)"),
    ("adr", "ADR boundaries"),
)


def read_scalar(run: Path, name: str) -> np.ndarray:
    """(step, value) rows of one logged scalar; empty if it was never logged."""
    path = Path(run) / "logs" / "csv" / "scalars" / f"{name}.csv"
    if not path.is_file():
        return np.zeros((0, 2))
    rows = [line.split(",") for line in path.read_text().splitlines() if line]
    table: np.ndarray = np.array([[float(step), float(value)] for step, value in rows]).reshape(-1, 2)
    return table


def wall_clock(run: Path, steps: np.ndarray) -> np.ndarray:
    """Wall minutes at the given env steps (interpolated from time/wall_seconds)."""
    wall = read_scalar(run, "time/wall_seconds")
    if len(wall) == 0:
        return np.full(len(steps), np.nan)
    minutes: np.ndarray = np.interp(steps, wall[:, 0], wall[:, 1]) / 60.0
    return minutes


def _thousands(value: float, _position: int) -> str:
    """Axis label for env steps: 120k rather than 120000, so long runs' ticks do not collide."""
    return f"{value / 1000:g}k" if abs(value) >= 1000 else f"{value:g}"


def plot_runs(runs: list[Path], out: Path) -> None:
    """One PNG: each panel against env steps (top row) and wall-clock minutes (bottom row)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for run in runs:
        if not (Path(run) / "logs" / "csv" / "scalars").is_dir():
            raise FileNotFoundError(f"{run}: no CSV logs (expected {run}/logs/csv/scalars)")
    fig, axes = plt.subplots(2, len(PANELS), figsize=(5 * len(PANELS), 7), squeeze=False)
    for run in runs:
        label = Path(run).name
        for col, (name, title) in enumerate(PANELS):
            if name == "adr":
                folder = Path(run) / "logs" / "csv" / "scalars" / "adr"
                series = {p.stem: read_scalar(run, f"adr/{p.stem}") for p in sorted(folder.glob("*.csv"))}
                series = {k: v for k, v in series.items() if k not in ("expansions", "shrinks")}
            else:
                series = {label: read_scalar(run, name)}
            for key, data in series.items():
                if len(data) == 0:
                    continue
                tag = key if name == "adr" else label
                axes[0, col].plot(data[:, 0], data[:, 1], label=tag)
                axes[1, col].plot(wall_clock(run, data[:, 0]), data[:, 1], label=tag)
            axes[0, col].set_title(title)
            axes[0, col].set_xlabel("env steps")
            axes[0, col].xaxis.set_major_formatter(_thousands)
            axes[1, col].set_xlabel("wall-clock minutes")
            if name == "eval/success_rate":
                for row in (0, 1):
                    axes[row, col].set_ylim(-0.03, 1.03)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")
        else:
            ax.text(0.5, 0.5, "not logged in these runs", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
