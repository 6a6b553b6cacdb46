"""Selector decisions on constructed observations, the give-up path, and a real rollout."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
import pytest

from occluded_grasp_agents.envelope import GraspEnvelope
from occluded_grasp_env.scripted import reach_goal_action
from policy_selector import (
    OracleSelector,
    Policy,
    QValueSelector,
    SelectorPolicy,
    SizeSelector,
    from_pretrained,
    make_selector,
)

OBS = {"observation": np.zeros(21), "desired_goal": np.zeros(7), "achieved_goal": np.zeros(7)}


class FixedPolicy:
    """A policy with a constant action and a constant value, to pin the selector's inputs."""

    def __init__(self, action: float, value: float) -> None:
        self.action, self.value, self.resets = action, value, 0

    def reset(self, info: Mapping[str, Any]) -> None:
        self.resets += 1

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return np.full(6, self.action)

    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        return self.value


def _pair(ground_q: float = -5.0, side_q: float = -1.0) -> dict[str, Policy]:
    return {"ground": FixedPolicy(0.1, ground_q), "side": FixedPolicy(-0.1, side_q)}


@pytest.mark.parametrize(
    ("size", "expected"),
    [
        ((0.06, 0.20, 0.06), "side"),  # Table I side/none box: x fits across the fingers
        ((0.15, 0.20, 0.05), "ground"),  # Table I ground box: too long in x, height fits
        ((0.20, 0.06, 0.05), "ground"),  # only y small: the report's rule picked "side" (D3)
        ((0.07, 0.30, 0.30), "side"),
        ((0.15, 0.20, 0.12), None),  # nothing fits: explicit give-up
    ],
)
def test_size_selector(size: tuple[float, float, float], expected: str | None) -> None:
    decision = SizeSelector(limits="gripper").decide(OBS, {"object_size": np.array(size)}, _pair())
    assert decision.name == expected
    assert decision.reason


def _measured_pair() -> dict[str, Policy]:
    """Two policies with envelopes shaped like the shipped ones' grids."""
    pair = _pair()
    side = {(x, z): 0.95 for x in (0.04, 0.06) for z in (0.05, 0.06)}
    side[(0.04, 0.06)] = 0.45  # a narrow tall box fails, as the shipped Side policy does
    pair["side"].envelope = GraspEnvelope(  # type: ignore[attr-defined]
        ("object_size_x", "object_size_z"), {c: (r, 20) for c, r in side.items()}, {"object_size_y": 0.2}
    )
    ground = {(y, z): 1.0 if z < 0.07 else 0.0 for y in (0.15, 0.3) for z in (0.05, 0.06, 0.075)}
    pair["ground"].envelope = GraspEnvelope(  # type: ignore[attr-defined]
        ("object_size_y", "object_size_z"), {c: (r, 20) for c, r in ground.items()}, {"object_size_x": 0.15}
    )
    return pair


@pytest.mark.parametrize(
    ("size", "expected", "in_reason"),
    [
        ((0.06, 0.20, 0.06), "side", "side inside the measured envelope"),
        ((0.05, 0.20, 0.05), "side", "inside"),  # between two grid widths: both neighbours passed
        ((0.15, 0.20, 0.05), "ground", "ground inside"),
        ((0.15, 0.25, 0.065), None, "measured 0% at y 0.15, z 0.075"),  # next to a failed cell
        ((0.04, 0.20, 0.06), None, "side: measured 45% at x 0.04, z 0.06 (needs 80%)"),
        ((0.06, 0.25, 0.06), None, "side: y 0.250 m not measured (trained 0.200)"),
        ((0.15, 0.20, 0.08), None, "ground: z 0.080 m outside the measured 0.050-0.075"),
    ],
)
def test_the_measured_size_rule_takes_only_boxes_inside_an_envelope(
    size: tuple[float, float, float], expected: str | None, in_reason: str
) -> None:
    decision = SizeSelector().decide(OBS, {"object_size": np.array(size)}, _measured_pair())
    assert decision.name == expected
    assert in_reason in decision.reason


def test_size_gripper_is_the_geometric_rule_by_name() -> None:
    selector = make_selector("size-gripper")
    assert isinstance(selector, SizeSelector) and selector.limits == "gripper"
    assert selector.decide(OBS, {"object_size": np.array([0.06, 0.2, 0.06])}, _pair()).name == "side"


def test_the_measured_size_rule_needs_an_envelope() -> None:
    with pytest.raises(ValueError, match=r"policy 'side' records no grasp envelope.*limits='gripper'"):
        SizeSelector().decide(OBS, {"object_size": np.array([0.06, 0.2, 0.06])}, _pair())
    with pytest.raises(ValueError, match=r"limits='box'; allowed: \['measured', 'gripper'\]"):
        SizeSelector(limits="box")


