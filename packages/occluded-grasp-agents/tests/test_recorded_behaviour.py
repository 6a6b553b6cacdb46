"""Refactoring must not change behaviour: env rollouts, short training runs and the shipped
policies' evaluation episodes against values recorded before the code was reorganised.

``data/recorded_behaviour.json`` holds the values and the CPU they were recorded on
(``machine.cpu_signature``: a VM's "AMD EPYC" alone may be either of two generations whose torch
kernels differ in the last bits). The same command gives other floats on another kind of CPU
(docs/training.md, "Repeating a run"), so on the recording CPU every value must match to the last
bit, and elsewhere the discrete outcomes must match and the floats agree to 1e-6 (a policy's whole
episodes: 2e-3). Re-record only for an intended behaviour change:

    python packages/occluded-grasp-agents/tests/test_recorded_behaviour.py
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
import torch

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents import load_policy
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.evaluate import run_episodes
from occluded_grasp_agents.machine import cpu_signature

RECORD = Path(__file__).with_name("data") / "recorded_behaviour.json"
ENV_IDS = (
    "OccludedGrasp-Ground-v0",
    "OccludedGrasp-Side-v0",
    "OccludedGrasp-None-v0",
    "OccludedGrasp-Mixed-v0",
)
TRAIN_RUNS: dict[str, dict[str, Any]] = {
    "default": {},
    "fast-options-adr": {
        "direct_loss": True,
        "vmap_critics": False,
        "adr": "physics",
        "updates_per_step": 2.0,
        "her_ratio": 0.8,
    },
}
TINY_RUN: dict[str, Any] = {
    "env_id": "OccludedGrasp-Ground-v0",  # the default when these were recorded
    "total_steps": 160,
    "warmup_steps": 80,
    "hidden_sizes": [16, 16],
    "batch_size": 32,
    "buffer_size": 1000,
    "eval_interval": 80,
    "eval_episodes": 1,
    "progress": False,
    "threads": 1,
}
POLICY_EPISODES = (
    ("ground", "OccludedGrasp-Ground-v1", 3),
    ("side", "OccludedGrasp-Side-v1", 2),
    ("side", "OccludedGrasp-None-v1", 1),
)


def env_rollout(env_id: str) -> dict[str, Any]:
    """12 steps of seeded random actions: sums of every observation, reward and info value."""
    env = gymnasium.make(env_id, lift_at_end=True, horizon=12)
    rng = np.random.default_rng(7)
    obs, info = env.reset(seed=11)
    sums = {"reset_observation": float(np.sum(obs["observation"]))}
    rewards, successes, lifts = [], [], []
    for _ in range(12):
        obs, reward, _, _, info = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))
        rewards.append(float(reward))
        successes.append(bool(info["is_success"]))
        lifts.append(bool(info["lift_success"]))
    env.close()
    for key in ("observation", "achieved_goal", "desired_goal"):
        sums[key] = float(np.sum(obs[key]))
    sums["object_pose"] = float(np.sum(info["object_pose"]))
    return {"floats": {**sums, "rewards": rewards}, "flags": {"success": successes, "lift": lifts}}


def train_fingerprint(overrides: dict[str, Any]) -> dict[str, Any]:
    """A tiny run's networks (SHA-256 of the weights) and its evaluation history."""
    from occluded_grasp_agents.trainer import Trainer

    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(TrainConfig(**{**TINY_RUN, **overrides}), Path(out))
        progress = trainer.run()
        state = {
            **{f"actor.{k}": v for k, v in trainer.actor.state_dict().items()},
            **trainer.critic_params(),
        }
    digest = hashlib.sha256()
    for key in sorted(state):
        digest.update(key.encode())
        digest.update(state[key].detach().contiguous().numpy().tobytes())
    return {
        "exact": {"weights_sha256": digest.hexdigest(), "updates": progress.updates},
        "floats": {
            "weight_sums": [float(state[k].double().sum()) for k in sorted(state)],
            "eval_final_rewards": [row["mean_final_reward"] for row in progress.history],
        },
    }


def policy_episodes(name: str, env_id: str, episodes: int) -> dict[str, Any]:
    policy = load_policy(name)
    results = run_episodes(policy.act, env_id, policy.env_kwargs, episodes, lift=True)
    return {
        "floats": {
            "final_reward": [r.final_reward for r in results],
            "pos_diff_cm": [r.pos_diff_cm for r in results],
        },
        "flags": {"success": [r.success for r in results], "lift": [r.lift_success for r in results]},
    }


def record_all() -> dict[str, Any]:
    torch.set_num_threads(1)
    return {
        "cpu": cpu_signature(),
        "env": {env_id: env_rollout(env_id) for env_id in ENV_IDS},
        "train": {name: train_fingerprint(overrides) for name, overrides in TRAIN_RUNS.items()},
        "policies": {f"{n} on {e}": policy_episodes(n, e, k) for n, e, k in POLICY_EPISODES},
    }


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    return json.loads(RECORD.read_text())  # type: ignore[no-any-return]


#: How far floats may differ on another kind of CPU: a few env steps or a tiny training run stay
#: within 1e-6; a policy's whole 50-step, contact-rich episodes amplify the last-bit differences
#: further (between the recording Intel Xeon and an AMD EPYC: final rewards up to 3e-4 apart).
CROSS_CPU_TOLERANCE = 1e-6
CROSS_CPU_EPISODE_TOLERANCE = 2e-3


def _compare(
    now: dict[str, Any], then: dict[str, Any], same_cpu: bool, tolerance: float = CROSS_CPU_TOLERANCE
) -> None:
    assert now.get("flags") == then.get("flags")
    if same_cpu:
        assert now.get("exact") == then.get("exact")
        assert now["floats"] == then["floats"]  # to the last bit
        return
    for key, value in then["floats"].items():
        assert np.allclose(now["floats"][key], value, rtol=tolerance, atol=tolerance), key
    for key, value in now["floats"].items():
        assert np.all(np.isfinite(np.asarray(value, dtype=np.float64))), key


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_rollouts_are_unchanged(env_id: str, recorded: dict[str, Any]) -> None:
    _compare(env_rollout(env_id), recorded["env"][env_id], recorded["cpu"] == cpu_signature())


@pytest.mark.parametrize("name", sorted(TRAIN_RUNS))
def test_short_training_runs_are_unchanged(name: str, recorded: dict[str, Any]) -> None:
    threads = torch.get_num_threads()
    try:
        now = train_fingerprint(TRAIN_RUNS[name])
    finally:
        torch.set_num_threads(threads)
    then = recorded["train"][name]
    if recorded["cpu"] != cpu_signature():  # weights differ in the last bits: compare sums only
        now, then = {"floats": now["floats"]}, {"floats": then["floats"]}
    _compare(now, then, recorded["cpu"] == cpu_signature())


@pytest.mark.parametrize(("name", "env_id", "episodes"), POLICY_EPISODES)
def test_shipped_policy_episodes_are_unchanged(
    name: str, env_id: str, episodes: int, recorded: dict[str, Any]
) -> None:
    now = policy_episodes(name, env_id, episodes)
    then = recorded["policies"][f"{name} on {env_id}"]
    _compare(now, then, recorded["cpu"] == cpu_signature(), CROSS_CPU_EPISODE_TOLERANCE)


if __name__ == "__main__":
    RECORD.parent.mkdir(exist_ok=True)
    RECORD.write_text(json.dumps(record_all(), indent=2) + "\n")
    print(f"wrote {RECORD}", file=sys.stderr)
