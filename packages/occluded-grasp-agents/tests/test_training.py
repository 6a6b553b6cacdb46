"""A tiny end-to-end run: trains, checkpoints, resumes exactly, evaluates, loads the policy."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
import torch
from agent_helpers import logged, pushed_box_archive, tiny_config, train
from safetensors.torch import load_file

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.adr import load_adr_config
from occluded_grasp_agents.grid import policy_trained_ranges
from occluded_grasp_agents.trainer import EVALUATIONS_DIR, evaluation_policy_dir, is_better
from occluded_grasp_env.curriculum import GOAL_CELL, VectorRestartFromVisited


@pytest.fixture(scope="module")
def run_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    full, split = root / "full", root / "split"
    train(full, total_steps=240)
    train(split, total_steps=120)
    train(split, resume=True, total_steps=240)
    half, warm = root / "half", root / "warm"
    train(half, total_steps=120)  # the split run's state at 120 steps, kept to warm-start from
    train(warm, total_steps=240, warm_start=str(half))
    return {"full": full, "split": split, "warm": warm}


def test_run_folder_layout(run_dirs: dict[str, Path]) -> None:
    run = run_dirs["full"]
    for folder in ("policy", "best_policy"):
        assert {p.name for p in (run / folder).iterdir()} == {
            "actor.safetensors",
            "critic.safetensors",
            "manifest.json",
        }
    assert (run / "state" / "trainer.json").is_file()
    assert (run / "logs" / "csv" / "scalars" / "eval" / "success_rate.csv").is_file()
    assert list((run / "logs" / "tensorboard").glob("events.out.tfevents.*"))
    assert not list(run.glob(".*.tmp")), "no temporary folders left behind"


def test_best_policy_keeps_the_best_evaluation(run_dirs: dict[str, Path]) -> None:
    history = json.loads((run_dirs["full"] / "history.json").read_text())
    assert [row["env_steps"] for row in history] == [120, 240]
    best = max(history, key=lambda row: (row["success_rate"], row["mean_final_reward"]))
    manifest = load_policy(run_dirs["full"] / "best_policy").manifest
    assert manifest["last_eval"] == best
    assert manifest["env_steps"] == best["env_steps"]


def test_every_evaluation_policy_is_kept_on_request(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    assert not (run_dirs["full"] / EVALUATIONS_DIR).exists()  # off by default
    run = tmp_path / "kept"
    train(run, total_steps=240, keep_eval_policies=True)
    history = json.loads((run / "history.json").read_text())
    kept = sorted(p.name for p in (run / EVALUATIONS_DIR).iterdir())
    assert kept == ["000000120", "000000240"]
    for row in history:
        manifest = load_policy(evaluation_policy_dir(run, row["env_steps"])).manifest
        assert manifest["last_eval"] == row and manifest["env_steps"] == row["env_steps"]
    last = evaluation_policy_dir(run, 240) / "actor.safetensors"
    assert last.read_bytes() == (run / "policy" / "actor.safetensors").read_bytes()
    # The same run without the copies learns the same weights: keeping them changes nothing.
    assert last.read_bytes() == (run_dirs["full"] / "policy" / "actor.safetensors").read_bytes()


def test_is_better_ranks_success_before_reward() -> None:
    low = {"success_rate": 0.5, "mean_final_reward": -1.0}
    high = {"success_rate": 0.6, "mean_final_reward": -9.0}
    assert is_better(low, None)
    assert is_better(high, low) and not is_better(low, high)
    assert is_better({**low, "mean_final_reward": -0.5}, low)
    assert not is_better(low, low)  # a tie keeps the earlier policy


def test_resume_reproduces_an_uninterrupted_run_bit_for_bit(run_dirs: dict[str, Path]) -> None:
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(run_dirs["full"] / "policy" / name))
        b = load_file(str(run_dirs["split"] / "policy" / name))
        assert a.keys() == b.keys()
        for key in a:
            assert torch.equal(a[key], b[key]), f"{name}:{key} differs after resume"
    la = load_file(str(run_dirs["full"] / "state" / "loss.safetensors"))
    lb = load_file(str(run_dirs["split"] / "state" / "loss.safetensors"))
    assert all(torch.equal(la[k], lb[k]) for k in la)  # targets and temperature too


def test_each_start_and_resume_records_its_machine(run_dirs: dict[str, Path]) -> None:
    full = json.loads((run_dirs["full"] / "machines.json").read_text())
    split = json.loads((run_dirs["split"] / "machines.json").read_text())
    assert [entry["env_steps"] for entry in full] == [0]
    assert [entry["env_steps"] for entry in split] == [0, 120]  # the resume appends
    for entry in full + split:
        assert entry["cpu"] and entry["cores"] >= 1
        assert entry["torch_threads"] >= 1 and entry["torch"] == torch.__version__


def test_resumed_logs_have_no_duplicate_steps(run_dirs: dict[str, Path]) -> None:
    path = run_dirs["split"] / "logs" / "csv" / "scalars" / "train" / "train_final_reward.csv"
    steps = [int(line.split(",")[0]) for line in path.read_text().splitlines()]
    assert steps == sorted(set(steps)) == list(range(40, 241, 40))


def test_training_updated_the_networks(run_dirs: dict[str, Path]) -> None:
    policy = load_policy(run_dirs["full"] / "policy")
    assert policy.manifest["env_steps"] == 240
    assert policy.manifest["last_eval"]["env_steps"] == 240
    from occluded_grasp_agents.trainer import Trainer

    untrained = Trainer(tiny_config(), run_dirs["full"].parent / "untrained")  # same seed, never run
    trained_actor = load_file(str(run_dirs["full"] / "policy" / "actor.safetensors"))
    trained_critics = load_file(str(run_dirs["full"] / "policy" / "critic.safetensors"))
    before = {**untrained.actor.state_dict(), **untrained.critic_params()}
    after = {**trained_actor, **trained_critics}
    assert set(before) == set(after)
    unchanged = [k for k, v in before.items() if torch.equal(v, after[k])]
    assert not unchanged, f"tensors training never changed: {unchanged}"


def test_loaded_policy_acts_in_the_env_it_names(run_dirs: dict[str, Path]) -> None:
    policy = load_policy(run_dirs["full"] / "policy")
    env = gymnasium.make(policy.env_id, **policy.env_kwargs)
    obs, info = env.reset(seed=0)
    policy.reset(info)
    action = policy.act(obs)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)
    np.testing.assert_array_equal(action, policy.act(obs))  # deterministic
    q = policy.q_value(obs, action)
    assert isinstance(q, float) and np.isfinite(q)
    obs, *_ = env.step(action)
    with pytest.raises(ValueError, match="expects"):
        policy.act({"observation": np.zeros(9), "desired_goal": np.zeros(7)})
    with pytest.raises(ValueError, match="no 'desired_goal'"):
        policy.act({"observation": obs["observation"]})


def test_warmup_with_random_actions_uses_the_collector_random_phase(tmp_path: Path) -> None:
    trainer = train(tmp_path / "random", total_steps=80, warmup_steps=80, warmup_policy="random")
    assert trainer.collector is not None and trainer.collector.init_random_frames == 80
    assert trainer.progress.updates == 40  # updates start once the warm-up is collected


def test_parallel_envs_with_adr_run_and_log_the_boundaries(tmp_path: Path) -> None:
    trainer = train(
        tmp_path / "parallel", total_steps=160, warmup_steps=80, num_envs=2, adr="multigrasp", eval_interval=0
    )
    assert trainer.progress.env_steps == 160 and trainer.progress.batches == 2
    assert trainer.adr is not None
    logged = tmp_path / "parallel" / "logs" / "csv" / "scalars" / "adr" / "goal_low.csv"
    assert logged.read_text().splitlines()[-1] == "160,1.5"
    state = json.loads((tmp_path / "parallel" / "state" / "trainer.json").read_text())
    assert [b["name"] for b in state["adr"]["boundaries"]] == ["goal_low", "goal_high"]
    # the checkpoint records the ranges ADR reached, which a grid evaluation takes as trained
    policy = load_policy(tmp_path / "parallel" / "policy")
    assert policy.manifest["adr_ranges"] == {"goal": [1.5, 1.5]}
    trained = policy_trained_ranges(policy)
    assert trained is not None and trained["goal"] == (1.5, 1.5)
    assert trained["object_size_z"] == (0.05, 0.05)  # the rest: the env's own
    del policy.manifest["adr_ranges"]  # as an ADR checkpoint written before they were recorded
    assert policy_trained_ranges(policy) is None


def _adr_every_episode(tmp_path: Path) -> str:
    config = load_adr_config("multigrasp")
    path = tmp_path / "always.json"
    path.write_text(json.dumps({**config, "probability": 1.0, "trial_episodes": 1}))
    return str(path)


@pytest.mark.parametrize("adr_trials", ["stochastic", "deterministic"])
def test_adr_trials_act_as_configured(tmp_path: Path, adr_trials: str) -> None:
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    # No updates (warm-up longer than the run), so every episode came from the initial actor.
    trainer = train(
        tmp_path / adr_trials,
        total_steps=80,
        warmup_steps=1000,
        eval_interval=0,
        adr=_adr_every_episode(tmp_path),
        adr_trials=adr_trials,
    )
    stored = trainer.buffer.storage[:80]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = trainer.actor(TensorDict({k: stored[k] for k in ("observation", "desired_goal")}))["action"]
    same = torch.allclose(stored["action"], greedy, atol=1e-6)
    assert same == (adr_trials == "deterministic")


def test_warm_start_with_the_same_settings_continues_like_a_resume(run_dirs: dict[str, Path]) -> None:
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(run_dirs["full"] / "policy" / name))
        b = load_file(str(run_dirs["warm"] / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after a warm start"
    history = json.loads((run_dirs["warm"] / "history.json").read_text())
    assert [row["env_steps"] for row in history] == [120, 240]  # the source's evaluations carry over
    best = load_policy(run_dirs["warm"] / "best_policy").manifest
    assert best["env_steps"] == 240  # best_policy/ is the new run's own
    path = run_dirs["warm"] / "logs" / "csv" / "scalars" / "train" / "train_final_reward.csv"
    steps = [int(line.split(",")[0]) for line in path.read_text().splitlines()]
    assert steps == list(range(40, 241, 40))  # the source's logs, then this run's


def test_warm_start_may_change_env_arguments_and_adr(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    source = run_dirs["full"]
    trainer = train(
        tmp_path / "clamp",
        total_steps=280,
        warm_start=str(source),
        env_kwargs={"joint_limit_mode": "clamp"},
    )
    assert trainer.progress.env_steps == 280
    assert load_policy(tmp_path / "clamp" / "policy").env_kwargs == {"joint_limit_mode": "clamp"}
    curriculum = train(
        tmp_path / "multigrasp",
        total_steps=320,
        warm_start=str(source),
        adr="multigrasp",
        adr_trials="deterministic",
    )
    assert curriculum.adr is not None and curriculum.progress.env_steps == 320
    goal_low = tmp_path / "multigrasp" / "logs" / "csv" / "scalars" / "adr" / "goal_low.csv"
    assert goal_low.read_text().splitlines()[-1].endswith(",1.5")  # from the env's fixed grasp
    other = r"--resume .*other settings: \{'adr': \('multigrasp', 'none'\), 'adr_trials'"
    with pytest.raises(ValueError, match=other):
        # a resume keeps its ADR config
        train(tmp_path / "multigrasp", resume=True, total_steps=360, warm_start=str(source))
    with pytest.raises(ValueError, match=r"--warm-start .*other settings: \{'batch_size': \(32, 64\)\}"):
        train(tmp_path / "wider", total_steps=280, warm_start=str(source), batch_size=64)
    with pytest.raises(ValueError, match="this run's own folder; use --resume"):
        train(source, total_steps=280, warm_start=str(source))


def test_looped_critics_train_the_same_networks_up_to_rounding(
    run_dirs: dict[str, Path], tmp_path: Path
) -> None:
    """``vmap_critics=False`` only changes how the twin critics are evaluated, not what is learnt."""
    trainer = train(tmp_path / "loop", total_steps=240, vmap_critics=False)
    assert trainer.loss.deactivate_vmap  # TorchRL's loop over the critics is what ran
    for name in ("actor.safetensors", "critic.safetensors"):
        vmapped = load_file(str(run_dirs["full"] / "policy" / name))
        looped = load_file(str(tmp_path / "loop" / "policy" / name))
        assert vmapped.keys() == looped.keys()
        for key in vmapped:
            assert torch.allclose(vmapped[key], looped[key], atol=1e-4), f"{name}:{key}"
    assert json.loads((tmp_path / "loop" / "config.json").read_text())["vmap_critics"] is False
    # a speed option, so a warm start may switch it (a vmapped run continued with the loop)
    warm = train(tmp_path / "warm", total_steps=280, warm_start=str(run_dirs["full"]), vmap_critics=False)
    assert warm.progress.env_steps == 280 and warm.loss.deactivate_vmap


@pytest.mark.parametrize("batched", [False, True])
def test_batched_sampling_draws_each_collections_minibatches_in_one_call(
    batched: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from occluded_grasp_agents.trainer import Trainer

    trainer = Trainer(tiny_config(total_steps=240, batched_sampling=batched), tmp_path / "run")
    draws: list[int] = []
    minibatches: list[int] = []
    sample, update = trainer.buffer.sample, trainer.update

    def counted_sample(*args: Any, **kwargs: Any) -> Any:
        drawn = sample(*args, **kwargs)
        draws.append(drawn.shape[0])
        return drawn

    def counted_update(minibatch: Any) -> Any:
        minibatches.append(minibatch.shape[0])
        return update(minibatch)

    monkeypatch.setattr(trainer.buffer, "sample", counted_sample)
    monkeypatch.setattr(trainer, "update", counted_update)
    progress = trainer.run()
    # 40-step episodes, updates from 120 steps on: 4 collections of 40 updates each
    assert progress.updates == len(minibatches) == 160
    assert set(minibatches) == {32}
    assert draws == ([32 * 40] * 4 if batched else [32] * 160)
    assert all(torch.isfinite(v).all() for v in trainer.actor.state_dict().values())


def test_target_entropy_is_set_per_action_dimension(tmp_path: Path) -> None:
    """The default is TorchRL's "auto" (−|A| = −6). A target near ln 2 per dimension (the most a
    squashed action can have) lies above the policy's entropy, so the temperature rises from 1."""
    short = {"total_steps": 160, "warmup_steps": 80}
    runs = {
        per_dim: train(tmp_path / f"h{per_dim}", target_entropy_per_dim=per_dim, **short)
        for per_dim in (-1.0, 0.69)
    }
    assert float(runs[-1.0].loss.target_entropy) == -6.0
    assert float(runs[0.69].loss.target_entropy) == pytest.approx(6 * 0.69)
    alphas = {per_dim: float(trainer.loss.log_alpha.detach().exp()) for per_dim, trainer in runs.items()}
    assert alphas[0.69] > 1.0 > alphas[-1.0]


