"""Build a ``SelectorPolicy`` from checkpoints or from the pretrained policies."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from occluded_grasp_agents import load_policy, pretrained_names
from occluded_grasp_agents.policy import LoadedPolicy
from policy_selector.calibration import (
    PRETRAINED_SOURCES,
    apply_calibration,
    shipped_calibration,
    training_discounts,
)
from policy_selector.selector_policy import SelectorPolicy
from policy_selector.selectors import QValueSelector, make_selector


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
    """The ``selector`` rule over ``load_candidates(sources, calibration=calibration)``.

    The Q-value rule over trained critics refuses policies trained at different discounts:
    their values sum different horizons of reward (a calibration fits them at one).
    """
    rule = make_selector(selector)
    policies = load_candidates(sources, calibration=calibration)
    if isinstance(rule, QValueSelector) and calibration is None:
        discounts = training_discounts(policies)
        if len(set(discounts.values())) > 1:
            raise ValueError(
                f"selector={selector!r} over trained critics of different discounts {discounts}: "
                "their values are not comparable; calibrate them at one "
                "(`policy-selector calibrate --gamma G`) and pass the calibration"
            )
    return SelectorPolicy(policies, rule)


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
