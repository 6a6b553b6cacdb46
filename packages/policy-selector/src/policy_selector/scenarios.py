"""The scenarios a selector is evaluated on: one per registered env id, and who should serve each.

``mixed`` draws the occlusion type per episode. Both tables derive from the env package's
registered ids and the selectors' pairing, so a new task id shows up here without an edit.
"""

from __future__ import annotations

from typing import Final

from occluded_grasp_env import ENV_IDS, OCCLUSION_TYPES
from policy_selector.selectors import POLICY_FOR_OCCLUSION

#: Scenario name (the env's occlusion setting) → registered env id.
SCENARIOS: Final[dict[str, str]] = {occlusion: env_id for env_id, occlusion in ENV_IDS.items()}
#: The scenarios with a single occlusion type (every one but ``mixed``).
SINGLE_TYPE_SCENARIOS: Final[tuple[str, ...]] = tuple(s for s in SCENARIOS if s in OCCLUSION_TYPES)


def expected_policy(occlusion: str) -> str:
    """The policy that should serve a box of this occlusion type."""
    try:
        return POLICY_FOR_OCCLUSION[occlusion]
    except KeyError:
        raise ValueError(f"occlusion={occlusion!r}; allowed: {list(POLICY_FOR_OCCLUSION)}") from None


def check_scenario(scenario: str) -> str:
    """``scenario``'s env id, or a ValueError naming the allowed scenarios."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario={scenario!r}; allowed: {list(SCENARIOS)}")
    return SCENARIOS[scenario]
