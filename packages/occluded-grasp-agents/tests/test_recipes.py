"""Named recipes: the task's by default, every field overridable, the name recorded."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from occluded_grasp_agents.cli import train_main
from occluded_grasp_agents.config import TrainConfig
from occluded_grasp_agents.recipes import (
    RECIPES,
    TASK_RECIPES,
    config_from_argv,
    default_recipe,
    recipe_config,
)
from occluded_grasp_env import ENV_IDS
from occluded_grasp_env.registration import TASKS

#: The sweep the Results page reports for Ground's default recipe (run with its settings as flags).
RECIPE_SWEEPS = Path(__file__).resolve().parents[3] / "docs" / "results" / "recipes"
MEASURED_GROUND_SWEEP = RECIPE_SWEEPS / "ground-v1-curriculum-layernorm"
MEASURED_SIDE_CURRICULUM_SWEEP = RECIPE_SWEEPS / "side-v1-curriculum-layernorm"


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_every_registered_id_has_its_tasks_recipe(env_id: str) -> None:
    name = default_recipe(env_id)
    assert name == TASK_RECIPES[ENV_IDS[env_id]]
    config = config_from_argv(["--env-id", env_id])
    assert config.recipe == name and config.env_id == env_id
    for field, value in RECIPES[name].items():
        assert getattr(config, field) == value, field


def test_ground_and_side_default_to_their_own_recipes() -> None:
    assert default_recipe("OccludedGrasp-Ground-v1") == "ground-curriculum"
    assert default_recipe("OccludedGrasp-Ground-v0") == "ground-curriculum"
    assert default_recipe("OccludedGrasp-Side-v1") == "side-curriculum"
    assert default_recipe("OccludedGrasp-None-v1") == "side"
    assert set(TASK_RECIPES) == set(TASKS.values())
    assert config_from_argv([]).recipe == default_recipe(TrainConfig().env_id)


def test_flags_override_the_recipe_in_any_spelling() -> None:
    config = config_from_argv(
        ["--env-id", "OccludedGrasp-Ground-v1", "--updates-per-step=2", "--vmap-critics"]
    )
    assert config.updates_per_step == 2.0 and config.vmap_critics is True
    ground = RECIPES[default_recipe("OccludedGrasp-Ground-v1")]
    assert config.target_entropy_per_dim == ground["target_entropy_per_dim"]  # the rest stays
    assert config.restart_goal_walks == ground["restart_goal_walks"]
    base = config_from_argv(["--env-id", "OccludedGrasp-Ground-v1", "--recipe", "base"])
    assert base == TrainConfig(env_id="OccludedGrasp-Ground-v1", recipe="base")


def test_env_arguments_merge_with_the_recipes_key_by_key() -> None:
    recipe = RECIPES[default_recipe("OccludedGrasp-Side-v1")]
    assert recipe["env_kwargs"] == {"joint_limit_mode": "clamp", "alpha2": 8.6}
    config = config_from_argv(["--env-id", "OccludedGrasp-Side-v1", "--env-kwargs", '{"alpha2": 2.0}'])
    assert config.env_kwargs == {"joint_limit_mode": "clamp", "alpha2": 2.0}
    assert config_from_argv(["--env-id", "OccludedGrasp-Side-v1"]).env_kwargs == recipe["env_kwargs"]
    assert recipe["env_kwargs"] == {"joint_limit_mode": "clamp", "alpha2": 8.6}  # the recipe is not changed


def test_grounds_default_recipe_keeps_its_env_arguments_under_other_ones() -> None:
    """The default Ground recipe sets controller and reward arguments; a user's --env-kwargs adds
    to them (the physics here) instead of silently dropping the recipe's."""
    config = config_from_argv(
        ["--env-id", "OccludedGrasp-Ground-v1", "--env-kwargs", '{"physics": "reference"}']
    )
    assert config.env_kwargs == {"joint_limit_mode": "clamp", "alpha2": 8.6, "physics": "reference"}
    assert config.recipe == "ground-curriculum" and config.restart_goal_states == 8


def test_grounds_default_recipe_is_the_one_its_published_sweep_ran() -> None:
    """Every training setting of the default equals each published run's, so the Results page's
    per-seed table is what the default command gives (seed, thread count and progress bar aside)."""
    default = dataclasses.asdict(recipe_config("OccludedGrasp-Ground-v1"))
    runs = sorted(MEASURED_GROUND_SWEEP.glob("seed-*"))
    assert len(runs) == 5
    for run in runs:
        # Options added after these runs are absent from their files and take their defaults,
        # which keep the behaviour the runs had (as on --resume).
        published = dataclasses.asdict(TrainConfig.from_json(json.loads((run / "config.json").read_text())))
        differing = {field for field in default if default[field] != published[field]}
        run_time_only = {"recipe", "seed", "threads", "progress", "keep_eval_policies"}
        assert differing <= run_time_only, (run.name, differing)
    assert default["critic_layer_norm"] is True


