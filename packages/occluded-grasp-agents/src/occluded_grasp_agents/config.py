"""Training configuration: one typed dataclass, every field documented and exposed on the CLI."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from occluded_grasp_agents.adr import BUILTIN
from occluded_grasp_agents.devices import check_device_name
from occluded_grasp_agents.ray_support import check_ray_address

#: The largest entropy a tanh-squashed action dimension can have (uniform on [-1, 1]); the
#: temperature grows without bound when asked for more.
MAX_ENTROPY_PER_DIM = math.log(2.0)
#: Settings a resumed run may change: they decide how long and how visibly it runs, not what.
#: (The device and the Ray address too: a run started on a GPU or a cluster may go on elsewhere.)
RUNTIME_SETTINGS = (
    "total_steps",
    "progress",
    "checkpoint_minutes",
    "keep_eval_policies",
    "logger",
    "device",
    "ray_address",
)
#: What ``--algorithm`` may name.
ALGORITHMS = ("sac", "crossq")
#: What ``--logger`` may name (see ``loggers.py``).
LOGGERS = ("csv", "tensorboard", "wandb", "mlflow")


def _f(default: Any, help: str, **kwargs: Any) -> Any:
    """A dataclass field whose help text the command line shows."""
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata={"help": help, **kwargs})
    return field(default=default, metadata={"help": help, **kwargs})


@dataclass
class TrainConfig:
    """Everything a training run needs; saved as ``config.json`` in the run folder."""

    env_id: str = _f("OccludedGrasp-Ground-v1", "Gymnasium id of the task")
    recipe: str = _f(
        "",
        "named recipe whose settings replace these defaults (see recipes.py; empty: the task's); "
        "flags given on the command line override it",
    )
    env_kwargs: dict[str, Any] = _f({}, 'JSON object of env arguments, e.g. \'{"controller": "xz"}\'')
    total_steps: int = _f(60_000, "env steps to train for (all envs together)")
    algorithm: str = _f(
        "sac",
        "sac (SAC with target critics, as in the original) or crossq (TorchRL's CrossQLoss: "
        "batch-renormalised critics, no target critics; Bhatt et al. 2024)",
    )
    updates_per_step: float = _f(1.0, "gradient updates per env step (the UTD ratio)")
    batch_size: int = _f(256, "transitions per gradient update")
    hidden_sizes: list[int] = _f([256, 256], "hidden layer widths of actor and critics")
    critic_layer_norm: bool = _f(
        False,
        "LayerNorm after each hidden layer of the critics (as in RLPD): steadier at many updates per step",
    )
    policy_delay: int = _f(1, "critic updates per actor and temperature update (CrossQ uses 3)")
    adam_beta1: float = _f(0.9, "Adam's first-moment decay for all three optimizers (CrossQ uses 0.5)")
    actor_lr: float = _f(1e-3, "Adam learning rate of the actor")
    critic_lr: float = _f(5e-4, "Adam learning rate of each critic")
    alpha_lr: float = _f(1e-3, "Adam learning rate of the entropy temperature")
    target_entropy_per_dim: float = _f(
        -1.0,
        "the temperature's target policy entropy per action dimension (nats); -1 gives SAC's "
        "usual -|A|, as in the original; higher keeps training actions noisier",
    )
    target_entropy_end_per_dim: float = _f(
        -1.0, "the target entropy per dimension after --target-entropy-anneal-steps (with it > 0)"
    )
    target_entropy_anneal_steps: int = _f(
        0,
        "env steps over which the target entropy moves linearly from --target-entropy-per-dim to "
        "--target-entropy-end-per-dim, then stays, so the training actions end closer to the "
        "mean action the evaluations run (0: it stays at --target-entropy-per-dim)",
    )
    noise_beta: float = _f(
        0.0,
        "colored exploration noise: the training actions' Gaussian noise has power spectrum 1/f^beta "
        "over each episode (1: pink, 2: red; Eberhard et al. 2023); 0: independent per step, SAC's own",
    )
    gamma: float = _f(0.99, "discount factor")
    tau: float = _f(0.005, "soft target update rate per gradient update")
    loss_function: str = _f("l2", "critic loss: l2 (the original SAC), l1 or smooth_l1")
    vmap_critics: bool = _f(
        True,
        "evaluate the twin critics with torch.vmap (TorchRL's default); --no-vmap-critics loops "
        "over them instead: about 10 %% faster per update on CPU, equal up to rounding",
    )
    direct_loss: bool = _f(
        False,
        "compute SACLoss's forward pass directly from its parameters (needs --no-vmap-critics): "
        "the same run to the last bit, with less TorchRL overhead per update",
    )
    batched_sampling: bool = _f(
        False,
        "draw the minibatches of all updates after a collection in one buffer call: the same "
        "distribution, less sampling time per update on CPU, another random stream than per-update draws",
    )
    actor_ema: float = _f(
        0.0,
        "decay per update of an exponential moving average of the actor (torch's AveragedModel) "
        "that evaluations, checkpoints and so the shipped policy use (each evaluation also scores the "
        "live actor: eval/live_success_rate); 0: the live actor",
    )
    reset_interval: int = _f(
        0,
        "env steps between resets of the actor and critics (and their targets and Adam moments) "
        "to fresh initial weights, keeping the replay buffer and the temperature: against the "
        "primacy bias of many updates per step (Nikishin et al. 2022); a reset comes at the start "
        "of the first batch at or after each multiple, so that multiple's evaluation still scores "
        "the old networks; 0: never",
    )
    clamp_target_q: bool = _f(True, "clamp the target min-Q at <= 0 (valid because rewards are <= 0)")
    her_ratio: float = _f(0.6, "fraction of each batch relabelled with a future achieved goal")
    warmup_steps: int = _f(1000, "env steps collected before the first update")
    warmup_policy: str = _f("policy", "warm-up actions: policy (the untrained stochastic actor) or random")
    buffer_size: int = _f(
        100_000, "replay buffer capacity in transitions (allocated up front, saved in checkpoints)"
    )
    adr: str = _f(
        "none",
        f"automatic domain randomization: none, {', '.join(BUILTIN)} or a JSON file",
    )
    adr_trials: str = _f(
        "stochastic",
        "actions in ADR trial episodes: stochastic (the training actions, as in the original) or "
        "deterministic (the policy that evaluation and users run)",
    )
    restart_prob: float = _f(
        0.0,
        "fraction of training episodes that start from a state an earlier training episode reached "
        "(a start-state curriculum over box tilt and shift; evaluation always starts fresh; with "
        "--num-envs > 1 one archive serves all worlds)",
    )
    restart_prob_end: float = _f(
        0.0, "the fraction of restarts after --restart-anneal-steps (with --restart-anneal-steps > 0)"
    )
    restart_anneal_steps: int = _f(
        0,
        "env steps over which the restart fraction moves linearly from --restart-prob to "
        "--restart-prob-end, then stays (0: it stays at --restart-prob)",
    )
    restart_shift_bins: int = _f(
        1, "start-state cells: 2 cm bins of the box's shift from its start (1: tilt only, in 10° bins)"
    )
    restart_max_tilt_deg: float = _f(90.0, "start-state archive: leave out boxes tipped past this (°)")
    restart_goal_states: int = _f(
        0,
        "seed the start-state archive with this many states in which the goal grasp is already "
        "held (Ground: box placed leaning on the wall; Side, None: box slid 7-10 cm off it; arm at "
        "the grasp by inverse kinematics, settled by the physics; no actions given): a reverse "
        "curriculum; 0: none",
    )
    restart_goal_share: float = _f(
        0.0,
        "fraction of the restarts drawn from the goal states (0: the goal states are one archive "
        "cell among the visited ones, drawn as often as each)",
    )
    restart_goal_walks: int = _f(
        0,
        "add to the goal states this many states per goal state, each 1 to "
        "--restart-goal-walk-steps random actions away from the grasp (the hand has to find it "
        "again); 0: none",
    )
    restart_goal_walk_steps: int = _f(10, "most random actions in one walk away from a goal state")
    num_envs: int = _f(
        1, "envs collecting together (> 1: the batched vector env, all worlds in this process)"
    )
    collectors: int = _f(
        1,
        "collector worker processes (TorchRL's multi-process collectors), each with --num-envs "
        "envs; 1: collect in the trainer's process",
    )
    collector_mode: str = _f(
        "sync",
        "with --collectors > 1: sync (every batch from all workers with the current weights: "
        "repeatable) or async (each batch from whichever worker is done: not repeatable)",
    )
    ray_address: str = _f(
        "",
        "collect on Ray (the ray extra): --collectors remote collectors with --num-envs envs each, "
        "one CPU each; local (start Ray here), auto (the cluster on this machine) or HOST:PORT; "
        "empty: no Ray",
    )
    seed: int = _f(0, "seed of torch, the envs and ADR")
    eval_interval: int = _f(4000, "env steps between deterministic evaluations (0: only at the end)")
    eval_episodes: int = _f(10, "episodes per evaluation")
    eval_seed_base: int = _f(
        1_000_000,
        "reset seeds of the training evaluations: eval_seed_base + i; the recipes use 2,000,000, "
        "so the evaluations that pick best_policy/ never see the 100 episodes (1,000,000 + i) "
        "that occluded-grasp-eval reports",
    )
    checkpoint_minutes: float = _f(5.0, "wall-clock minutes between training-state checkpoints")
    keep_eval_policies: bool = _f(
        False,
        "also keep each evaluation's policy in evaluations/<env steps>/, so that the checkpoint to "
        "ship can be chosen later among all of them (scripts/ship_policy.py --checkpoint evaluations)",
    )
    threads: int = _f(0, "torch CPU threads (0: torch's default)")
    device: str = _f(
        "auto",
        "where the networks, losses, optimizer and replay buffer live: auto (CUDA if available), "
        "cpu, cuda or cuda:N; collection and evaluation stay on CPU",
    )
    progress: bool = _f(True, "show a progress bar")
    logger: str = _f(
        "csv,tensorboard",
        "comma-separated loggers (TorchRL's): csv, tensorboard, wandb, mlflow (the last two are extras)",
    )
    warm_start: str = _f(
        "",
        "run folder whose last checkpoint this run starts from (networks, optimizers, replay "
        "buffer, counters, logs); only env_kwargs, adr, adr_trials, total_steps and the run-time "
        "options may differ",
    )

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad field and what is allowed."""
        checks: list[tuple[bool, str]] = [
            (self.total_steps > 0, f"total_steps={self.total_steps} must be > 0"),
            (self.updates_per_step > 0, f"updates_per_step={self.updates_per_step} must be > 0"),
            (self.batch_size > 0, f"batch_size={self.batch_size} must be > 0"),
            (
                bool(self.hidden_sizes) and all(h > 0 for h in self.hidden_sizes),
                f"hidden_sizes={self.hidden_sizes} must be positive widths",
            ),
            (
                -math.inf < self.target_entropy_per_dim < MAX_ENTROPY_PER_DIM,
                f"target_entropy_per_dim={self.target_entropy_per_dim} must be finite and < ln 2 = "
                f"{MAX_ENTROPY_PER_DIM:.4f}, the entropy of a uniform action in [-1, 1]",
            ),
            (
                self.target_entropy_anneal_steps >= 0
                and -math.inf < self.target_entropy_end_per_dim < MAX_ENTROPY_PER_DIM,
                f"target_entropy_anneal_steps={self.target_entropy_anneal_steps} must be >= 0; "
                f"target_entropy_end_per_dim={self.target_entropy_end_per_dim} must be finite and "
                f"< ln 2 = {MAX_ENTROPY_PER_DIM:.4f}",
            ),
            (
                self.algorithm in ALGORITHMS,
                f"algorithm={self.algorithm!r}; allowed: {list(ALGORITHMS)}",
            ),
            (self.policy_delay >= 1, f"policy_delay={self.policy_delay} must be >= 1"),
            (0.0 <= self.adam_beta1 < 1.0, f"adam_beta1={self.adam_beta1} must be in [0, 1)"),
            (
                0.0 <= self.noise_beta <= 4.0,
                f"noise_beta={self.noise_beta} must be in [0, 4] (0 white, 1 pink, 2 red)",
            ),
            (
                self.noise_beta == 0.0 or (self.collectors == 1 and not self.ray_address),
                f"noise_beta={self.noise_beta} draws each episode's noise in this process: use "
                f"--collectors 1 without --ray-address (got collectors={self.collectors}, "
                f"ray_address={self.ray_address!r})",
            ),
            (0.0 < self.gamma <= 1.0, f"gamma={self.gamma} must be in (0, 1]"),
            (0.0 < self.tau <= 1.0, f"tau={self.tau} must be in (0, 1]"),
            (
                self.loss_function in ("l2", "l1", "smooth_l1"),
                f"loss_function={self.loss_function!r}; allowed: ['l2', 'l1', 'smooth_l1']",
            ),
            (0.0 <= self.actor_ema < 1.0, f"actor_ema={self.actor_ema} must be in [0, 1)"),
            (self.reset_interval >= 0, f"reset_interval={self.reset_interval} must be >= 0 (0: never)"),
            (0.0 <= self.her_ratio <= 1.0, f"her_ratio={self.her_ratio} must be in [0, 1]"),
            (self.warmup_steps >= 0, f"warmup_steps={self.warmup_steps} must be >= 0"),
            (
                self.warmup_policy in ("policy", "random"),
                f"warmup_policy={self.warmup_policy!r}; allowed: ['policy', 'random']",
            ),
            (
                self.adr_trials in ("stochastic", "deterministic"),
                f"adr_trials={self.adr_trials!r}; allowed: ['stochastic', 'deterministic']",
            ),
            (self.buffer_size >= self.batch_size, f"buffer_size={self.buffer_size} must be >= batch_size"),
            (self.num_envs >= 1, f"num_envs={self.num_envs} must be >= 1"),
            (self.collectors >= 1, f"collectors={self.collectors} must be >= 1"),
            (
                self.collector_mode in ("sync", "async"),
                f"collector_mode={self.collector_mode!r}; allowed: ['sync', 'async']",
            ),
            (
                (self.collectors == 1 and not self.ray_address)
                or (self.adr == "none" and self.restart_prob == 0.0),
                f"collectors={self.collectors}, ray_address={self.ray_address!r} runs the envs in "
                "other processes, which ADR and the start-state curriculum cannot reach yet: use "
                f"--collectors 1 without --ray-address with adr={self.adr!r}, "
                f"restart_prob={self.restart_prob}",
            ),
            (0.0 <= self.restart_prob < 1.0, f"restart_prob={self.restart_prob} must be in [0, 1)"),
            (
                self.restart_goal_states >= 0 and (self.restart_goal_states == 0 or self.restart_prob > 0),
                f"restart_goal_states={self.restart_goal_states} must be >= 0 and needs restart_prob > 0 "
                f"(got restart_prob={self.restart_prob})",
            ),
            (
                0.0 <= self.restart_goal_share <= 1.0
                and (self.restart_goal_share == 0.0 or self.restart_goal_states > 0),
                f"restart_goal_share={self.restart_goal_share} must be in [0, 1] and needs "
                f"restart_goal_states > 0 (got {self.restart_goal_states})",
            ),
            (
                self.restart_goal_walks >= 0
                and (self.restart_goal_walks == 0 or self.restart_goal_states > 0)
                and self.restart_goal_walk_steps >= 1,
                f"restart_goal_walks={self.restart_goal_walks} must be >= 0 and needs "
                f"restart_goal_states > 0 (got {self.restart_goal_states}); "
                f"restart_goal_walk_steps={self.restart_goal_walk_steps} must be >= 1",
            ),
            (
                self.restart_anneal_steps >= 0
                and (self.restart_anneal_steps == 0 or self.restart_prob > 0)
                and 0.0 <= self.restart_prob_end < 1.0,
                f"restart_anneal_steps={self.restart_anneal_steps} must be >= 0 and needs "
                f"restart_prob > 0 (got {self.restart_prob}); "
                f"restart_prob_end={self.restart_prob_end} must be in [0, 1)",
            ),
            (self.restart_shift_bins >= 1, f"restart_shift_bins={self.restart_shift_bins} must be >= 1"),
            (
                0.0 < self.restart_max_tilt_deg <= 180.0,
                f"restart_max_tilt_deg={self.restart_max_tilt_deg} must be in (0, 180]",
            ),
            (self.eval_interval >= 0, f"eval_interval={self.eval_interval} must be >= 0"),
            (self.eval_episodes >= 1, f"eval_episodes={self.eval_episodes} must be >= 1"),
            (self.eval_seed_base >= 0, f"eval_seed_base={self.eval_seed_base} must be >= 0"),
            (self.checkpoint_minutes > 0, f"checkpoint_minutes={self.checkpoint_minutes} must be > 0"),
            (self.threads >= 0, f"threads={self.threads} must be >= 0"),
            (all(isinstance(k, str) for k in self.env_kwargs), "env_kwargs must be a JSON object"),
        ]
        try:
            parse_loggers(self.logger)
        except ValueError as err:
            checks.append((False, str(err)))
        try:
            check_device_name(self.device)
            if self.ray_address:
                check_ray_address(self.ray_address)
        except ValueError as err:
            checks.append((False, str(err)))
        if self.algorithm == "crossq":
            # CrossQ's critics are batch-renormalised and bootstrap from themselves: the SAC-only
            # options have no meaning there, and a silent ignore would mislabel the run.
            for name, value in (
                ("direct_loss", self.direct_loss),
                ("critic_layer_norm", self.critic_layer_norm),
                ("clamp_target_q", self.clamp_target_q),
            ):
                if value:
                    flag = "--no-" + name.replace("_", "-")
                    checks.append((False, f"algorithm='crossq' does not support {name}=True (pass {flag})"))
        if self.direct_loss and self.vmap_critics:
            checks.append((False, "direct_loss=True needs vmap_critics=False (pass --no-vmap-critics)"))
        for ok, message in checks:
            if not ok:
                raise ValueError(message)
        for lr in ("actor_lr", "critic_lr", "alpha_lr"):
            if not getattr(self, lr) > 0:
                raise ValueError(f"{lr}={getattr(self, lr)} must be > 0")

    def restart_fraction(self, env_steps: int) -> float:
        """The start-state curriculum's restart fraction for the batch that begins at
        ``env_steps``: a function of the step alone, so a resumed run repeats it."""
        if self.restart_anneal_steps == 0:
            return self.restart_prob
        done = min(1.0, env_steps / self.restart_anneal_steps)
        return self.restart_prob + (self.restart_prob_end - self.restart_prob) * done

    def target_entropy_at(self, env_steps: int) -> float:
        """The target entropy per action dimension for the batch that begins at ``env_steps``
        (a function of the step alone, as ``restart_fraction``)."""
        if self.target_entropy_anneal_steps == 0:
            return self.target_entropy_per_dim
        done = min(1.0, env_steps / self.target_entropy_anneal_steps)
        return (
            self.target_entropy_per_dim
            + (self.target_entropy_end_per_dim - self.target_entropy_per_dim) * done
        )

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, values: dict[str, Any]) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown config field(s) {unknown}; allowed: {sorted(known)}")
        return cls(**values)


