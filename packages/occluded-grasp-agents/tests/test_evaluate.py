"""Success-rate intervals of the evaluation."""

from __future__ import annotations

import pytest

from occluded_grasp_agents.evaluate import wilson_interval


def test_wilson_interval_reaches_the_ends_exactly_at_zero_and_all_successes() -> None:
    assert wilson_interval(100, 100) == (pytest.approx(0.963, abs=1e-3), 1.0)
    assert wilson_interval(0, 100) == (0.0, pytest.approx(0.037, abs=1e-3))
    low, high = wilson_interval(98, 100)
    assert low == pytest.approx(0.930, abs=1e-3) and high == pytest.approx(0.9945, abs=1e-3)


def test_wilson_interval_rejects_impossible_counts() -> None:
    with pytest.raises(ValueError, match="n=0 must be > 0"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match=r"successes=5 must be within \[0, 4\]"):
        wilson_interval(5, 4)
