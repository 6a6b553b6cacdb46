"""The three sdists, built from the source tree, install in a fresh virtual environment and
carry their package data; every sdist and wheel passes ``twine check``."""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PACKAGES = ("occluded-grasp-env", "occluded-grasp-agents", "policy-selector")
#: What each distribution must carry besides its modules (paths inside the import package).
PACKAGE_DATA = {
    "occluded_grasp_env": ["assets/scene.xml", "assets/panda.xml", "py.typed"],
    "occluded_grasp_agents": [
        "adr_configs/multigrasp.json",
        "adr_configs/physics.json",
        "pretrained/ground/actor.safetensors",
        "pretrained/ground/critic.safetensors",
        "pretrained/ground/manifest.json",
        "pretrained/side/actor.safetensors",
        "pretrained/side/critic.safetensors",
        "pretrained/side/manifest.json",
        "py.typed",
    ],
    "policy_selector": [
        "shipped_calibration/ground/critic.safetensors",
        "shipped_calibration/ground/calibration.json",
        "shipped_calibration/side/critic.safetensors",
        "shipped_calibration/side/calibration.json",
        "py.typed",
    ],
}


def _run(*command: str | Path, cwd: Path | None = None) -> str:
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True, cwd=cwd, check=False)
    assert result.returncode == 0, f"{command}:\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}"
    return result.stdout


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("build")
    pytest.importorskip("hatchling")
    out = tmp_path_factory.mktemp("dist")
    for package in PACKAGES:  # an sdist, then a wheel built from that sdist
        _run(sys.executable, "-m", "build", "--no-isolation", "--outdir", out, ROOT / "packages" / package)
    return out


def test_every_sdist_and_wheel_carries_the_licence(dist: Path) -> None:
    licence = (ROOT / "LICENSE").read_text()
    for package in PACKAGES:
        assert (ROOT / "packages" / package / "LICENSE").read_text() == licence, package
    wheels, sdists = sorted(dist.glob("*.whl")), sorted(dist.glob("*.tar.gz"))
    assert len(wheels) == len(sdists) == len(PACKAGES)
    for wheel in wheels:
        names = zipfile.ZipFile(wheel).namelist()
        assert any(name.endswith(".dist-info/licenses/LICENSE") for name in names), wheel.name
        metadata = next(n for n in names if n.endswith(".dist-info/METADATA"))
        text = zipfile.ZipFile(wheel).read(metadata).decode()
        assert "License-Expression: Apache-2.0" in text
        for version in ("3.11", "3.12", "3.13"):
            assert f"Programming Language :: Python :: {version}" in text


def test_twine_check_passes(dist: Path) -> None:
    pytest.importorskip("twine")
    out = _run(sys.executable, "-m", "twine", "check", "--strict", *sorted(dist.iterdir()))
    assert out.count("PASSED") == 2 * len(PACKAGES), out


def test_sdists_install_in_a_fresh_venv_with_their_package_data(dist: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    _run(sys.executable, "-m", "venv", venv)
    python = venv / "bin" / "python"
    # The venv sees this environment's dependencies (torch and the rest, after its own
    # site-packages) but gets our three packages from the sdists alone.
    site = Path(_run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").strip())
    here = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "dependencies.pth").write_text("".join(f"{path}\n" for path in sorted(here)))
    sdists = sorted(dist.glob("*.tar.gz"))
    _run(
        python,
        "-m",
        "pip",
        "install",
        "--quiet",
        "--no-deps",
        "--no-build-isolation",
        "--ignore-installed",
        *sdists,
    )
    probe = (
        "import importlib, json, sys\n"
        "from importlib import resources\n"
        f"data = {PACKAGE_DATA!r}\n"
        "out = {}\n"
        "for name, files in data.items():\n"
        "    module = importlib.import_module(name)\n"
        "    root = resources.files(name)\n"
        "    missing = [f for f in files if not (root / f).is_file()]\n"
        "    out[name] = {'file': module.__file__, 'missing': missing}\n"
        "print(json.dumps(out))\n"
    )
    found = json.loads(_run(python, "-c", probe, cwd=tmp_path))
    for name, record in found.items():
        assert record["file"].startswith(str(venv)), f"{name} imported from {record['file']}, not the venv"
        assert record["missing"] == [], name


def test_changelog_and_citation_name_the_released_version() -> None:
    from importlib import metadata

    versions = {metadata.version(package) for package in PACKAGES}
    assert len(versions) == 1, versions  # released together, one version number
    (version,) = versions
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog and f"## [{version}] - " in changelog
    citation = (ROOT / "CITATION.cff").read_text()
    assert f'version: "{version}"' in citation and "cff-version: 1.2.0" in citation
    assert "Learning to Grasp the Ungraspable with Emergent Extrinsic Dexterity" in citation
