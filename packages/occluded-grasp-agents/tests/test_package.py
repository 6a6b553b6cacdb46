import occluded_grasp_agents


def test_version_matches_distribution() -> None:
    from importlib.metadata import version

    assert occluded_grasp_agents.__version__ == version("occluded-grasp-agents")
