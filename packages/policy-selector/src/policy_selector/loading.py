"""Build a ``SelectorPolicy`` from checkpoints or from the pretrained policies."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from occluded_grasp_agents import load_policy, pretrained_names
from occluded_grasp_agents.policy import LoadedPolicy
from policy_selector.calibration import PRETRAINED_SOURCES, apply_calibration, shipped_calibration
from policy_selector.selector_policy import SelectorPolicy
from policy_selector.selectors import make_selector


def load_candidates(
    sources: Mapping[str, str | Path], *, calibration: Path | None = None
) -> dict[str, LoadedPolicy]:
    """``load_policy(source)`` for each name (a checkpoint folder or a pretrained name).

    ``calibration``: a folder written by ``policy-selector calibrate`` whose critics replace the
    trained ones (checked to belong to the same actors).
    """
    policies = {name: load_policy(source) for name, source in sources.items()}
    if calibration is not None:
        apply_calibration(policies, calibration)
    return policies


def from_checkpoints(
    selector: str, sources: Mapping[str, str | Path], *, calibration: Path | None = None
) -> SelectorPolicy:
    """The ``selector`` rule over ``load_candidates(sources, calibration=calibration)``."""
    return SelectorPolicy(load_candidates(sources, calibration=calibration), make_selector(selector))


def from_pretrained(selector: str, *, calibrated: bool = True) -> SelectorPolicy:
    """Over the pretrained ``ground`` and ``side`` policies of occluded-grasp-agents.

    With ``calibrated`` (the default), their critics are the shipped re-fit on all three
    scenarios (``policy_selector.calibration``), which the Q-value rule needs; the actions
    are the same either way.
    """
    missing = [name for name in PRETRAINED_SOURCES if name not in pretrained_names()]
    if missing:
        raise FileNotFoundError(
            f"pretrained policies {missing} are not shipped with this occluded-grasp-agents; "
            f"available: {pretrained_names()}"
        )
    return from_checkpoints(
        selector, PRETRAINED_SOURCES, calibration=shipped_calibration() if calibrated else None
    )
