"""The scenarios a selector is evaluated on: one per task, and who should serve each.

``mixed`` draws the occlusion type per episode. A scenario runs on the env version its policies
were trained on (every candidate must name the same one), so a selector over ``-v0`` policies
is evaluated on ``-v0`` dynamics. The tables derive from the env package's registered tasks and
the selectors' pairing, so a new task shows up here without an edit.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Final

from occluded_grasp_env import LATEST_VERSION, OCCLUSION_TYPES, env_id, version_of
from occluded_grasp_env.registration import TASKS
from policy_selector.selectors import POLICY_FOR_OCCLUSION

#: Scenario names: the env's ``occlusion`` settings.
SCENARIOS: Final[tuple[str, ...]] = tuple(TASKS.values())
#: The scenarios with a single occlusion type (every one but ``mixed``).
SINGLE_TYPE_SCENARIOS: Final[tuple[str, ...]] = tuple(s for s in SCENARIOS if s in OCCLUSION_TYPES)


def expected_policy(occlusion: str) -> str:
    """The policy that should serve a box of this occlusion type."""
    try:
        return POLICY_FOR_OCCLUSION[occlusion]
    except KeyError:
        raise ValueError(f"occlusion={occlusion!r}; allowed: {list(POLICY_FOR_OCCLUSION)}") from None


def scenario_env_id(scenario: str, version: str = LATEST_VERSION) -> str:
    """The registered env id of ``scenario`` in ``version``; a ValueError names the allowed ones."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario={scenario!r}; allowed: {list(SCENARIOS)}")
    return env_id(scenario, version)


def shared_version(policies: Iterable[object]) -> str:
    """The env version the candidates were trained on (from their ``env_id``); they must agree.

    Policies that name no env id (hand-written ones) accept any version; with none named, the
    latest.
    """
    versions = {version_of(getattr(p, "env_id")) for p in policies if getattr(p, "env_id", None)}  # noqa: B009
    if len(versions) > 1:
        raise ValueError(
            f"the policies were trained on different env versions {sorted(versions)}; one env runs them all"
        )
    return versions.pop() if versions else LATEST_VERSION