def _curriculum_run(out: Path, total_steps: int, archive: dict[str, Any] | None, resume: bool = False) -> Any:
    from occluded_grasp_agents.trainer import Trainer

    trainer = Trainer(
        tiny_config(
            env_id="OccludedGrasp-None-v1", restart_prob=0.5, restart_shift_bins=6, total_steps=total_steps
        ),
        out,
    )
    if archive is not None:
        trainer.curriculum.load_state_dict(archive)  # type: ignore[union-attr]
    trainer.run(resume=resume)
    return trainer


def test_start_state_curriculum_restarts_episodes_and_resumes_bit_for_bit(tmp_path: Path) -> None:
    archive = pushed_box_archive()
    _curriculum_run(tmp_path / "full", 240, archive)
    _curriculum_run(tmp_path / "split", 120, archive)
    resumed = _curriculum_run(tmp_path / "split", 240, None, resume=True)
    assert len(resumed.curriculum.archive) >= len(archive["cells"])  # restored, not empty
    restarted = (
        tmp_path / "full" / "logs" / "csv" / "scalars" / "train" / "train_episode_restarted.csv"
    ).read_text()
    flags = [float(line.split(",")[1]) for line in restarted.split()]
    assert len(flags) == 6 and 0.0 in flags and 1.0 in flags  # one episode per batch, both kinds
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(tmp_path / "full" / "policy" / name))
        b = load_file(str(tmp_path / "split" / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after resume"
    assert (
        tmp_path / "split" / "logs" / "csv" / "scalars" / "train" / "train_episode_restarted.csv"
    ).read_text() == restarted


def test_goal_states_seed_the_curriculum_so_training_sees_successes(tmp_path: Path) -> None:
    trainer = train(tmp_path / "run", total_steps=240, restart_prob=0.5, restart_goal_states=2)
    assert trainer.config.restart_goal_states == 2
    run_dir = tmp_path / "run"
    restarted = logged(run_dir, "train/train_episode_restarted")
    assert 1.0 in restarted  # some episodes began from the seeded goal states (or from cells found from them)
    state = trainer.curriculum.state_dict()  # type: ignore[union-attr]
    goal = [c for c in state["cells"] if c["cell"] == list(GOAL_CELL)]
    assert len(goal) == 1 and len(goal[0]["states"]) == 2
    with pytest.raises(ValueError, match=r"restart_goal_states=2 must be >= 0 and needs restart_prob > 0"):
        tiny_config(restart_goal_states=2).validate()
    with pytest.raises(
        ValueError, match=r"restart_goal_share=0.5 must be in \[0, 1\] and needs restart_goal_states > 0"
    ):
        tiny_config(restart_prob=0.5, restart_goal_share=0.5).validate()
    with pytest.raises(
        ValueError, match=r"restart_goal_walks=3 must be >= 0 and needs restart_goal_states > 0"
    ):
        tiny_config(restart_prob=0.5, restart_goal_walks=3).validate()


def test_the_curriculum_runs_on_the_vector_env_and_resumes_bit_for_bit(tmp_path: Path) -> None:
    settings = {
        "num_envs": 2,
        "restart_prob": 0.5,
        "restart_goal_states": 2,
        "restart_goal_share": 1.0,
        "restart_goal_walks": 1,
    }
    full = train(tmp_path / "full", total_steps=240, **settings)
    train(tmp_path / "split", total_steps=160, **settings)
    resumed = train(tmp_path / "split", resume=True, total_steps=240, **settings)
    assert isinstance(full.curriculum, VectorRestartFromVisited)
    assert len(full.curriculum.archive[GOAL_CELL]) == 4  # two goal states, one walk from each
    assert full.curriculum.state_dict() == resumed.curriculum.state_dict()  # type: ignore[union-attr]
    run_dir = tmp_path / "full"
    flags = logged(run_dir, "train/train_episode_restarted")
    assert any(flag > 0.0 for flag in flags)  # episodes began at the goal states
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(tmp_path / "full" / "policy" / name))
        b = load_file(str(tmp_path / "split" / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after resume"


def test_layer_norm_critics_train_and_load_with_their_checkpoint(tmp_path: Path) -> None:
    train(tmp_path / "run", total_steps=160, critic_layer_norm=True, vmap_critics=False, direct_loss=True)
    policy = load_policy(tmp_path / "run" / "policy")
    assert policy.manifest["network"]["critic_layer_norm"] is True
    assert sum(isinstance(m, torch.nn.LayerNorm) for m in policy.critics[0].modules()) == 2
    env = gymnasium.make("OccludedGrasp-Ground-v1")
    obs, _ = env.reset(seed=0)
    action = policy.act(obs)
    assert np.isfinite(policy.q_value(obs, action))


def test_the_averaged_actor_is_what_checkpoints_hold_and_it_resumes_exactly(tmp_path: Path) -> None:
    full = train(tmp_path / "full", total_steps=240, actor_ema=0.9)
    train(tmp_path / "split", total_steps=120, actor_ema=0.9)
    train(tmp_path / "split", resume=True, total_steps=240, actor_ema=0.9)
    saved = load_file(str(tmp_path / "full" / "policy" / "actor.safetensors"))
    averaged = full.averaged_actor.module.state_dict()
    live = full.actor.state_dict()
    assert saved.keys() == averaged.keys()
    assert all(torch.equal(saved[k], averaged[k]) for k in saved)
    assert any(not torch.equal(saved[k], live[k]) for k in saved)  # the average, not the live actor
    assert int(full.averaged_actor.n_averaged) == full.progress.updates
    resumed = load_file(str(tmp_path / "split" / "policy" / "actor.safetensors"))
    assert all(torch.equal(saved[k], resumed[k]) for k in saved)
    # every evaluation also scores the live actor on the same episodes, beside the average
    assert full.progress.history and all(
        0.0 <= row["live_success_rate"] <= 1.0 for row in full.progress.history
    )
    logged = tmp_path / "full" / "logs" / "csv" / "scalars" / "eval" / "live_success_rate.csv"
    assert len(logged.read_text().splitlines()) == len(full.progress.history)


def test_a_network_reset_restores_fresh_weights_and_keeps_the_rest(tmp_path: Path) -> None:
    from occluded_grasp_agents.models import make_actor, make_critic
    from occluded_grasp_agents.trainer import make_loss

    # 80 steps of updates, with the recipes' direct loss
    trainer = train(tmp_path / "run", total_steps=200, actor_ema=0.9, vmap_critics=False, direct_loss=True)
    loss = trainer.loss
    log_alpha = loss.log_alpha.detach().clone()
    buffered = len(trainer.buffer)
    learnt = {k: v.clone() for k, v in loss.state_dict().items()}
    live_params = list(trainer.actor.parameters())
    rng = torch.get_rng_state()

    trainer._reset_networks(1)

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(trainer.config.seed * 1_000_003 + 1)
        fresh = make_loss(trainer.config, trainer.spec, make_actor(trainer.spec), make_critic(trainer.spec))
    now, expected = loss.state_dict(), fresh.state_dict()
    networks = [k for k in now if k.split(".")[0].endswith("network_params")]
    assert {k.split(".")[0] for k in networks} == {
        "actor_network_params",
        "qvalue_network_params",
        "target_qvalue_network_params",
    }
    assert all(torch.equal(now[k], expected[k]) for k in networks)
    assert all(not torch.equal(now[k], learnt[k]) for k in networks if k.endswith("weight"))
    assert torch.equal(loss.log_alpha, log_alpha)  # the temperature stays
    assert len(trainer.buffer) == buffered  # so does the data
    assert torch.equal(torch.get_rng_state(), rng)  # the run's own random stream is untouched
    assert list(trainer.actor.parameters()) == live_params  # the same tensors, refilled
    moments = trainer.optimizer.state
    assert set(moments) == {loss.log_alpha}  # only the temperature keeps its Adam moments
    averaged = trainer.averaged_actor
    assert int(averaged.n_averaged) == 0
    assert all(torch.equal(a, b) for a, b in zip(averaged.module.parameters(), live_params, strict=True))
    assert trainer.progress.resets == 1
    trainer.update(trainer.buffer.sample())  # and the fresh networks learn in place
    assert all(not torch.equal(a, expected[k]) for k, a in loss.state_dict().items() if k in networks)
    assert set(moments) == {p for group in trainer.optimizer.param_groups for p in group["params"]}


def test_resets_come_after_each_multiple_and_resume_exactly(tmp_path: Path) -> None:
    settings = {"reset_interval": 160, "total_steps": 320, "eval_interval": 160}
    full = train(tmp_path / "full", **settings)
    assert full.progress.resets == 1  # at 160 (the run ends at 320: no reset there)
    # the evaluation at 160 scored the networks before the reset
    assert [row["env_steps"] for row in full.progress.history] == [160, 320]
    train(tmp_path / "split", **{**settings, "total_steps": 200})  # past the reset, then resumed
    resumed = train(tmp_path / "split", resume=True, **settings)
    assert resumed.progress.resets == 1
    a, b = full.loss.state_dict(), resumed.loss.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a), "a resumed run differs from an uninterrupted one"
    plain = train(tmp_path / "plain", **{**settings, "reset_interval": 0})
    assert plain.progress.resets == 0
    c = plain.loss.state_dict()
    assert any(not torch.equal(a[k], c[k]) for k in a if k.startswith("actor_network_params"))


def test_a_negative_reset_interval_is_refused() -> None:
    with pytest.raises(ValueError, match=r"reset_interval=-1 must be >= 0 \(0: never\)"):
        tiny_config(reset_interval=-1).validate()


def test_bad_averaging_decay_is_refused() -> None:
    with pytest.raises(ValueError, match=r"actor_ema=1.0 must be in \[0, 1\)"):
        tiny_config(actor_ema=1.0).validate()


def test_several_envs_step_as_one_batched_env_and_resume_exactly(tmp_path: Path) -> None:
    full = train(tmp_path / "full", num_envs=3, total_steps=240, warmup_steps=120)
    train(tmp_path / "split", num_envs=3, total_steps=120, warmup_steps=120)
    train(tmp_path / "split", resume=True, num_envs=3, total_steps=240, warmup_steps=120)
    assert type(full.env.base_env._env).__name__ == "OccludedGraspVectorEnv"
    assert full.progress.batches == 2 and full.buffer.write_count == 240  # 3 worlds × 40 steps × 2
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(tmp_path / "full" / "policy" / name))
        b = load_file(str(tmp_path / "split" / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after resume"


CROSSQ = {
    "algorithm": "crossq",
    "policy_delay": 3,
    "adam_beta1": 0.5,
    "clamp_target_q": False,
    "direct_loss": False,
}


def test_crossq_trains_without_targets_resumes_exactly_and_loads(tmp_path: Path) -> None:
    full = train(tmp_path / "full", total_steps=240, **CROSSQ)
    train(tmp_path / "split", total_steps=120, **CROSSQ)
    train(tmp_path / "split", resume=True, total_steps=240, **CROSSQ)
    assert type(full.loss).__name__ == "CrossQLoss" and full.target_update is None
    assert full.optimizer.param_groups[0]["betas"] == (0.5, 0.999)
    for name in ("actor.safetensors", "critic.safetensors"):
        a = load_file(str(tmp_path / "full" / "policy" / name))
        b = load_file(str(tmp_path / "split" / "policy" / name))
        assert all(torch.equal(a[k], b[k]) for k in a), f"{name} differs after resume"
    critic = load_file(str(tmp_path / "full" / "policy" / "critic.safetensors"))
    assert any("running_mean" in key for key in critic)  # the renormalisation's statistics ship too
    # The actor and temperature learn on every third update only: their logged losses come
    # from those updates (a third of each batch's), the critic's from all.
    logs = tmp_path / "full" / "logs" / "csv" / "scalars" / "train"
    assert (logs / "loss_actor.csv").read_text() and (logs / "loss_qvalue.csv").read_text()
    policy = load_policy(tmp_path / "full" / "policy")
    assert policy.manifest["network"]["critic_batch_renorm"] is True
    env = gymnasium.make("OccludedGrasp-Ground-v1")
    obs, _ = env.reset(seed=0)
    assert np.isfinite(policy.q_value(obs, policy.act(obs)))


def test_a_policy_delay_holds_the_actor_between_its_turns(tmp_path: Path) -> None:
    trainer = train(tmp_path / "run", total_steps=120, **CROSSQ)
    sample = trainer.buffer.sample()
    before = {k: v.clone() for k, v in trainer.actor.state_dict().items()}
    trainer.progress.updates = 1  # not the actor's turn (1 % 3)
    out = trainer.update(sample)
    assert "loss_actor" not in out and "loss_qvalue" in out
    assert all(torch.equal(before[k], v) for k, v in trainer.actor.state_dict().items())
    out = trainer.update(sample)  # update 2: still the critics only
    trainer.update(sample)  # update 3: the actor's turn
    assert any(not torch.equal(before[k], v) for k, v in trainer.actor.state_dict().items())


@pytest.mark.parametrize("option", ["direct_loss", "critic_layer_norm", "clamp_target_q"])
def test_crossq_refuses_the_sac_only_options(option: str) -> None:
    settings = {**CROSSQ, option: True, "vmap_critics": option != "direct_loss"}
    flag = "--no-" + option.replace("_", "-")
    with pytest.raises(
        ValueError, match=f"algorithm='crossq' does not support {option}=True \\(pass {flag}\\)"
    ):
        tiny_config(**settings).validate()
    with pytest.raises(ValueError, match=r"algorithm='td3'; allowed: \['sac', 'crossq'\]"):
        tiny_config(algorithm="td3").validate()


def test_each_episode_carries_its_own_restart_flag() -> None:
    from occluded_grasp_agents.envs import make_torchrl_env

    restart = {"restart_prob": 0.5, "goal_states": 1, "goal_share": 1.0}
    env = make_torchrl_env("OccludedGrasp-Ground-v1", {}, restart)
    env.set_seed(3)
    rollout = env.rollout(8 * 40, break_when_any_done=False)
    goal = env.base_env._env.archive[GOAL_CELL][0][0]  # type: ignore[attr-defined]
    plain = gymnasium.make("OccludedGrasp-Ground-v1")
    goal_obs = torch.as_tensor(
        plain.reset(options={"start_from": goal})[0]["observation"], dtype=torch.float32
    )
    starts = rollout[::40]
    from_goal = [bool(torch.equal(o, goal_obs)) for o in starts["observation"]]
    flags = rollout["next", "restarted"].reshape(8, 40)
    assert all(bool((row == row[0]).all()) for row in flags)  # one flag per episode
    assert [bool(row[0]) for row in flags] == from_goal  # restarts come from the goal state only
    assert 0 < sum(from_goal) < 8


def test_the_restart_fraction_anneals_with_the_env_steps(tmp_path: Path) -> None:
    config = tiny_config(restart_prob=0.5, restart_prob_end=0.1, restart_anneal_steps=100)
    assert [config.restart_fraction(t) for t in (0, 50, 100, 400)] == pytest.approx([0.5, 0.3, 0.1, 0.1])
    assert tiny_config(restart_prob=0.5).restart_fraction(10_000) == 0.5  # no annealing by default
    trainer = train(
        tmp_path / "run", total_steps=240, restart_prob=0.5, restart_goal_states=2, restart_anneal_steps=120
    )
    run_dir = tmp_path / "run"
    fractions = logged(run_dir, "train/train_restart_prob")
    restarted = logged(run_dir, "train/train_episode_restarted")
    assert fractions == pytest.approx([0.5, 1 / 3, 1 / 6, 0.0, 0.0, 0.0])  # one 40-step batch each
    assert restarted[3:] == [0.0, 0.0, 0.0]  # from 120 steps on every episode starts at the task's start
    assert trainer.curriculum is not None and trainer.curriculum.states.restart_prob == 0.0
    with pytest.raises(ValueError, match=r"restart_anneal_steps=100 must be >= 0 and needs restart_prob > 0"):
        tiny_config(restart_anneal_steps=100).validate()
    with pytest.raises(ValueError, match=r"restart_prob_end=1.0 must be in \[0, 1\)"):
        tiny_config(restart_prob=0.5, restart_prob_end=1.0).validate()


def test_side_goal_states_seed_a_side_run_s_curriculum(tmp_path: Path) -> None:
    trainer = train(
        tmp_path / "side",
        env_id="OccludedGrasp-Side-v1",
        total_steps=160,
        restart_prob=0.5,
        restart_goal_states=2,
        restart_goal_share=1.0,
        restart_shift_bins=4,
    )
    goal = trainer.curriculum.archive[GOAL_CELL]  # type: ignore[union-attr]
    assert [snapshot.occlusion_type for snapshot, _ in goal] == ["side", "side"]
    run_dir = tmp_path / "side"
    restarted = logged(run_dir, "train/train_episode_restarted")
    assert 1.0 in restarted


def test_the_target_entropy_anneals_with_the_env_steps(tmp_path: Path) -> None:
    config = tiny_config(
        target_entropy_per_dim=-0.5, target_entropy_end_per_dim=-2.0, target_entropy_anneal_steps=100
    )
    assert [config.target_entropy_at(t) for t in (0, 50, 100, 400)] == pytest.approx(
        [-0.5, -1.25, -2.0, -2.0]
    )
    assert tiny_config(target_entropy_per_dim=-0.5).target_entropy_at(10_000) == -0.5  # off by default
    trainer = train(
        tmp_path / "run",
        total_steps=160,
        target_entropy_per_dim=-0.5,
        target_entropy_end_per_dim=-2.0,
        target_entropy_anneal_steps=80,
    )
    run_dir = tmp_path / "run"
    targets = logged(run_dir, "train/train_target_entropy")
    assert targets == pytest.approx([-3.0, -7.5, -12.0, -12.0])  # six action dimensions, a 40-step batch each
    assert float(trainer.loss.target_entropy) == pytest.approx(-12.0)
    with pytest.raises(ValueError, match=r"target_entropy_anneal_steps=-1 must be >= 0"):
        tiny_config(target_entropy_anneal_steps=-1).validate()
    with pytest.raises(ValueError, match=r"target_entropy_end_per_dim=1.0 must be finite and < ln 2"):
        tiny_config(target_entropy_end_per_dim=1.0).validate()
