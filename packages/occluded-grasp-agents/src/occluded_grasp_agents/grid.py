"""Success of one policy over a grid of boxes and physics: the held-out test of generalization.

Each cell fixes some randomization parameters (box extents, density, friction, ...; the names
of ``occluded_grasp_env.Randomization``) to one value each and runs deterministic episodes there,
with the same episode seeds in every cell, so that cells differ only by what the grid changes.
Every cell says how far it lies outside the ranges the policy was trained on (0 inside), so a
report can separate "inside the trained ranges" from "1.5 cm beyond them".

``occluded-grasp-eval POLICY --grid object_size_z=0.04,0.05,0.06 table_friction=0.1,0.3``
runs one; ``--png`` draws its heatmap.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, Rate, run_episodes, summarize
from occluded_grasp_agents.io import atomic_path
from occluded_grasp_agents.policy import LoadedPolicy
from occluded_grasp_agents.rollout import ActFn
from occluded_grasp_env import Randomization


@dataclass(frozen=True)
class Grid:
    """Axes (randomization names) and the values each takes; the cells are their product."""

    axes: tuple[tuple[str, tuple[float, ...]], ...]

    def __post_init__(self) -> None:
        if not self.axes:
            raise ValueError("a grid needs at least one axis")
        names = [name for name, _ in self.axes]
        allowed = Randomization.names()
        for name, values in self.axes:
            if name not in allowed:
                raise ValueError(f"grid axis {name!r} is not a randomization; allowed: {list(allowed)}")
            if not values:
                raise ValueError(f"grid axis {name!r} has no values")
            bad = [v for v in values if not math.isfinite(v)]
            if bad:
                raise ValueError(f"grid axis {name!r}: values must be finite, got {bad}")
            if len(set(values)) != len(values):
                raise ValueError(f"grid axis {name!r} repeats a value: {list(values)}")
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"grid axes {repeated} are given more than once")

    @classmethod
    def parse(cls, specs: Sequence[str]) -> Grid:
        """From ``["NAME=V1,V2,...", ...]`` (the command line's form)."""
        axes = []
        for spec in specs:
            name, sep, values = spec.partition("=")
            if not sep or not values:
                raise ValueError(
                    f"grid axis {spec!r}: expected NAME=V1,V2,... (e.g. object_size_z=0.04,0.05)"
                )
            try:
                numbers = tuple(float(v) for v in values.split(","))
            except ValueError:
                raise ValueError(
                    f"grid axis {spec!r}: the values must be numbers separated by commas"
                ) from None
            axes.append((name.strip(), numbers))
        return cls(tuple(axes))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.axes)

    def cells(self) -> list[dict[str, float]]:
        """Every combination of the axes' values, the last axis varying fastest."""
        return [
            dict(zip(self.names, combo, strict=True))
            for combo in itertools.product(*(values for _, values in self.axes))
        ]


