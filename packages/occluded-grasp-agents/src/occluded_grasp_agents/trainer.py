"""The training loop: SAC + HER (+ ADR) on TorchRL, resumable bit for bit on CPU.

Sections: environments and collector · model and loss · buffer · the update · evaluation ·
checkpoints. Collection is episode-aligned: every collector batch holds exactly one 40-step
episode per env, starts with a reset seeded from the batch index, and goes into the buffer one
env at a time, so HER's "future" goals never cross into another env's or episode's data, and a
resumed run replays the same episodes.
"""

from __future__ import annotations

import contextlib
import json
import re
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, Final

import gymnasium
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import CrossQLoss, SoftUpdate, ValueEstimators, group_optimizers
from torchrl.weight_update import SharedMemWeightSyncScheme

from occluded_grasp_agents.adr import ADR, Rounds, load_adr_config
from occluded_grasp_agents.checkpoint import critic_state_dict, save_policy_checkpoint
from occluded_grasp_agents.config import RUNTIME_SETTINGS, TrainConfig, parse_loggers
from occluded_grasp_agents.devices import resolve_device
from occluded_grasp_agents.direct_loss import DirectSACLoss
from occluded_grasp_agents.envs import WorkerEnv, curriculum_of, make_training_env, set_ranges
from occluded_grasp_agents.evaluate import run_episodes, summarize
from occluded_grasp_agents.exploration import ColoredNoisePolicy
from occluded_grasp_agents.her import GEOMETRY_KEYS, make_replay_buffer, sample_minibatches
from occluded_grasp_agents.io import read_json, write_json
from occluded_grasp_agents.loggers import close_loggers, open_loggers
from occluded_grasp_agents.loss import ClampedTargetSACLoss
from occluded_grasp_agents.machine import describe_machine
from occluded_grasp_agents.models import NetworkSpec, make_actor, make_critic
from occluded_grasp_agents.ray_support import make_ray_collector
from occluded_grasp_agents.training_state import (
    LOG_DIR,
    STATE_DIR,
    Progress,
    TrainingState,
    copy_logs,
    truncate_csv_logs,
)
from occluded_grasp_env import MAX_EPISODE_STEPS, OccludedGraspEnv

warnings.filterwarnings("ignore", message=".*WeightUpdaterBase.*", category=DeprecationWarning)