def test_the_side_curriculum_is_the_one_its_published_screen_ran() -> None:
    """``--recipe side-curriculum`` names the settings its published screen ran (with
    ``--critic-layer-norm`` over the recipe before LayerNorm joined it), so the Results page's
    Side table is what the default command gives."""
    named = dataclasses.asdict(recipe_config("OccludedGrasp-Side-v1", "side-curriculum"))
    runs = sorted(MEASURED_SIDE_CURRICULUM_SWEEP.glob("seed-*"))
    assert runs
    for run in runs:
        published = dataclasses.asdict(TrainConfig.from_json(json.loads((run / "config.json").read_text())))
        differing = {field for field in named if named[field] != published[field]}
        run_time_only = {"recipe", "seed", "threads", "progress", "keep_eval_policies"}
        assert differing <= run_time_only, (run.name, differing)
    assert named["restart_shift_bins"] == 5 and RECIPES["ground-curriculum"].get("restart_shift_bins") is None
    assert named["gamma"] == 0.95 and recipe_config("OccludedGrasp-Ground-v1").gamma == 0.99
    assert named["critic_layer_norm"] is True
    assert recipe_config("OccludedGrasp-None-v1").critic_layer_norm is False  # None keeps `side`


def test_the_shipped_ground_policys_recipe_stays_as_it_was() -> None:
    """``--recipe ground`` reruns the shipped Ground policy's settings (the journal's commands
    build on it), so the new default must not have changed it."""
    config = config_from_argv(["--env-id", "OccludedGrasp-Ground-v0", "--recipe", "ground"])
    assert (config.updates_per_step, config.target_entropy_per_dim) == (5.0, -0.5)
    assert (config.restart_prob, config.restart_goal_states, config.env_kwargs) == (0.0, 0, {})


def test_bad_recipes_and_ids_are_named() -> None:
    allowed = r"\['base', 'ground', 'ground-curriculum', 'side', 'side-curriculum', 'crossq'\]"
    with pytest.raises(ValueError, match=rf"recipe='fast'; allowed: {allowed}"):
        recipe_config("OccludedGrasp-Ground-v1", "fast")
    with pytest.raises(ValueError, match="env_id='CartPole-v1' is not an occluded-grasp id"):
        default_recipe("CartPole-v1")
    with pytest.raises(ValueError, match=r"unknown config field\(s\) \['speed'\]"):
        recipe_config("OccludedGrasp-Ground-v1", speed=2)
    with pytest.raises(ValueError, match="not occluded-grasp-train options"):
        config_from_argv(["--speed", "2"])


def test_the_run_records_the_resolved_recipe(tmp_path: Path) -> None:
    tiny = ["--total-steps", "40", "--warmup-steps", "40", "--hidden-sizes", "8", "--batch-size", "8"]
    tiny += ["--buffer-size", "100", "--eval-episodes", "1", "--no-progress", "--threads", "1"]
    assert train_main(["--env-id", "OccludedGrasp-Side-v1", "--out", str(tmp_path / "run"), *tiny]) == 0
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["recipe"] == "side-curriculum" and saved["restart_shift_bins"] == 5
    assert saved["updates_per_step"] == RECIPES["side-curriculum"]["updates_per_step"]
    assert saved["eval_episodes"] == 1  # the flag over the recipe's 20


def test_recipe_evaluations_use_seeds_apart_from_the_reported_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from agent_helpers import train

    import occluded_grasp_agents.trainer as trainer_module
    from occluded_grasp_agents.evaluate import EVAL_SEED_BASE

    for name in ("ground", "ground-curriculum", "side"):
        base = RECIPES[name]["eval_seed_base"]
        assert base >= EVAL_SEED_BASE + 100_000  # far from the 100 (or more) reported episodes
    seen: list[int] = []
    real = trainer_module.run_episodes

    def spy(*args: object, seed_base: int, **kwargs: object) -> object:
        seen.append(seed_base)
        return real(*args, seed_base=seed_base, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(trainer_module, "run_episodes", spy)
    train(tmp_path / "run", total_steps=40, warmup_steps=40, eval_seed_base=2_000_000)
    assert seen == [2_000_000]