def trained_ranges(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """The ranges of the env a policy was trained on (``env_id`` with ``env_kwargs``), by name.

    For a policy trained without a curriculum that widens them (``adr: none``) these are the
    ranges it saw. A task with several occlusion types (Mixed) gives the union of theirs.
    """
    env = gymnasium.make(env_id, **dict(env_kwargs))
    try:
        tasks = env.unwrapped.randomizations.values()  # type: ignore[attr-defined]
        ranges: dict[str, tuple[float, float]] = {}
        for name in Randomization.names():
            bounds = [task.get_range(name).as_tuple() for task in tasks]
            ranges[name] = (min(low for low, _ in bounds), max(high for _, high in bounds))
        return ranges
    finally:
        env.close()


def policy_trained_ranges(policy: LoadedPolicy) -> dict[str, tuple[float, float]] | None:
    """The ranges a loaded policy was trained on: its env's, with those ADR reached on top
    (``adr_ranges`` in its manifest, written since ADR runs record them); None for an ADR
    policy whose manifest predates that (better no ranges than wrong ones)."""
    ranges = trained_ranges(policy.env_id, policy.env_kwargs)
    if policy.manifest.get("train_config", {}).get("adr", "none") == "none":
        return ranges
    reached = policy.manifest.get("adr_ranges")
    if reached is None:
        return None
    return {**ranges, **{name: (float(low), float(high)) for name, (low, high) in reached.items()}}


def outside(cell: Mapping[str, float], ranges: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    """Per axis, how far the cell's value lies outside ``ranges`` (0 inside; the axis' units)."""
    distances = {}
    for name, value in cell.items():
        low, high = ranges[name]
        distances[name] = max(low - value, value - high, 0.0)
    return distances


def evaluate_grid(
    act: ActFn,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    grid: Grid,
    episodes: int,
    *,
    trained: Mapping[str, tuple[float, float]] | None = None,
    lift: bool = False,
    num_envs: int = 1,
    seed_base: int = EVAL_SEED_BASE,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """One evaluation summary per cell, with the cell's values and (given ``trained``) its
    distance outside the trained ranges per axis (``outside``) and whether it lies inside them."""
    rows = []
    for cell in grid.cells():
        ranges = {name: (value, value) for name, value in cell.items()}
        summary = summarize(
            run_episodes(
                act,
                env_id,
                env_kwargs,
                episodes,
                lift=lift,
                seed_base=seed_base,
                ranges=ranges,
                num_envs=num_envs,
            )
        )
        row: dict[str, Any] = {"cell": cell, **summary.to_json()}
        if trained is not None:
            row["outside"] = outside(cell, trained)
            row["inside_trained"] = not any(row["outside"].values())
        rows.append(row)
        if log is not None:
            where = ", ".join(f"{name} {value:g}" for name, value in cell.items())
            lift_text = "" if summary.lift_rate is None else f"  lift {summary.lift_rate:6.1%}"
            log(f"{where}: success {summary.success_rate:6.1%}{lift_text}")
    return rows


Square = tuple[float, float | None]  # (x value, y value or None)


def pooled(
    rows: Sequence[Mapping[str, Any]], x: str, y: str | None, rate: str = "success_rate"
) -> dict[Square, Rate]:
    """A rate (``success_rate`` or ``lift_rate``) pooled over the axes other than ``x`` and
    ``y``: the cells' episodes summed per (x, y) square."""
    totals: dict[Square, list[int]] = {}
    for row in rows:
        key = (row["cell"][x], row["cell"][y] if y is not None else None)
        total = totals.setdefault(key, [0, 0])
        total[0] += round(row[rate] * row["episodes"])
        total[1] += row["episodes"]
    return {key: Rate(hits, n) for key, (hits, n) in totals.items()}


def plot_grid(result: Mapping[str, Any], path: Path, title: str = "") -> None:
    """A heatmap of success over the grid's first two axes (one row for a one-axis grid),
    pooled over the others, each square also showing the lift rate if lifted; squares inside
    the trained ranges are outlined."""
    plot_grids([(title, result)], path)


def plot_grids(panels: Sequence[tuple[str, Mapping[str, Any]]], path: Path, per_row: int = 2) -> None:
    """``plot_grid``'s heatmap for each (title, result), ``per_row`` to a row, in one figure
    (results over the same axes then compare square by square: selectors, or policies)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not panels:
        raise ValueError("plot_grids needs at least one (title, result) panel")
    if per_row < 1:
        raise ValueError(f"per_row={per_row} must be >= 1")
    columns, rows = _panel_shape(panels[0][1])
    across = min(per_row, len(panels))
    down = math.ceil(len(panels) / across)
    fig, axes = plt.subplots(
        down, across, figsize=(across * (1.1 * columns + 2.4), down * (0.8 * rows + 1.7)), squeeze=False
    )
    for ax, (title, result) in zip(axes.flat, panels, strict=False):
        fig.colorbar(_draw_grid(ax, result, title), ax=ax, fraction=0.05)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _panel_shape(result: Mapping[str, Any]) -> tuple[int, int]:
    """(squares along x, squares along y) of a result's heatmap."""
    names: list[str] = result["axes"]
    cells = [row["cell"] for row in result["cells"]]
    ys = {cell[names[1]] for cell in cells} if len(names) > 1 else {None}
    return len({cell[names[0]] for cell in cells}), len(ys)


def _draw_grid(ax: Any, result: Mapping[str, Any], title: str) -> Any:
    """One heatmap on ``ax`` (see ``plot_grid``); returns the image for a colour bar."""
    from matplotlib.patches import Rectangle

    names: list[str] = result["axes"]
    x, y = names[0], names[1] if len(names) > 1 else None
    rows = result["cells"]
    success = pooled(rows, x, y)
    lift = pooled(rows, x, y, "lift_rate") if result.get("lift") else None
    xs = sorted({key[0] for key in success})
    ys: list[float | None] = [None]
    if y is not None:
        ys = [*sorted({key[1] for key in success if key[1] is not None})]
    image = np.array([[100 * success[(xv, yv)].rate for xv in xs] for yv in ys])
    inside = {
        (row["cell"][x], row["cell"][y] if y is not None else None)
        for row in rows
        if row.get("inside_trained")
    }
    shown = ax.imshow(image, cmap="RdYlGn", vmin=0, vmax=100, origin="lower", aspect="auto")
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            text = f"{100 * success[(xv, yv)].rate:.0f}"
            if lift is not None:
                text += f"\n({100 * lift[(xv, yv)].rate:.0f})"
            ax.text(i, j, text, ha="center", va="center", fontsize=7)
            if (xv, yv) in inside:
                ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False, lw=2, ec="black"))
    ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
    ax.set_xlabel(x)
    if y is not None:
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_ylabel(y)
    else:
        ax.set_yticks([])
    others = [n for n in names if n not in (x, y)]
    episodes = "/".join(str(n) for n in sorted({r.n for r in success.values()}))
    what = "success % (lift %)" if lift is not None else "success %"
    pooled_text = f", pooled over {', '.join(others)}" if others else ""
    outlined = "; outlined: trained" if inside else ""
    heading = f"{what} of {episodes} episodes per square{pooled_text}{outlined}"
    ax.set_title(f"{title}: {heading}" if title else heading, fontsize=7)
    return shown
