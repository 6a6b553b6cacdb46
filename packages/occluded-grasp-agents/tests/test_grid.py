"""The grid evaluation: cells, distances outside the trained ranges, pooling, the heatmap."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest

from occluded_grasp_agents.grid import Grid, evaluate_grid, outside, plot_grid, pooled, trained_ranges

ENV_ID = "OccludedGrasp-Ground-v1"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_a_grid_is_the_product_of_its_axes_the_last_varying_fastest() -> None:
    grid = Grid.parse(["object_size_z=0.04,0.06", "table_friction=0.1,0.3,0.5"])
    assert grid.names == ("object_size_z", "table_friction")
    cells = grid.cells()
    assert len(cells) == 6
    assert cells[0] == {"object_size_z": 0.04, "table_friction": 0.1}
    assert cells[1] == {"object_size_z": 0.04, "table_friction": 0.3}
    assert cells[-1] == {"object_size_z": 0.06, "table_friction": 0.5}


@pytest.mark.parametrize(
    ("specs", "message"),
    [
        (["box_height=0.05"], "grid axis 'box_height' is not a randomization; allowed: ["),
        (["object_size_z"], "expected NAME=V1,V2,..."),
        (["object_size_z="], "expected NAME=V1,V2,..."),
        (["object_size_z=0.05,tall"], "the values must be numbers separated by commas"),
        (["object_size_z=0.05,nan"], "values must be finite, got [nan]"),
        (["object_size_z=0.05,0.05"], "repeats a value: [0.05, 0.05]"),
        (
            ["object_size_z=0.05", "object_size_z=0.06"],
            "grid axes ['object_size_z'] are given more than once",
        ),
        ([], "a grid needs at least one axis"),
    ],
)
def test_bad_grids_are_refused_by_name(specs: list[str], message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        Grid.parse(specs)


def test_outside_is_the_distance_beyond_the_nearer_bound() -> None:
    ranges = {"object_size_z": (0.04, 0.06), "table_friction": (0.3, 0.3)}
    assert outside({"object_size_z": 0.05, "table_friction": 0.3}, ranges) == {
        "object_size_z": 0.0,
        "table_friction": 0.0,
    }
    far = outside({"object_size_z": 0.075, "table_friction": 0.1}, ranges)
    assert far["object_size_z"] == pytest.approx(0.015)
    assert far["table_friction"] == pytest.approx(0.2)


def test_trained_ranges_are_the_envs_own_with_its_overrides() -> None:
    default = trained_ranges(ENV_ID, {})
    assert default["object_size_z"] == (0.05, 0.05)
    assert default["object_density"] == (86.0, 86.0)
    wider = trained_ranges(ENV_ID, {"randomization": {"object_size_z": [0.04, 0.06]}})
    assert wider["object_size_z"] == (0.04, 0.06)


def test_each_cell_runs_in_its_own_box() -> None:
    """The box's resting height shows each cell's box height reached the env: held still, a
    4 cm box rests with its centre 2 cm above the bin floor (0.065 m), a 6 cm box 3 cm above."""
    action_shape = gymnasium.make(ENV_ID).action_space.shape
    box_z: list[float] = []

    def hold_still(observation: dict[str, Any]) -> np.ndarray:
        box_z.append(float(observation["observation"][9]))
        return np.zeros(action_shape)

    grid = Grid.parse(["object_size_z=0.04,0.06"])
    trained = trained_ranges(ENV_ID, {})
    rows = evaluate_grid(hold_still, ENV_ID, {}, grid, 1, trained=trained)
    assert [row["cell"] for row in rows] == grid.cells()
    assert [row["episodes"] for row in rows] == [1, 1]
    heights = np.array(box_z)
    low, high = np.abs(heights - 0.085) < 2e-3, np.abs(heights - 0.095) < 2e-3
    assert low.any() and high.any() and (low | high).all()
    assert [row["inside_trained"] for row in rows] == [False, False]  # trained on 5 cm only
    assert [row["outside"]["object_size_z"] for row in rows] == pytest.approx([0.01, 0.01])


def _row(
    cell: dict[str, float], success: float, episodes: int = 10, lift: float | None = None
) -> dict[str, Any]:
    return {"cell": cell, "success_rate": success, "episodes": episodes, "lift_rate": lift}


def test_pooling_sums_the_episodes_of_the_other_axes() -> None:
    rows = [
        _row({"a": 1.0, "b": 0.1, "c": 5.0}, 1.0),
        _row({"a": 1.0, "b": 0.1, "c": 6.0}, 0.5),
        _row({"a": 2.0, "b": 0.1, "c": 5.0}, 0.0),
        _row({"a": 2.0, "b": 0.1, "c": 6.0}, 0.2),
    ]
    two = pooled(rows, "a", "b")
    assert (two[(1.0, 0.1)].hits, two[(1.0, 0.1)].n) == (15, 20)
    assert (two[(2.0, 0.1)].hits, two[(2.0, 0.1)].n) == (2, 20)
    one = pooled(rows, "c", None)
    assert (one[(5.0, None)].hits, one[(6.0, None)].hits) == (10, 7)


@pytest.mark.parametrize(
    "axes",
    [
        ["object_size_z"],
        ["object_size_z", "table_friction"],
        ["object_size_z", "table_friction", "object_density"],
    ],
)
def test_the_heatmap_is_written_for_one_two_and_more_axes(tmp_path: Path, axes: list[str]) -> None:
    values = {"object_size_z": (0.04, 0.06), "table_friction": (0.1, 0.3), "object_density": (86.0,)}
    grid = Grid(tuple((name, values[name]) for name in axes))
    rows = [_row(cell, 0.5, lift=0.7) | {"inside_trained": i == 0} for i, cell in enumerate(grid.cells())]
    png = tmp_path / "grid.png"
    plot_grid({"axes": axes, "cells": rows, "lift": True}, png, title="policy")
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in tmp_path.iterdir()] == ["grid.png"]  # nothing half-written beside it
