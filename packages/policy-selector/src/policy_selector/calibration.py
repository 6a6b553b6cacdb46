"""Critics calibrated for comparison: each policy's critics re-fitted on every scenario.

The Q-value selector compares ``Q_k(o, π_k(o))`` across policies, but each pretrained critic was
trained on its own task only and is optimistic on the others' (docs/results.md, "Policy
selection"). ``calibrate`` rolls every candidate out on every scenario and re-fits its critics
by fitted Q evaluation (``occluded_grasp_agents.fqe``); the result is saved per policy as
``<folder>/<name>/critic.safetensors`` with a ``calibration.json`` that names the actor it
evaluates (by SHA-256), so a calibration cannot be applied to another policy by mistake.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Final, cast

import numpy as np
import torch
from tensordict import TensorDictBase

from occluded_grasp_agents import LoadedPolicy
from occluded_grasp_agents.checkpoint import ACTOR_FILE, CRITIC_FILE
from occluded_grasp_agents.fqe import FQEConfig, collect_rollouts, discounted_returns, fit_critics
from occluded_grasp_agents.io import (
    load_tensors,
    read_json,
    save_tensors,
    sha256,
    write_folder_atomically,
    write_json,
)
from occluded_grasp_env import version_of
from policy_selector.scenarios import SINGLE_TYPE_SCENARIOS, scenario_env_id

#: Calibration rollouts use reset seeds from here on, apart from training and evaluation seeds.
CALIBRATION_SEED_BASE: Final = 3_000_000
#: The scenarios a calibration covers by default: every occlusion type the selector faces.
CALIBRATION_SCENARIOS: Final = SINGLE_TYPE_SCENARIOS
CALIBRATION_FILE: Final = "calibration.json"
#: The pretrained policies the shipped calibration belongs to, by the names the selectors expect.
PRETRAINED_SOURCES: Final[dict[str, str]] = {"ground": "ground", "side": "side"}
#: The package folder of the calibration shipped for ``PRETRAINED_SOURCES``.
SHIPPED_DIR: Final = "shipped_calibration"


@dataclass(frozen=True)
class ScenarioValues:
    """First-step values of one policy on one scenario: what the selector compares."""

    scenario: str
    episodes: int
    #: mean min(Q1, Q2) at the first step, before and after the re-fit.
    q_trained: float
    q_calibrated: float
    #: mean discounted return of the 40 steps actually taken (no bootstrap beyond them).
    return_40_steps: float
    final_reward: float


def calibrate(
    policies: Mapping[str, LoadedPolicy],
    *,
    scenarios: Sequence[str] = CALIBRATION_SCENARIOS,
    episodes: int = 100,
    seed_base: int = CALIBRATION_SEED_BASE,
    config: FQEConfig | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Re-fit every policy's critics on all ``scenarios``; load them and describe each fit.

    Returns, per policy name, what ``save_calibration`` writes: the re-fitted ``critic_state``
    and JSON fields describing the fit. The policies' critics are replaced in place. Every
    policy is fitted at one discount (``config.gamma``, else the γ they were all trained with),
    since the rule compares their values.
    """
    unknown = [s for s in scenarios if s not in SINGLE_TYPE_SCENARIOS]
    if unknown:
        raise ValueError(f"scenarios {unknown} unknown; allowed: {list(SINGLE_TYPE_SCENARIOS)}")
    if not scenarios:
        raise ValueError("calibrate needs at least one scenario")
    config = common_discount(policies, config or FQEConfig())
    records: dict[str, dict[str, Any]] = {}
    for name, policy in policies.items():
        rollouts = {
            scenario: collect_rollouts(
                policy, scenario_env_id(scenario, version_of(policy.env_id)), episodes, seed_base=seed_base
            )
            for scenario in scenarios
        }
        before = {s: first_step_q(policy, d) for s, d in rollouts.items()}
        transitions = cast(TensorDictBase, torch.cat(list(rollouts.values())))  # TensorDict's cat
        fit = fit_critics(policy, transitions, config)
        policy.load_critics(fit.critic_state, Path(f"<calibration of {name}>"))
        values = []
        for scenario, data in rollouts.items():
            first = data["step"] == 0
            last = data["next", "done"].reshape(-1)
            values.append(
                ScenarioValues(
                    scenario=scenario,
                    episodes=episodes,
                    q_trained=before[scenario],
                    q_calibrated=first_step_q(policy, data),
                    return_40_steps=float(discounted_returns(data, fit.gamma)[first].mean()),
                    final_reward=float(data["next", "reward"].reshape(-1)[last].mean()),
                )
            )
        records[name] = {
            "policy": name,
            "env_id": policy.env_id,
            "actor_sha256": policy.manifest["files"][ACTOR_FILE],
            "scenarios": list(scenarios),
            "episodes_per_scenario": episodes,
            "seed_base": seed_base,
            "fqe": {**config.to_json(), "gamma": fit.gamma},
            "loss_trace": fit.loss_trace,
            "first_step_values": [asdict(v) for v in values],
            "critic_state": fit.critic_state,
        }
        if log is not None:
            log(format_values(name, values))
    return records


