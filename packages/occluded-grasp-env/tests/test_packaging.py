"""The installed wheel carries its package data (the tests run against installed wheels)."""

from __future__ import annotations

import zipfile
from importlib import metadata, resources
from pathlib import Path

import pytest

import occluded_grasp_env

ASSETS = ("scene.xml", "panda.xml")


def test_assets_are_installed_package_data() -> None:
    folder = resources.files("occluded_grasp_env") / "assets"
    for name in ASSETS:
        assert (folder / name).is_file(), f"{name} missing from the installed package"
    assert (resources.files("occluded_grasp_env") / "py.typed").is_file()


def test_distribution_records_the_assets() -> None:
    direct_url = metadata.distribution("occluded-grasp-env").read_text("direct_url.json") or ""
    if '"editable": true' in direct_url:
        pytest.skip("editable install: nox -s tests checks the wheel")
    files = {str(f) for f in metadata.files("occluded-grasp-env") or []}
    for name in ASSETS:
        assert f"occluded_grasp_env/assets/{name}" in files


def test_built_wheel_contains_every_source_file(tmp_path: Path) -> None:
    """Build the wheel from the source tree and compare it with that tree, file by file."""
    pytest.importorskip("hatchling")
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--wheel-dir",
            str(tmp_path),
            str(root),
        ],
        check=True,
    )
    (wheel,) = tmp_path.glob("occluded_grasp_env-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    src = root / "src"
    expected = {
        str(p.relative_to(src)) for p in src.rglob("*") if p.is_file() and "__pycache__" not in p.parts
    }
    assert expected <= names, f"missing from the wheel: {sorted(expected - names)}"
    assert occluded_grasp_env.__version__ == metadata.version("occluded-grasp-env")
