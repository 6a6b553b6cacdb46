"""The grasp envelope: built from a grid's JSON, its verdicts, its round trip, bad input."""

from __future__ import annotations

import re
import shutil
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.envelope import GraspEnvelope, manifest_envelope, record_envelope

TRAINED = {"object_size_x": (0.15, 0.15), "object_size_y": (0.2, 0.2), "object_size_z": (0.05, 0.05)}


def _grid(rates: dict[tuple[float, float], float]) -> dict[str, Any]:
    """A grid result over box length (y) and height (z), as ``occluded-grasp-eval --json`` writes."""
    return {
        "env_id": "OccludedGrasp-Ground-v1",
        "env_kwargs": {},
        "episodes_per_cell": 20,
        "first_seed": 1_000_000,
        "axes": ["object_size_y", "object_size_z"],
        "cells": [
            {"cell": {"object_size_y": y, "object_size_z": z}, "success_rate": r, "episodes": 20}
            for (y, z), r in rates.items()
        ],
    }


RATES = {(y, z): 1.0 for y in (0.15, 0.2, 0.3) for z in (0.04, 0.05, 0.06)}
RATES[(0.3, 0.06)] = 0.5


@pytest.mark.parametrize(
    ("size", "inside", "reason"),
    [
        ((0.15, 0.2, 0.05), True, "inside the measured envelope (>= 80%)"),
        ((0.15, 0.175, 0.045), True, "inside"),  # between grid values, all four neighbours 100 %
        ((0.15, 0.25, 0.055), False, "measured 50% at y 0.3, z 0.06 (needs 80%)"),
        ((0.15, 0.3, 0.06), False, "measured 50% at y 0.3, z 0.06"),
        ((0.15, 0.3, 0.05), True, "inside"),  # on grid values: only that cell counts
        ((0.15, 0.35, 0.05), False, "y 0.350 m outside the measured 0.150-0.300"),
        ((0.15, 0.2, 0.03), False, "z 0.030 m outside the measured 0.040-0.060"),
        ((0.12, 0.2, 0.05), False, "x 0.120 m not measured (trained 0.150)"),
        ((0.15005, 0.2, 0.05), True, "inside"),  # within the 0.1 mm tolerance of the trained x
    ],
)
def test_a_box_is_inside_only_where_every_measured_neighbour_succeeded(
    size: tuple[float, float, float], inside: bool, reason: str
) -> None:
    verdict = GraspEnvelope.from_grid(_grid(RATES), TRAINED).judge(size)
    assert verdict.inside is inside
    assert reason in verdict.reason


def test_min_success_sets_the_bar() -> None:
    assert GraspEnvelope.from_grid(_grid(RATES), TRAINED, min_success=0.5).judge((0.15, 0.3, 0.06)).inside
    assert (
        not GraspEnvelope.from_grid(_grid(RATES), TRAINED, min_success=0.51).judge((0.15, 0.3, 0.06)).inside
    )


def test_json_round_trip_keeps_every_verdict() -> None:
    envelope = GraspEnvelope.from_grid(_grid(RATES), TRAINED)
    again = GraspEnvelope.from_json(envelope.to_json())
    assert again == envelope
    assert again.source == {
        "env_id": "OccludedGrasp-Ground-v1",
        "env_kwargs": {},
        "episodes_per_cell": 20,
        "first_seed": 1_000_000,
    }
    assert manifest_envelope({"grasp_envelope": envelope.to_json()}) == envelope
    assert manifest_envelope({}) is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda g, t: g.update(axes=["object_size_y", "table_friction"]), "also varies ['table_friction']"),
        (
            lambda g, t: t.update(object_size_x=(0.14, 0.16)),
            "object_size_x was trained over [0.14, 0.16] and the grid does not vary it",
        ),
        (lambda g, t: g["cells"].pop(), "the grid has 8 cells, its axes' values make 9"),
    ],
)
def test_bad_grids_are_refused_by_name(change: Any, message: str) -> None:
    grid, trained = _grid(RATES), dict(TRAINED)
    change(grid, trained)
    with pytest.raises(ValueError, match=re.escape(message)):
        GraspEnvelope.from_grid(grid, trained)


def test_bad_envelopes_are_refused_by_name() -> None:
    cells = {(0.05,): (1.0, 20)}
    with pytest.raises(ValueError, match=re.escape("min_success=0 must be in (0, 1]")):
        GraspEnvelope(("object_size_z",), cells, {"object_size_x": 0.15, "object_size_y": 0.2}, min_success=0)
    with pytest.raises(ValueError, match=re.escape("must cover each of ['object_size_x'")):
        GraspEnvelope(("object_size_z",), cells, {"object_size_x": 0.15})
    with pytest.raises(ValueError, match=re.escape("['table_friction'] are not box extents")):
        GraspEnvelope(("table_friction",), cells, {})


def test_record_envelope_leaves_the_weights_and_loads_back(tmp_path: Path) -> None:
    folder = tmp_path / "side"
    shutil.copytree(resources.files("occluded_grasp_agents") / "pretrained" / "side", folder)  # type: ignore[arg-type]
    before = {p.name: p.read_bytes() for p in folder.glob("*.safetensors")}
    side_trained = {"object_size_x": (0.06, 0.06), "object_size_y": (0.2, 0.2), "object_size_z": (0.06, 0.06)}
    grid = {"axes": ["object_size_x", "object_size_z"], "cells": []}
    grid["cells"] = [
        {"cell": {"object_size_x": x, "object_size_z": z}, "success_rate": 0.9, "episodes": 20}
        for x in (0.05, 0.06)
        for z in (0.05, 0.06)
    ]
    envelope = GraspEnvelope.from_grid(grid, side_trained)
    record_envelope(folder, envelope)
    assert {p.name: p.read_bytes() for p in folder.glob("*.safetensors")} == before
    assert load_policy(folder).envelope == envelope
    assert not list(folder.glob(".*tmp*"))  # nothing half-written left beside it
    with pytest.raises(FileNotFoundError, match="no such checkpoint folder"):
        record_envelope(tmp_path / "missing", envelope)