def common_discount(policies: Mapping[str, LoadedPolicy], config: FQEConfig) -> FQEConfig:
    """``config`` with the one γ every policy's critics are fitted at: its own if set, else the
    policies' training γ, which must then agree (values at γ 0.95 and 0.99 are sums over ~20 and
    ~100 steps of reward: the Q-value rule would compare horizons, not policies)."""
    if config.gamma is not None:
        return config
    trained = training_discounts(policies)
    if len(set(trained.values())) > 1:
        raise ValueError(
            f"the policies were trained at different discounts {trained}: their values are not "
            "comparable at each one's own; give one (FQEConfig(gamma=...), "
            "`policy-selector calibrate --gamma G`)"
        )
    return replace(config, gamma=next(iter(trained.values()), None))


def training_discounts(policies: Mapping[str, LoadedPolicy]) -> dict[str, float]:
    """Each policy's training γ, from its manifest: the scale of its trained critic's values."""
    return {name: float(policy.manifest["train_config"]["gamma"]) for name, policy in policies.items()}


def first_step_q(policy: LoadedPolicy, transitions: TensorDictBase) -> float:
    """Mean ``q_value`` of the episodes' first observations and the actions taken there."""
    first = transitions[transitions["step"] == 0]
    values = [
        policy.q_value(
            {"observation": row["observation"].numpy(), "desired_goal": row["desired_goal"].numpy()},
            row["action"].numpy(),
        )
        for row in first.unbind(0)
    ]
    return float(np.mean(values))


def format_values(name: str, values: Sequence[ScenarioValues]) -> str:
    lines = [f"{name}: first-step Q (trained -> calibrated), 40-step discounted return, final reward"]
    for v in values:
        lines.append(
            f"  on {v.scenario:<6} {v.q_trained:9.1f} -> {v.q_calibrated:9.1f}   "
            f"{v.return_40_steps:9.1f}   {v.final_reward:7.2f}"
        )
    return "\n".join(lines)


def save_calibration(folder: Path, records: Mapping[str, Mapping[str, Any]]) -> None:
    """``folder/<name>/`` per policy: the critics and their description, each folder atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, record in records.items():
        meta = {k: v for k, v in record.items() if k != "critic_state"}

        def fill(tmp: Path, state: Any = record["critic_state"], meta: Any = meta) -> None:
            save_tensors(tmp / CRITIC_FILE, state)
            write_json(tmp / CALIBRATION_FILE, {**meta, "critic_sha256": sha256(tmp / CRITIC_FILE)})

        write_folder_atomically(folder / name, fill)


def apply_calibration(policies: Mapping[str, LoadedPolicy], folder: Path) -> None:
    """Load ``folder/<name>/``'s critics into each policy, after checking they belong to it and
    were all fitted at one discount."""
    discounts: dict[str, float] = {}
    for name, policy in policies.items():
        source = folder / name
        meta_path = source / CALIBRATION_FILE
        if not meta_path.is_file():
            found = sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
            raise FileNotFoundError(f"{meta_path}: no calibration for policy {name!r} (found: {found})")
        meta = read_json(meta_path)
        actor = policy.manifest["files"][ACTOR_FILE]
        if meta["actor_sha256"] != actor:
            raise ValueError(
                f"{source}: calibrated for the actor {meta['actor_sha256'][:12]}…, but policy {name!r} "
                f"has actor {actor[:12]}…; run `policy-selector calibrate` for these policies"
            )
        critic_path = source / CRITIC_FILE
        if sha256(critic_path) != meta["critic_sha256"]:
            raise ValueError(
                f"{critic_path}: SHA-256 differs from {CALIBRATION_FILE} (truncated or replaced)"
            )
        discounts[name] = float(meta["fqe"]["gamma"])
        if len(set(discounts.values())) > 1:
            raise ValueError(
                f"{folder}: critics fitted at different discounts {discounts}; their values are not "
                "comparable: run `policy-selector calibrate` for these policies with one --gamma"
            )
        policy.load_critics(load_tensors(critic_path), critic_path)


def shipped_calibration() -> Path:
    """The folder of the calibration shipped for the pretrained policies."""
    root = resources.files("policy_selector") / SHIPPED_DIR
    return Path(str(root))


#: What ``resolve_calibration`` accepts besides a folder.
CALIBRATION_CHOICES: Final = ("auto", "none")
#: The ``--calibration`` option's help, for every command line that takes it.
CALIBRATION_HELP: Final = (
    "critics for the Q-value rule: a `policy-selector calibrate` output folder; 'none' for the "
    "trained critics; 'auto' for the shipped calibration when both policies are the pretrained "
    "ones, else the trained critics"
)


def resolve_calibration(value: str, sources: Mapping[str, str | Path]) -> Path | None:
    """The calibration folder that ``value`` names for policies loaded from ``sources``.

    ``"none"``: the trained critics. ``"auto"``: the shipped calibration when the sources are
    exactly the pretrained ``ground`` and ``side`` policies (the only ones it fits), else the
    trained critics. Anything else must be a folder written by ``policy-selector calibrate``.
    """
    if value == "none":
        return None
    if value == "auto":
        pretrained = {name: str(source) for name, source in sources.items()} == PRETRAINED_SOURCES
        return shipped_calibration() if pretrained else None
    folder = Path(value)
    if not folder.is_dir():
        raise FileNotFoundError(
            f"--calibration {value}: not a folder (nor {' or '.join(map(repr, CALIBRATION_CHOICES))})"
        )
    return folder


def describe_calibration(folder: Path | None) -> str:
    """How the critics were chosen, for tables and JSON (no machine-specific path)."""
    if folder is None:
        return "as trained"
    return "shipped" if folder == shipped_calibration() else str(folder)
