import policy_selector


def test_version_matches_distribution() -> None:
    from importlib.metadata import version

    assert policy_selector.__version__ == version("policy-selector")