POLICY_DIR = "policy"
#: The policy of the best evaluation so far (success rate, then mean final reward), like
#: Stable-Baselines3's ``EvalCallback`` best model: SAC's evaluations dip between good ones.
BEST_POLICY_DIR = "best_policy"
#: With ``keep_eval_policies``, every evaluation's policy, one folder per env step
#: (``evaluation_policy_dir``).
EVALUATIONS_DIR = "evaluations"
#: One entry per start or resume of the run: what it ran on, from which env step.
MACHINES_FILE = "machines.json"
#: Settings a resumed run may change; a warm start may also change the env arguments, the speed
#: options (threads, vmapped critics, the direct loss, batched sampling) and the ADR config (e.g. the
#: multi-grasp curriculum from a policy trained on the fixed grasp).
WARM_START_SETTINGS = (
    *RUNTIME_SETTINGS,
    "threads",
    "vmap_critics",
    "direct_loss",
    "batched_sampling",
    "warm_start",
    "env_kwargs",
    "adr",
    "adr_trials",
)
#: What the buffer keeps of each transition (the env's other info entries are only logged).
KEEP_KEYS = (
    "observation",
    "desired_goal",
    "achieved_goal",
    "action",
    ("next", "observation"),
    ("next", "desired_goal"),
    ("next", "achieved_goal"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
    ("next", "truncated"),
    ("next", "is_success"),
    *GEOMETRY_KEYS,
)


class Trainer:
    """Builds everything from a ``TrainConfig`` and runs (or resumes) the loop."""

    def __init__(self, config: TrainConfig, out: Path) -> None:
        config.validate()
        self.config = config
        self.out = Path(out)
        if config.threads:
            torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.device = resolve_device(config.device)

        # --- environments and collector ----------------------------------------------------
        probe = gymnasium.make(config.env_id, **config.env_kwargs)
        unwrapped = probe.unwrapped
        if not isinstance(unwrapped, OccludedGraspEnv):
            raise ValueError(f"env_id={config.env_id!r} is not an occluded-grasp env")
        self.weights = unwrapped.weights
        self.spec = NetworkSpec(
            observation_dim=int(probe.observation_space["observation"].shape[0]),  # type: ignore[index]
            goal_dim=int(probe.observation_space["desired_goal"].shape[0]),  # type: ignore[index]
            action_dim=int(probe.action_space.shape[0]),  # type: ignore[index]
            hidden_sizes=tuple(config.hidden_sizes),
            critic_layer_norm=config.critic_layer_norm,
            critic_batch_renorm=config.algorithm == "crossq",
        )
        base_ranges = unwrapped.randomization
        probe.close()
        self.adr = (
            None if config.adr == "none" else ADR(load_adr_config(config.adr), base_ranges, seed=config.seed)
        )
        restart = (
            {
                "restart_prob": config.restart_prob,
                "shift_bins": config.restart_shift_bins,
                "max_tilt_deg": config.restart_max_tilt_deg,
                "goal_states": config.restart_goal_states,
                "goal_share": config.restart_goal_share or None,
                "goal_walks": config.restart_goal_walks,
                "goal_walk_steps": config.restart_goal_walk_steps,
            }
            if config.restart_prob > 0
            else None
        )
        self.env = make_training_env(config.env_id, config.env_kwargs, config.num_envs, restart)
        self.curriculum = curriculum_of(self.env)

        # --- model and loss ----------------------------------------------------------------
        # The modules go to the device before the loss takes their parameters (it keeps those,
        # and the actor the collector reads is this one on CPU).
        self.actor = make_actor(self.spec).to(self.device)
        self.loss = make_loss(config, self.spec, self.actor, make_critic(self.spec).to(self.device))
        self.loss_forward: Callable[[TensorDictBase], Mapping[str, torch.Tensor]] = (
            DirectSACLoss(self.loss)
            if config.direct_loss and isinstance(self.loss, ClampedTargetSACLoss)
            else self.loss
        )
        #: SAC's soft update of the target critics; CrossQ has none.
        self.target_update = SoftUpdate(self.loss, tau=config.tau) if config.algorithm == "sac" else None
        #: The actor the envs run: on CPU with MuJoCo; a copy of the learner's actor, refreshed
        #: before every batch, when the learner is on another device.
        self.collection_actor = self.actor if self.device.type == "cpu" else make_actor(self.spec)
        #: What the collector runs: that actor, with colored sampling noise if asked for.
        self.collection_policy: ProbabilisticActor | ColoredNoisePolicy = (
            ColoredNoisePolicy(
                self.collection_actor,
                config.noise_beta,
                config.num_envs,
                self.spec.action_dim,
                MAX_EPISODE_STEPS,
            )
            if config.noise_beta > 0
            else self.collection_actor
        )
        #: What evaluations and checkpoints run: an average of the actor over recent updates
        #: (steadier than the live actor, whose deterministic policy can swing between updates).
        self.averaged_actor = (
            AveragedModel(
                self.actor,
                multi_avg_fn=get_ema_multi_avg_fn(config.actor_ema),  # type: ignore[no-untyped-call]
                use_buffers=True,
            )
            if config.actor_ema > 0
            else None
        )
        # One optimizer over three parameter groups, each with its own learning rate.
        betas = (config.adam_beta1, 0.999)
        self.optimizer = group_optimizers(
            torch.optim.Adam(
                self.loss.actor_network_params.values(True, True), lr=config.actor_lr, betas=betas
            ),
            torch.optim.Adam(
                self.loss.qvalue_network_params.values(True, True), lr=config.critic_lr, betas=betas
            ),
            torch.optim.Adam([self.loss.log_alpha], lr=config.alpha_lr, betas=betas),
        )

        # --- buffer -------------------------------------------------------------------------
        self.buffer = make_replay_buffer(
            config.buffer_size, config.batch_size, config.her_ratio, self.weights, device=self.device
        )
        self.state = TrainingState(
            config,
            self.loss,
            self.optimizer,
            self.buffer,
            self.adr,
            Progress(next_eval=config.eval_interval or config.total_steps),
            self.curriculum,
            self.averaged_actor,
        )
        self.rounds = Rounds(self.adr, self.progress) if self.adr is not None else None
        self.batch_frames = MAX_EPISODE_STEPS * config.num_envs * config.collectors
        self._async_seeded = False
        self.collector: Any = None  # Collector, MultiSyncCollector or MultiAsyncCollector
        self.loggers: list[Any] = []

    @property
    def progress(self) -> Progress:
        return self.state.progress

    # --- running ----------------------------------------------------------------------------

    def run(self, resume: bool = False) -> Progress:
        """Train until ``total_steps``; with ``resume``, continue from ``out/state`` first."""
        self.out.mkdir(parents=True, exist_ok=True)
        continued = resume or bool(self.config.warm_start)
        if resume:
            self.state.load(self.out / STATE_DIR, RUNTIME_SETTINGS)
        else:
            if self.config.warm_start:
                self._warm_start(Path(self.config.warm_start))
            write_json(self.out / "config.json", self.config.to_json())
        self._open_loggers(truncate_after=self.progress.env_steps if continued else None)
        self._record_machine(appending=resume)
        random_frames = max(0, self.config.warmup_steps - self.progress.env_steps)
        self.collector = self._make_collector(random_frames if self.config.warmup_policy == "random" else 0)
        iterator = iter(self.collector)
        bar = self._progress_bar()
        last_checkpoint = time.monotonic()
        started = time.monotonic() - self.progress.wall_seconds
        failed = False
        try:
            while self.progress.env_steps < self.config.total_steps:
                stats = self._collect_and_learn(iterator)
                self.progress.wall_seconds = time.monotonic() - started
                if self.progress.env_steps >= self.progress.next_eval:
                    self._evaluate()
                self._log(stats)
                if bar is not None:
                    bar.update(stats["frames"])
                    bar.set_postfix(self._postfix(stats), refresh=False)
                if time.monotonic() - last_checkpoint >= 60.0 * self.config.checkpoint_minutes:
                    self.save()
                    last_checkpoint = time.monotonic()
            if (
                self.progress.last_eval is None
                or self.progress.last_eval["env_steps"] != self.progress.env_steps
            ):
                self._evaluate()
                self._log({})
            self.save()
        except BaseException:
            failed = True
            raise
        finally:
            if bar is not None:
                bar.close()
            self._shut_down_collector(after_failure=failed)
            close_loggers(self.loggers)
        return self.progress

    def _shut_down_collector(self, after_failure: bool) -> None:
        """``collector.shutdown()``; after a failure (a dead worker, say), an error of the shutdown
        itself must not replace the one that names the failure: TorchRL's shutdown can refuse to
        close a worker that is still running ("Cannot close a process while it is still
        running"), so the workers left are then terminated here and the shutdown's error becomes a
        warning."""
        try:
            self.collector.shutdown()
        except Exception as err:
            if not after_failure:
                raise
            for proc in getattr(self.collector, "procs", []):
                if proc.is_alive():
                    proc.terminate()
                    proc.join(timeout=5)
            warnings.warn(f"the collector's shutdown after the error failed too: {err!r}", stacklevel=2)

    @property
    def collects_in_process(self) -> bool:
        """Collection runs in this process (no worker processes, no Ray)."""
        return self.config.collectors == 1 and not self.config.ray_address

    def _make_collector(self, random_frames: int) -> Any:
        """TorchRL's collector in this process, or ``collectors`` worker processes.

        Workers: ``MultiSyncCollector`` (each batch waits for every worker; the weights are pushed
        and the workers seeded before each batch, so a run repeats exactly) or
        ``MultiAsyncCollector`` (each batch is one worker's, collected with whatever weights it
        had then: faster where collection is slow, not repeatable). With ``ray_address``, the same
        two modes on TorchRL's ``RayCollector``: ``collectors`` remote collectors on the cluster.
        """
        cfg = self.config
        common: dict[str, Any] = {
            "total_frames": -1,
            "reset_at_each_iter": True,
            "init_random_frames": random_frames,
            "exploration_type": ExplorationType.RANDOM,
        }
        if self.collects_in_process:
            return Collector(
                self.env,
                self.collection_policy,
                frames_per_batch=self.batch_frames,
                auto_register_policy_transforms=False,  # the policy is memoryless: no InitTracker
                **common,
            )
        factories = [WorkerEnv(cfg.env_id, cfg.env_kwargs, cfg.num_envs)] * cfg.collectors
        # A synchronous batch holds every worker's episodes; an asynchronous one, one worker's.
        sync = cfg.collector_mode == "sync"
        frames = self.batch_frames if sync else MAX_EPISODE_STEPS * cfg.num_envs
        if cfg.ray_address:
            return make_ray_collector(
                factories,
                self.collection_actor,
                address=cfg.ray_address,
                frames_per_batch=frames,
                random_frames=random_frames,
                sync=sync,
            )
        # Workers keep their own copy of the weights, replaced only when pushed before a batch:
        # an asynchronous worker never reads weights halfway through an optimizer step.
        common["weight_sync_schemes"] = {"policy": SharedMemWeightSyncScheme(atomic=True)}
        if sync:
            return MultiSyncCollector(
                factories,
                self.collection_actor,
                frames_per_batch=frames,
                update_at_each_batch=True,
                cat_results="stack",
                **common,
            )
        return MultiAsyncCollector(
            factories,
            self.collection_actor,
            frames_per_batch=frames,
            update_at_each_batch=True,
            **common,
        )

    @contextlib.contextmanager
    def _naming_dead_workers(self) -> Iterator[None]:
        """Turn a worker's death into one error that names it (TorchRL reports it as a broken
        pipe, an EOF or its own error, depending on what the main process was doing)."""
        try:
            yield
        except Exception as err:
            if self.config.ray_address and _is_lost_ray_actor(err):
                raise RuntimeError(
                    f"a Ray collector actor died ({type(err).__name__}); the run stopped at "
                    f"{self.progress.env_steps} env steps. Continue from its last checkpoint with: "
                    f"occluded-grasp-train --resume {self.out}"
                ) from err
            procs = getattr(self.collector, "procs", [])
            # Any other error stays as it is, unless a worker has died: then TorchRL's own clean-up
            # may be what raised (a ValueError when it closes a worker that still runs).
            dead = _dead_workers(procs)
            if not isinstance(err, (EOFError, BrokenPipeError, ConnectionError, RuntimeError)) and not dead:
                raise
            # A killed worker's pipe closes while the kernel tears it down, a moment before the
            # process can be reaped as dead: a reset or EOF may come first, so give it that moment.
            deadline = time.monotonic() + WORKER_REAP_SECONDS
            while not dead and isinstance(err, (EOFError, ConnectionError)) and time.monotonic() < deadline:
                time.sleep(0.05)
                dead = _dead_workers(procs)
            # TorchRL closes every worker once it finds a dead one, and names it in its error.
            dead += re.findall(r"worker \d+ \(exit code -?\d+\)", str(err))
            if not dead:
                raise
            names = ", ".join(dead)
            raise RuntimeError(
                f"collector {names} died; the run stopped at {self.progress.env_steps} env steps. "
                f"Continue from its last checkpoint with: occluded-grasp-train --resume {self.out}"
            ) from err

    def _record_machine(self, appending: bool) -> None:
        """Add this machine to ``machines.json``: a resumed run may continue on another CPU."""
        path = self.out / MACHINES_FILE
        machines = read_json(path) if appending and path.is_file() else []
        machines.append(
            {"env_steps": self.progress.env_steps, "device": str(self.device), **describe_machine()}
        )
        write_json(path, machines)

    def _collect_and_learn(self, iterator: Any) -> dict[str, float]:
        p, cfg = self.progress, self.config
        if cfg.reset_interval and p.env_steps // cfg.reset_interval > p.resets:
            self._reset_networks(p.env_steps // cfg.reset_interval)
        trial = self.rounds.current() if self.rounds is not None else None
        set_ranges(self.env, self.adr.ranges(trial) if self.adr is not None else {})
        deterministic = trial is not None and cfg.adr_trials == "deterministic"
        if self.curriculum is not None:
            self.curriculum.enabled = trial is None  # ADR trials measure the task from its start
            self.curriculum.states.restart_prob = cfg.restart_fraction(p.env_steps)
        if cfg.target_entropy_anneal_steps:
            # The loss's own target (a buffer, saved with it), moved in place.
            self.loss.target_entropy.fill_(cfg.target_entropy_at(p.env_steps) * self.spec.action_dim)
        self.collector.exploration_type = (
            ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
        )
        # Seeds per batch (not a running RNG) make every episode reproducible after a resume.
        # Asynchronous workers are collecting already: they are seeded once and keep their streams.
        start = time.perf_counter()
        self._refresh_collection_actor()
        # One-sample policy inference only loses to thread wake-ups; threads help the updates.
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            with self._naming_dead_workers():
                # A worker that died during the updates: stop now. Pushing the weights first
                # would wait TorchRL's 60 s for the dead worker's acknowledgement.
                dead = _dead_workers(getattr(self.collector, "procs", []))
                if dead:
                    raise RuntimeError(", ".join(dead))
                if self.collects_in_process or cfg.collector_mode == "sync" or not self._async_seeded:
                    seed = cfg.seed * 1_000_003 + p.batches * cfg.num_envs * cfg.collectors
                    self.collector.set_seed(seed)
                    self._async_seeded = True
                    if isinstance(self.collection_policy, ColoredNoisePolicy):
                        self.collection_policy.new_episodes(seed)
                batch = next(iterator)
        finally:
            torch.set_num_threads(threads)
        collect_s = time.perf_counter() - start
        episodes = batch.reshape(-1, MAX_EPISODE_STEPS)  # one row per episode (env, worker)
        for episode in episodes:
            self.buffer.extend(episode.select(*KEEP_KEYS))
        final_success = episodes[:, -1]["next", "is_success"].float().reshape(-1)
        p.env_steps += int(batch.numel())
        p.batches += 1
        trial_score = self.rounds.count(trial, final_success.tolist()) if self.rounds is not None else None

        losses: list[dict[str, float]] = []
        start = time.perf_counter()
        if p.env_steps >= cfg.warmup_steps:
            p.update_debt += batch.numel() * cfg.updates_per_step
            count = int(p.update_debt)
            p.update_debt -= count
            if cfg.batched_sampling and count:
                minibatches = sample_minibatches(self.buffer, cfg.batch_size, count)
                losses.extend(self.update(minibatch) for minibatch in minibatches.unbind(0))
            else:
                for _ in range(count):
                    losses.append(self.update(self.buffer.sample()))
        update_s = time.perf_counter() - start
        out = {
            "frames": float(batch.numel()),
            "collect_seconds": collect_s,
            "update_seconds": update_s,
            "updates": float(len(losses)),
            "train_success": float(final_success.mean()),
            "train_final_reward": float(episodes[:, -1]["next", "reward"].mean()),
        }
        if self.curriculum is not None:
            # The episodes' own flags: the wrapper's describes the episode the collector began next.
            out["train_episode_restarted"] = float(episodes[:, -1]["next", "restarted"].float().mean())
            out["train_archive_cells"] = float(len(self.curriculum.archive))
            out["train_restart_prob"] = self.curriculum.states.restart_prob
        if cfg.target_entropy_anneal_steps:
            out["train_target_entropy"] = float(self.loss.target_entropy)
        if trial is not None and trial_score is not None and self.adr is not None:
            out[f"trial_{self.adr.boundaries[trial.boundary].name}"] = trial_score
        for key in ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy"):
            # With a policy delay the actor's terms come from its own updates only.
            values = [loss[key] for loss in losses if key in loss]
            if values:
                out[key] = float(np.mean(values))
        return out

    def _reset_networks(self, resets: int) -> None:
        """Actor, critics and target critics back to fresh initial weights, their Adam moments
        dropped; the buffer, the temperature and the counters stay (``reset_interval``).

        The fresh weights come from their own seed (the run's seed and the reset's number), drawn
        outside the run's random stream, so a resumed run repeats the reset exactly. They are
        copied into the live parameters in place: the optimizer, the target update and the
        collector keep the tensors they hold.
        """
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.config.seed * 1_000_003 + resets)
            fresh = make_loss(
                self.config,
                self.spec,
                make_actor(self.spec).to(self.device),
                make_critic(self.spec).to(self.device),
            )
        networks = ("actor_network_params.", "qvalue_network_params.", "target_qvalue_network_params.")
        weights = {k: v for k, v in fresh.state_dict().items() if k.startswith(networks)}
        self.loss.load_state_dict(weights, strict=False)
        alpha = self.loss.log_alpha
        for group in self.optimizer.param_groups:
            for param in group["params"]:
                if param is not alpha:
                    self.optimizer.state.pop(param, None)
        if self.averaged_actor is not None:  # the average starts again from the fresh actor
            self.averaged_actor.module.load_state_dict(self.actor.state_dict())
            self.averaged_actor.n_averaged.zero_()
        self.progress.resets = resets

    def _refresh_collection_actor(self) -> None:
        """Copy the learner's actor weights into the CPU actor that collects (if it is another)."""
        if self.collection_actor is not self.actor:
            with torch.no_grad():
                for mine, theirs in zip(
                    self.collection_actor.parameters(), self.actor.parameters(), strict=True
                ):
                    mine.copy_(theirs)

    # --- the update ---------------------------------------------------------------------------

    def update(self, sample: TensorDictBase) -> dict[str, float]:
        """One gradient step of the critics (and, on its turn, of actor and temperature), then
        SAC's soft target update.

        SAC's losses come from one forward pass of ``SACLoss``, CrossQ's from ``CrossQLoss``'s
        separate terms; their graphs do not share
        trainable parameters (the actor loss uses detached critic parameters, the critic target
        is computed without gradients), so one backward pass gives each its own gradient.
        """
        sample = sample.to(self.device)
        keys = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")
        actor_turn = self.progress.updates % self.config.policy_delay == 0
        if self.config.algorithm == "crossq":
            losses = self._crossq_losses(sample, actor_turn)
        else:
            td = self.loss_forward(sample)
            losses = {key: td[key] for key in keys}
            if not actor_turn:  # the critics learn; actor and temperature wait their turn
                losses = {"loss_qvalue": losses["loss_qvalue"]}
        total = sum(losses[key] for key in ("loss_actor", "loss_qvalue", "loss_alpha") if key in losses)
        self.optimizer.zero_grad(set_to_none=True)
        torch.autograd.backward(total)  # type: ignore[arg-type]
        self.optimizer.step()  # parameters without a gradient (actor, temperature) stay as they are
        if self.target_update is not None:
            self.target_update.step()
        if self.averaged_actor is not None and actor_turn:
            self.averaged_actor.update_parameters(self.actor)
        self.progress.updates += 1
        return {key: float(value.detach()) for key, value in losses.items()}

    def _crossq_losses(self, sample: TensorDictBase, actor_turn: bool) -> dict[str, torch.Tensor]:
        """CrossQLoss's terms, the actor's and the temperature's only on the actor's turn (its
        critic pass is then skipped too, which is the point of the delay on a CPU)."""
        loss = self.loss
        assert isinstance(loss, CrossQLoss)
        loss_qvalue, _ = loss.qvalue_loss(sample)
        losses = {"loss_qvalue": loss_qvalue}
        if actor_turn:
            loss_actor, metadata = loss.actor_loss(sample)
            log_prob = metadata["log_prob"]
            losses.update(
                loss_actor=loss_actor,
                loss_alpha=loss.alpha_loss(log_prob),
                alpha=loss.log_alpha.detach().exp(),
                entropy=-log_prob.mean(),
            )
        return losses

    # --- evaluation ---------------------------------------------------------------------------

    @property
    def policy_actor(self) -> torch.nn.Module:
        """The actor that evaluations and checkpoints use (the averaged one with ``actor_ema``)."""
        return self.averaged_actor.module if self.averaged_actor is not None else self.actor

    def act(self, observation: Mapping[str, np.ndarray], actor: torch.nn.Module | None = None) -> np.ndarray:
        """The evaluated actor (or ``actor``), deterministic, on one Gymnasium observation."""
        td = TensorDict(
            {k: torch.as_tensor(observation[k], dtype=torch.float32) for k in ("observation", "desired_goal")}
        ).to(self.device)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            chosen = self.policy_actor if actor is None else actor
            action: np.ndarray = chosen(td)["action"].cpu().numpy().astype(np.float64)
        return action

    def _evaluate(self) -> None:
        p, cfg = self.progress, self.config
        ranges = self.adr.ranges() if self.adr is not None else {}
        start = time.perf_counter()
        results = run_episodes(
            self.act,
            cfg.env_id,
            cfg.env_kwargs,
            cfg.eval_episodes,
            seed_base=cfg.eval_seed_base,
            ranges=ranges,
        )
        summary = summarize(results)
        p.last_eval = {
            "env_steps": p.env_steps,
            "wall_seconds": round(p.wall_seconds, 1),
            "success_rate": summary.success_rate,
            "success_ci95": list(summary.success_ci95),
            "mean_final_reward": summary.mean_final_reward,
            "episodes": summary.episodes,
            "eval_seconds": round(time.perf_counter() - start, 2),
        }
        if self.averaged_actor is not None:
            # The live actor on the same episodes, so that a run shows what the average changed.
            live = summarize(
                run_episodes(
                    lambda obs: self.act(obs, self.actor),
                    cfg.env_id,
                    cfg.env_kwargs,
                    cfg.eval_episodes,
                    seed_base=cfg.eval_seed_base,
                    ranges=ranges,
                )
            )
            p.last_eval["live_success_rate"] = live.success_rate
            p.last_eval["live_mean_final_reward"] = live.mean_final_reward
        p.history.append(dict(p.last_eval))
        if cfg.keep_eval_policies:
            self._save_policy(evaluation_policy_dir(self.out, p.env_steps), p.last_eval)
        if is_better(p.last_eval, p.best_eval):
            p.best_eval = dict(p.last_eval)
            self._save_policy(self.out / BEST_POLICY_DIR, p.best_eval)
        while p.next_eval <= p.env_steps:
            p.next_eval += cfg.eval_interval or cfg.total_steps

    # --- logging ------------------------------------------------------------------------------

    def _open_loggers(self, truncate_after: int | None) -> None:
        log_dir = self.out / LOG_DIR
        if truncate_after is not None:
            truncate_csv_logs(log_dir / "csv", truncate_after)
        self.loggers = open_loggers(
            parse_loggers(self.config.logger), log_dir, self.out.resolve().name, self.config.to_json()
        )

    def _log(self, stats: Mapping[str, float]) -> None:
        p = self.progress
        values = {f"train/{k}": v for k, v in stats.items() if k != "frames"}
        values["time/wall_seconds"] = p.wall_seconds
        values["time/env_steps_per_s"] = p.env_steps / max(p.wall_seconds, 1e-9)
        values["time/updates"] = float(p.updates)
        if p.last_eval is not None and p.last_eval["env_steps"] == p.env_steps:
            values["eval/success_rate"] = p.last_eval["success_rate"]
            values["eval/mean_final_reward"] = p.last_eval["mean_final_reward"]
            if "live_success_rate" in p.last_eval:
                values["eval/live_success_rate"] = p.last_eval["live_success_rate"]
        if self.adr is not None:
            values.update({f"adr/{k}": v for k, v in self.adr.values().items()})
            values["adr/expansions"] = float(self.adr.expansions)
            values["adr/shrinks"] = float(self.adr.shrinks)
        for logger in self.loggers:
            for name, value in values.items():
                logger.log_scalar(name, float(value), step=p.env_steps)

    def _progress_bar(self) -> Any:
        if not self.config.progress:
            return None
        from tqdm import tqdm

        return tqdm(
            total=self.config.total_steps, initial=self.progress.env_steps, unit="step", dynamic_ncols=True
        )

    def _postfix(self, stats: Mapping[str, float]) -> dict[str, str]:
        p = self.progress
        post = {
            "steps/s": f"{p.env_steps / max(p.wall_seconds, 1e-9):.0f}",
            "upd/s": f"{p.updates / max(p.wall_seconds, 1e-9):.0f}",
        }
        if p.last_eval is not None:
            post["eval"] = f"{p.last_eval['success_rate']:.0%}@{p.last_eval['env_steps']}"
        return post

    # --- checkpoints ----------------------------------------------------------------------------

    def critic_params(self) -> dict[str, torch.Tensor]:
        """Both critics' parameters as ``q0.*`` / ``q1.*`` state-dict entries."""
        return critic_state_dict(self.loss.qvalue_network_params)

    def save(self) -> None:
        """Policy checkpoint and full training state, each written atomically."""
        self._save_policy(self.out / POLICY_DIR, self.progress.last_eval)
        self.state.save(self.out / STATE_DIR)

    def _save_policy(self, folder: Path, evaluation: dict[str, Any] | None) -> None:
        """A loadable policy checkpoint of the current networks, and the evaluation history."""
        p, cfg = self.progress, self.config
        save_policy_checkpoint(
            folder,
            actor=self.policy_actor,
            critic_params=self.critic_params(),
            spec=self.spec,
            env_id=cfg.env_id,
            env_kwargs=cfg.env_kwargs,
            env_steps=p.env_steps,
            last_eval=evaluation,
            extra={"train_config": cfg.to_json(), **self._adr_record()},
        )
        write_json(self.out / "history.json", p.history)

    def _adr_record(self) -> dict[str, Any]:
        """With ADR, the ranges its training episodes were drawn from when the checkpoint was
        written (``adr_ranges``), so that a grid evaluation knows what the policy was trained on."""
        if self.adr is None:
            return {}
        return {"adr_ranges": {name: list(bounds) for name, bounds in sorted(self.adr.ranges().items())}}

    def _warm_start(self, source: Path) -> None:
        """Continue another run's training under new env arguments, in this run's folder.

        Everything a resume restores is taken over (so the first steps after the switch are
        the ones that run would have taken), plus its logs up to that checkpoint, so the curves
        run on. Its best evaluation is not: ``best_policy/`` is this run's own.
        """
        if source.resolve() == self.out.resolve():
            raise ValueError(f"--warm-start {source} is this run's own folder; use --resume")
        self.state.load(source / STATE_DIR, WARM_START_SETTINGS, flag="--warm-start")
        self.progress.best_eval = None
        copy_logs(source, self.out)


def make_loss(
    config: TrainConfig, spec: NetworkSpec, actor: ProbabilisticActor, critic: torch.nn.Module
) -> ClampedTargetSACLoss | CrossQLoss:
    """SAC's loss (twin critics and their targets made from ``critic``) or CrossQ's, with its TD(0)
    value estimator; the actor's parameters stay the module's own, so the collector's actor is
    the one that learns."""
    common: dict[str, Any] = {
        "actor_network": actor,
        "qvalue_network": critic,
        "num_qvalue_nets": 2,
        "loss_function": config.loss_function,
        "alpha_init": 1.0,
        # −|A| by default, as in the original (TorchRL's "auto" gives the same −6.0)
        "target_entropy": config.target_entropy_per_dim * spec.action_dim,
        "deactivate_vmap": not config.vmap_critics,
    }
    loss: ClampedTargetSACLoss | CrossQLoss
    if config.algorithm == "crossq":
        loss = CrossQLoss(**common)
    else:
        loss = ClampedTargetSACLoss(**common, delay_qvalue=True, clamp_target_q=config.clamp_target_q)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=config.gamma)
    return loss


