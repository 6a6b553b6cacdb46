"""Bad input fails loudly with the allowed values; physics blow-ups end the episode cleanly."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from env_helpers import make
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from occluded_grasp_env.scripted import reach_goal_action


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.full(6, np.nan), "NaN or inf"),
        (np.array([0, 0, np.inf, 0, 0, 0]), "NaN or inf"),
        (np.zeros(5), r"shape \(5,\), expected \(6,\)"),
        (np.zeros((1, 6)), r"shape \(1, 6\)"),
        ("up", "numeric|shape"),
    ],
)
def test_bad_actions_raise(action: Any, match: str) -> None:
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_out_of_range_actions_are_clipped() -> None:
    big, unit = make(joint_noise=0.0), make(joint_noise=0.0)
    big.reset(seed=0)
    unit.reset(seed=0)
    a, *_ = big.step(np.array([5.0, 0, -7.0, 0, 0, 0]))
    b, *_ = unit.step(np.array([1.0, 0, -1.0, 0, 0, 0]))
    np.testing.assert_array_equal(a["observation"], b["observation"])


def test_step_before_reset_explains() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        make().unwrapped.step(np.zeros(6))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controller": "osc7d"}, r"controller='osc7d'; allowed: \['osc6d', 'xz'\]"),
        ({"osc_law": "pd"}, "allowed: \\['impedance', 'operational'\\]"),
        ({"physics": "slow"}, "allowed: \\['reference', 'fast'\\]"),
        ({"goal_range": "top"}, "allowed: \\['fixed', 'all', 'left', 'front', 'right', 'back'\\]"),
        ({"goal_range": (3.0, 1.0)}, "0 <= min <= max <= 4"),
        ({"object_size": (0.1, 0.2)}, "full extents"),
        ({"object_size": (0.1, 0.2, 0.9)}, "within \\[0.01, 0.4\\]"),
        ({"wall_gap": -0.1}, "must be >= 0"),
        ({"joint_noise": -1.0}, "joint_noise"),
        ({"control_freq": 50.0}, ">= 100"),
        ({"control_freq": 300.0}, "allowed: \\[200.0, 100.0\\]"),
        ({"render_mode": "video"}, "allowed: \\[None, 'human', 'rgb_array', 'depth_array'\\]"),
        ({"camera": "eye"}, "allowed: \\['frontview'"),
        ({"width": 5000}, "width"),
        ({"randomization": {"table_fricton": 0.3}}, "unknown randomization 'table_fricton'"),
        ({"randomization": {"table_friction": (0.5, 0.1)}}, "low must be <= high"),
        ({"kp_position": float("nan")}, "kp_position"),
        ({"wall_penalty": "yes"}, r"wall_penalty='yes'; allowed: None \(per occlusion type\), True, False"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes:UserWarning")
def test_invalid_kwargs_fail_at_make_with_allowed_values(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gymnasium.make("OccludedGrasp-Ground-v1", **kwargs)


def test_unknown_kwarg_lists_the_allowed_ones() -> None:
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'colour'; allowed: \['occlusion'"):
        gymnasium.make("OccludedGrasp-Ground-v1", colour="red")


def test_mixed_rejects_per_type_geometry() -> None:
    with pytest.raises(ValueError, match="fixed per occlusion type"):
        gymnasium.make("OccludedGrasp-Mixed-v1", object_size=(0.1, 0.1, 0.1))
    env = make("OccludedGrasp-Mixed-v1")
    with pytest.raises(ValueError, match="allowed here"):
        env.reset(seed=0, options={"occlusion_type": "wall"})


def test_physics_blow_up_truncates_and_reset_recovers() -> None:
    env = make()
    obs0, _ = env.reset(seed=0)
    env.unwrapped.data.qvel[0] = np.nan
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and not terminated
    assert info["physics_error"]
    assert np.isfinite(reward) and all(np.all(np.isfinite(v)) for v in obs.values())
    obs, info = env.reset(seed=0)
    assert not info["physics_error"]
    np.testing.assert_array_equal(obs["observation"], obs0["observation"])
    _, _, _, truncated, info = env.step(np.zeros(6))
    assert not truncated and not info["physics_error"]


def _succeed(env: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """Reach the free top grasp of the None task with the scripted controller: a real success."""
    obs, info = env.reset(seed=0)
    for _ in range(20):
        obs, _, _, _, info = env.step(reach_goal_action(obs, info))
        if info["is_success"]:
            return obs, info
    raise AssertionError("the scripted reach never succeeded on the unoccluded task")


def test_a_blow_up_after_a_success_is_no_success() -> None:
    """The step that blows up reports neither the previous step's success nor a lift."""
    env = make("OccludedGrasp-None-v1", joint_noise=0.0, lift_at_end=True)
    obs, info = _succeed(env)
    env.unwrapped.data.qvel[0] = np.nan
    next_obs, _, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and not terminated
    assert info["physics_error"]
    assert not info["is_success"]
    assert not info["lift_success"]
    np.testing.assert_array_equal(next_obs["observation"], obs["observation"])  # the last good one


def test_a_blow_up_during_the_lift_is_a_physics_error_without_success(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    env = make("OccludedGrasp-None-v1", joint_noise=0.0, lift_at_end=True, horizon=2)
    obs, info = env.reset(seed=0)
    obs, _, _, truncated, info = env.step(reach_goal_action(obs, info))
    assert not truncated and not info["physics_error"]
    unwrapped = env.unwrapped
    simulate = unwrapped._simulate  # type: ignore[attr-defined]

    def blow_up_in_the_lift(ticks: int, goal_at: Any = None) -> bool:
        return True if goal_at is not None else bool(simulate(ticks, goal_at))

    monkeypatch.setattr(unwrapped, "_simulate", blow_up_in_the_lift)
    _, _, _, truncated, info = env.step(reach_goal_action(obs, info))
    assert truncated
    assert info["physics_error"] and not info["is_success"] and not info["lift_success"]


def test_observations_stay_inside_the_space_after_rounding() -> None:
    """A case the fuzzer found: a quaternion product rounded to 1 + 1e-16 left the Box."""
    env = make("OccludedGrasp-Side-v1", wall_gap=0.0, randomization={"table_friction": 0.4375})
    env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(np.array([0, 0, 0, 0, 0, 1.0]))
        assert env.observation_space.contains(obs)
        assert np.all(np.abs(obs["achieved_goal"][3:]) <= 1.0)


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    actions=st.lists(
        st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=6, max_size=6), min_size=1, max_size=4
    ),
    physics=st.sampled_from(["fast", "reference"]),
    osc_law=st.sampled_from(["impedance", "operational"]),
    gap=st.floats(0.0, 0.1),
    friction=st.floats(0.1, 1.0),
)
def test_fuzzed_actions_and_kwargs_keep_the_contract(
    actions: list[list[float]], physics: str, osc_law: str, gap: float, friction: float
) -> None:
    env = make(
        "OccludedGrasp-Side-v1",
        physics=physics,
        osc_law=osc_law,
        wall_gap=gap,
        randomization={"table_friction": friction},
    )
    obs, _ = env.reset(seed=0)
    for action in actions:
        obs, reward, terminated, _, info = env.step(np.array(action))
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward) and reward <= 0.0 and not terminated
        assert not info["physics_error"]