def test_size_selector_needs_the_size_and_the_policies() -> None:
    with pytest.raises(ValueError, match="object_size"):
        SizeSelector().decide(OBS, {}, _pair())
    with pytest.raises(ValueError, match="needs a policy named 'side'"):
        SizeSelector().decide(OBS, {"object_size": np.ones(3) * 0.05}, {"ground": FixedPolicy(0, 0)})
    with pytest.raises(ValueError, match="margin"):
        SizeSelector(margin=0.1)


def test_qvalue_selector_picks_the_highest_value() -> None:
    assert QValueSelector().decide(OBS, {}, _pair(ground_q=-5, side_q=-1)).name == "side"
    assert (
        QValueSelector().decide(OBS, {}, _pair(ground_q=-0.5, side_q=-1)).name == "ground"
    )  # not the lower (D2)


def test_qvalue_redecision_uses_hysteresis() -> None:
    policies = _pair(ground_q=-1.0, side_q=-1.2)
    selector = QValueSelector(redecide=True, hysteresis=0.5)
    first = selector.decide(OBS, {}, policies)
    assert first.name == "ground"
    policies["side"].value = -0.8  # type: ignore[attr-defined]  # better, but within the hysteresis
    assert selector.redecide(OBS, first, policies).name == "ground"
    policies["side"].value = 0.0  # type: ignore[attr-defined]
    switched = selector.redecide(OBS, first, policies)
    assert switched.name == "side" and "switched" in switched.reason
    assert QValueSelector().redecide(OBS, first, policies) is first  # decide-once by default


def test_oracle_uses_the_true_type() -> None:
    oracle = OracleSelector()
    assert [oracle.decide(OBS, {"occlusion_type": i}, _pair()).name for i in range(3)] == [
        "ground",
        "side",
        "side",
    ]
    with pytest.raises(ValueError, match="unknown occlusion types"):
        OracleSelector({"wall": "side"})


def test_selector_policy_gives_up_with_zero_actions_and_a_reason() -> None:
    policy = SelectorPolicy(_pair(), SizeSelector(limits="gripper"))
    policy.reset({"object_size": np.array([0.3, 0.3, 0.3])})
    np.testing.assert_array_equal(policy.act(OBS), np.zeros(6))
    assert policy.chosen is None and "exceed" in policy.reason
    with pytest.raises(ValueError, match="no policy chosen"):
        policy.q_value(OBS, np.zeros(6))
    with pytest.raises(ValueError, match="allowed"):
        make_selector("coin")


def test_selector_policy_is_itself_a_policy() -> None:
    policy = SelectorPolicy(_pair(), QValueSelector())
    assert isinstance(policy, Policy)
    policy.reset({})
    np.testing.assert_array_equal(policy.act(OBS), np.full(6, -0.1))
    assert policy.chosen == "side" and policy.q_value(OBS, np.zeros(6)) == -1.0
    assert all(p.resets == 1 for p in policy.policies.values())  # type: ignore[attr-defined]


class ReachPolicy:
    """The scripted reach-the-goal controller as a Policy (value: minus the goal distance)."""

    def __init__(self) -> None:
        self.info: Mapping[str, Any] = {}

    def reset(self, info: Mapping[str, Any]) -> None:
        self.info = info

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return reach_goal_action(dict(observation), dict(self.info))

    def q_value(self, observation: Mapping[str, Any], action: Any) -> float:
        return -float(np.linalg.norm(observation["achieved_goal"][:3] - observation["desired_goal"][:3]))


def test_a_real_rollout_through_the_selector() -> None:
    env = gymnasium.make("OccludedGrasp-Mixed-v1", lift_at_end=True, horizon=40)
    policy = SelectorPolicy({"ground": ReachPolicy(), "side": ReachPolicy()}, SizeSelector(limits="gripper"))
    obs, info = env.reset(seed=0, options={"occlusion_type": "none"})
    policy.reset(info)
    for child in policy.policies.values():
        child.reset(info)
    done = False
    while not done:
        obs, _, _, truncated, info = env.step(policy.act(obs))
        for child in policy.policies.values():
            child.info = info  # type: ignore[attr-defined]  # the scripted policy reads the box pose
        done = truncated
    assert policy.chosen == "side"
    assert info["is_success"] and info["lift_success"]


def test_from_pretrained_runs_the_ground_policy_on_a_ground_box() -> None:
    """The shipped policies behind the size rule: one real Ground episode, grasped and lifted."""
    from policy_selector.evaluate import run_scenario

    policy = from_pretrained("size")
    assert sorted(policy.policies) == ["ground", "side"]
    (episode,) = run_scenario(policy, "ground", 1, lift=True)
    assert episode.chosen == episode.expected == "ground"
    assert episode.success and episode.lift_success