def _is_lost_ray_actor(err: BaseException) -> bool:
    """Ray's error for an actor (here: a remote collector) whose process or node is gone."""
    import ray

    return isinstance(err, (ray.exceptions.RayActorError, ray.exceptions.ActorUnavailableError))


#: How long a broken connection to a collector worker waits for the worker to show as dead.
WORKER_REAP_SECONDS: Final = 5.0


def _dead_workers(procs: list[Any]) -> list[str]:
    """``worker i (pid, exit code)`` for each collector process that is no longer alive; only
    those that failed where some did (TorchRL ends the others cleanly once it finds one dead)."""
    dead: list[tuple[int, int, int]] = []
    for i, proc in enumerate(procs):
        try:
            if not proc.is_alive():
                dead.append((i, proc.pid, proc.exitcode))
        except ValueError:  # a process object TorchRL has closed already
            continue
    dead = [d for d in dead if d[2] != 0] or dead
    return [f"worker {i} (pid {pid}, exit code {code})" for i, pid, code in dead]


def evaluation_policy_dir(out: Path, env_steps: int) -> Path:
    """Where ``keep_eval_policies`` keeps the policy evaluated at ``env_steps`` (zero-padded, so
    the folders sort by step)."""
    return out / EVALUATIONS_DIR / f"{env_steps:09d}"


def is_better(evaluation: Mapping[str, Any], best: Mapping[str, Any] | None) -> bool:
    """Higher success rate wins; equal rates go to the higher mean final reward."""
    if best is None:
        return True
    new = (evaluation["success_rate"], evaluation["mean_final_reward"])
    return new > (best["success_rate"], best["mean_final_reward"])


def describe(progress: Progress) -> str:
    """One line for the end of a run."""
    eval_ = progress.last_eval or {}
    return json.dumps(
        {
            "env_steps": progress.env_steps,
            "updates": progress.updates,
            "wall_minutes": round(progress.wall_seconds / 60, 2),
            "eval_success": eval_.get("success_rate"),
            "eval_mean_final_reward": eval_.get("mean_final_reward"),
        }
    )
