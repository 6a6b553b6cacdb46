from importlib import metadata, resources

import pytest

import policy_selector


def test_version_matches_distribution() -> None:
    assert policy_selector.__version__ == metadata.version("policy-selector")


def test_installed_as_a_wheel_with_its_type_marker() -> None:
    direct_url = metadata.distribution("policy-selector").read_text("direct_url.json") or ""
    if '"editable": true' in direct_url:
        pytest.skip("editable install: nox -s tests checks the wheel")
    assert "site-packages" in str(resources.files("policy_selector"))
    assert (resources.files("policy_selector") / "py.typed").is_file()
    for name in ("ground", "side"):  # the calibrated critics travel in the wheel
        folder = resources.files("policy_selector") / "shipped_calibration" / name
        assert (folder / "critic.safetensors").is_file() and (folder / "calibration.json").is_file()
