from importlib import metadata, resources

import pytest

import occluded_grasp_agents
from occluded_grasp_agents.adr import BUILTIN


def test_version_matches_distribution() -> None:
    assert occluded_grasp_agents.__version__ == metadata.version("occluded-grasp-agents")


def test_installed_as_a_wheel_with_its_type_marker() -> None:
    direct_url = metadata.distribution("occluded-grasp-agents").read_text("direct_url.json") or ""
    if '"editable": true' in direct_url:
        pytest.skip("editable install: nox -s tests checks the wheel")
    assert "site-packages" in str(resources.files("occluded_grasp_agents"))
    assert (resources.files("occluded_grasp_agents") / "py.typed").is_file()
    for name in BUILTIN:
        assert (resources.files("occluded_grasp_agents") / "adr_configs" / f"{name}.json").is_file()


def test_importing_the_package_registers_the_env_ids() -> None:
    import subprocess
    import sys

    code = "import occluded_grasp_agents, gymnasium; print(gymnasium.make('OccludedGrasp-Side-v1').spec.id)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "OccludedGrasp-Side-v1"
