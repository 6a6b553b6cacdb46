"""Colored exploration noise: what the collector's actions are made of."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from agent_helpers import tiny_config, train
from safetensors.torch import load_file
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from occluded_grasp_agents.exploration import ColoredNoisePolicy
from occluded_grasp_agents.models import NetworkSpec, make_actor

SPEC = NetworkSpec(observation_dim=5, goal_dim=2, action_dim=3, hidden_sizes=(8,))


def _inputs(num_envs: int) -> TensorDict:
    torch.manual_seed(0)
    return TensorDict(
        {"observation": torch.randn(num_envs, 5), "desired_goal": torch.randn(num_envs, 2)},
        batch_size=[num_envs],
    )


def _episode(policy: ColoredNoisePolicy, steps: int, num_envs: int) -> torch.Tensor:
    actions = []
    with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():
        for _ in range(steps):
            actions.append(policy(_inputs(num_envs))["action"].clone())
    return torch.stack(actions, dim=1)  # (envs, steps, action)


def test_actions_are_the_squashed_gaussian_with_the_drawn_noise() -> None:
    actor = make_actor(SPEC)
    policy = ColoredNoisePolicy(actor, beta=1.0, num_envs=4, action_dim=3, episode_steps=40)
    policy.new_episodes(seed=7)
    noise = policy._noise
    assert noise is not None and noise.shape == (4, 40, 3)
    actions = _episode(policy, 2, 4)
    with torch.no_grad():
        params = actor.get_dist_params(_inputs(4))
    expected = torch.tanh(params["loc"] + params["scale"] * noise[:, 1])
    torch.testing.assert_close(actions[:, 1], expected, rtol=0, atol=1e-6)


def test_the_same_seed_draws_the_same_noise_and_another_seed_other_noise() -> None:
    policy = ColoredNoisePolicy(make_actor(SPEC), beta=1.0, num_envs=2, action_dim=3, episode_steps=40)
    policy.new_episodes(seed=3)
    first = policy._noise.clone()  # type: ignore[union-attr]
    policy.new_episodes(seed=3)
    assert torch.equal(first, policy._noise)  # type: ignore[arg-type]
    policy.new_episodes(seed=4)
    assert not torch.equal(first, policy._noise)  # type: ignore[arg-type]


@pytest.mark.parametrize(("beta", "low", "high"), [(1.0, 0.3, 0.9), (2.0, 0.8, 1.0)])
def test_the_noise_is_unit_gaussian_per_step_and_correlated_over_time(
    beta: float, low: float, high: float
) -> None:
    policy = ColoredNoisePolicy(make_actor(SPEC), beta=beta, num_envs=500, action_dim=3, episode_steps=40)
    policy.new_episodes(seed=0)
    noise = policy._noise.numpy()  # type: ignore[union-attr]
    assert abs(noise.mean()) < 0.1 and 0.8 < noise.std() < 1.2
    lag1 = np.mean(noise[:, 1:] * noise[:, :-1]) / np.mean(noise * noise)
    assert low < lag1 < high  # white noise would give 0


def test_deterministic_mode_is_the_actor_itself() -> None:
    actor = make_actor(SPEC)
    policy = ColoredNoisePolicy(actor, beta=1.0, num_envs=2, action_dim=3, episode_steps=40)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        got = policy(_inputs(2))["action"]
        want = actor(_inputs(2))["action"]
    assert torch.equal(got, want)


def test_collecting_needs_fresh_noise_each_batch() -> None:
    policy = ColoredNoisePolicy(make_actor(SPEC), beta=1.0, num_envs=1, action_dim=3, episode_steps=2)
    with pytest.raises(RuntimeError, match="call new_episodes"):
        _episode(policy, 1, 1)
    policy.new_episodes(seed=0)
    with pytest.raises(RuntimeError, match="drawn for 2 steps, asked for step 3"):
        _episode(policy, 3, 1)


def test_bad_betas_are_refused() -> None:
    with pytest.raises(ValueError, match=r"noise_beta=-1.0 must be in \[0, 4\]"):
        tiny_config(noise_beta=-1.0).validate()
    with pytest.raises(ValueError, match=r"noise_beta=1\.0 draws each episode.s noise in this process"):
        tiny_config(noise_beta=1.0, collectors=2).validate()
    with pytest.raises(ValueError, match=r"beta=0\.0 must be > 0"):
        ColoredNoisePolicy(make_actor(SPEC), beta=0.0, num_envs=1, action_dim=3, episode_steps=40)


def test_a_pink_noise_run_explores_otherwise_and_resumes_bit_for_bit(tmp_path: Path) -> None:
    pink = train(tmp_path / "pink", noise_beta=1.0)
    train(tmp_path / "split", noise_beta=1.0, total_steps=120)
    train(tmp_path / "split", resume=True, noise_beta=1.0)
    white = train(tmp_path / "white")
    assert isinstance(pink.collection_policy, ColoredNoisePolicy)
    buffered = {name: t.buffer[:200]["action"] for name, t in (("pink", pink), ("white", white))}
    assert not torch.equal(buffered["pink"], buffered["white"])  # other actions were collected
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(tmp_path / "pink" / "policy" / name))
        b = load_file(str(tmp_path / "split" / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after resume"