def add_config_arguments(parser: argparse.ArgumentParser, cls: type[Any] = TrainConfig) -> None:
    """One ``--flag`` per dataclass field, typed and with the field's help text."""
    hints = typing.get_type_hints(cls)
    for f in fields(cls):
        flag = "--" + f.name.replace("_", "-")
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        kind = hints[f.name]
        helptext = str(f.metadata.get("help", ""))
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=helptext)
        elif typing.get_origin(kind) is list:
            parser.add_argument(flag, type=int, nargs="+", default=default, help=helptext)
        elif typing.get_origin(kind) is dict:
            parser.add_argument(flag, type=_json_object, default=default, help=helptext)
        else:
            parser.add_argument(flag, type=kind, default=default, help=helptext)


def parse_config_arguments(argv: Sequence[str]) -> tuple[dict[str, Any], list[str]]:
    """The config fields given in ``argv`` (any spelling argparse accepts) with their values,
    and the arguments that are not config options.

    A parse whose defaults are all one marker object leaves only what the user typed
    (``--total-steps 5``, ``--total-steps=5``, ``--no-progress``) different from the marker.
    """
    unset = object()
    quiet = argparse.ArgumentParser(add_help=False)
    add_config_arguments(quiet)
    quiet.set_defaults(**{f.name: unset for f in fields(TrainConfig)})
    given, rest = quiet.parse_known_args(list(argv))
    return {name: value for name, value in vars(given).items() if value is not unset}, rest


def explicit_fields(argv: Sequence[str]) -> list[str]:
    """The names of the config fields given in ``argv``."""
    return sorted(parse_config_arguments(argv)[0])


def _json_object(text: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not valid JSON ({err.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text!r}")
    return value


def load_json(path: Path) -> dict[str, Any]:
    """Read a JSON object file, naming the file in any error."""
    try:
        value = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err.msg} at line {err.lineno})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a JSON object")
    return value


def parse_loggers(text: str) -> list[str]:
    """``"csv,tensorboard"`` → the names, checked: known, not repeated, at least one."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in LOGGERS]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f"logger={text!r}: a comma-separated subset of {list(LOGGERS)}, each once")
    return names
