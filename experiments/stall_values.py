"""What the critic thinks of leaving a stall, against what leaving it really earns.

    python experiments/stall_values.py RUN/best_policy [--seed 3000000] [--step 30] [--dim 2]
        [--values -0.6 0 0.3 0.6 1] [--hold 2] [--json FILE]

Runs the policy's deterministic episode from ``--seed`` up to ``--step``, where a stalled
policy stands still (``experiments/policy_probe.py`` finds the still tail). From that state,
for each value v: the critic's min(Q1, Q2) of the mean action with action dimension ``--dim``
set to v (2: the grip site's world z), and the truth from replaying the same episode and
playing that action for ``--hold`` steps, then the policy to the end: the reward and grasp
distance right after, the final distance and success, and the return from ``--step`` on. A
critic that ranks the actions as the returns do lets the actor leave the stall; one that ranks
them otherwise holds it there whatever the exploration.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.policy import LoadedPolicy, load_policy
from occluded_grasp_env.env import MAX_EPISODE_STEPS


def replay_to(env: gymnasium.Env[Any, Any], policy: LoadedPolicy, seed: int, step: int) -> tuple[Any, Any]:
    """The observation and info after ``step`` deterministic steps of the policy from ``seed``."""
    obs, info = env.reset(seed=seed)
    for _ in range(step):
        obs, _, _, _, info = env.step(policy.act(obs))
    return obs, info


def leave_stall(
    policy: LoadedPolicy, seed: int, step: int, dim: int, values: list[float], hold: int
) -> dict[str, Any]:
    env = gymnasium.make(policy.env_id, **policy.env_kwargs)
    obs, info = replay_to(env, policy, seed, step)
    mean_action = policy.act(obs)
    rows = []
    for value in [None, *values]:
        action = mean_action.copy()
        if value is not None:
            action[dim] = value
        critic_value = policy.q_value(obs, action)
        obs_k, _ = replay_to(env, policy, seed, step)
        rewards, after = [], {}
        for k in range(MAX_EPISODE_STEPS - step):
            played = policy.act(obs_k)
            if value is not None and k < hold:
                played[dim] = value
            obs_k, reward, _, _, info_k = env.step(played)
            rewards.append(float(reward))
            if k == hold - 1:
                after = {"reward": float(reward), "pos_diff_cm": float(info_k["pos_diff_cm"])}
        rows.append(
            {
                "value": value,  # None: the mean action itself
                "q": critic_value,
                "after_hold": after,
                "final_pos_diff_cm": float(info_k["pos_diff_cm"]),
                "success": bool(info_k["is_success"]),
                "return": float(np.sum(rewards)),
            }
        )
    env.close()
    return {
        "policy": str(policy.folder),
        "seed": seed,
        "step": step,
        "dim": dim,
        "hold": hold,
        "mean_action": mean_action.tolist(),
        "pos_diff_cm": float(info["pos_diff_cm"]),
        "rows": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("policies", nargs="+", type=Path, help="policy folders (policy/ or best_policy/)")
    parser.add_argument("--seed", type=int, default=3_000_000, help="episode seed (policy_probe's first)")
    parser.add_argument("--step", type=int, default=30, help="where to branch off (1 to 39)")
    parser.add_argument("--dim", type=int, default=2, help="the action dimension to set (0-5; 2: world z)")
    parser.add_argument("--values", type=float, nargs="+", default=[-0.6, 0.0, 0.3, 0.6, 1.0])
    parser.add_argument("--hold", type=int, default=2, help="steps the set action is played (>= 1)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    if not 1 <= args.step < MAX_EPISODE_STEPS:
        parser.error(f"--step {args.step}: must be in [1, {MAX_EPISODE_STEPS - 1}]")
    if not 1 <= args.hold <= MAX_EPISODE_STEPS - args.step:
        parser.error(f"--hold {args.hold}: must be in [1, {MAX_EPISODE_STEPS - args.step}] from --step")
    if not all(-1.0 <= v <= 1.0 for v in args.values):
        parser.error(f"--values {args.values}: actions lie in [-1, 1]")
    results = []
    for folder in args.policies:
        policy = load_policy(folder)
        if not 0 <= args.dim < policy.spec.action_dim:
            parser.error(f"--dim {args.dim}: this policy's actions have {policy.spec.action_dim} dimensions")
        result = leave_stall(policy, args.seed, args.step, args.dim, args.values, args.hold)
        results.append(result)
        print(f"{folder}: at step {args.step}, {result['pos_diff_cm']:.2f} cm from the grasp")
        print(f"| action[{args.dim}] | critic Q | after {args.hold} steps: reward, cm | final cm | return |")
        print("| --- | --- | --- | --- | --- |")
        for row in result["rows"]:
            mean_value = result["mean_action"][args.dim]
            label = f"mean ({mean_value:+.2f})" if row["value"] is None else f"{row['value']:+.1f}"
            after = row["after_hold"]
            print(
                f"| {label} | {row['q']:.2f} | {after['reward']:.2f}, {after['pos_diff_cm']:.2f} | "
                f"{row['final_pos_diff_cm']:.2f} | {row['return']:.2f} |"
            )
    if args.json:
        write_json(args.json, {"results": results})


if __name__ == "__main__":
    main()
