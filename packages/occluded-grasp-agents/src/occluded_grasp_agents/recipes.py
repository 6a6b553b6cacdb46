"""Named training recipes: the settings that make a task learn, over ``TrainConfig``'s defaults.

``occluded-grasp-train --env-id OccludedGrasp-Ground-v1 --out DIR`` runs the task's recipe (the
``ground-curriculum`` one; Side's is ``side-curriculum``); ``--recipe NAME`` picks another, and
any flag given on the command line overrides the recipe's value (``--env-kwargs`` key by key: a
recipe's env arguments stay unless named).
The config a run saves (``config.json``) holds every resolved field and the recipe's name.
``recipe_config()`` does the same in Python.

The numbers and how they were measured are in the docs (Results, "Training reliability", and
the experiment journal).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Final

from occluded_grasp_agents.config import TrainConfig, parse_config_arguments
from occluded_grasp_env import ENV_IDS

#: The recipes' training evaluations use seeds from here on, apart from the 100 that
#: ``occluded-grasp-eval`` reports (1,000,000 + i), so ``best_policy/`` never sees them.
RECIPE_EVAL_SEED_BASE: Final[int] = 2_000_000
#: The settings shared by the tuned recipes: 20-episode evaluations (a 90 % threshold on 10
#: episodes is too coarse) on those seeds, and a buffer that a 60k-step run never overwrites.
_MEASURED: Final[dict[str, Any]] = {
    "eval_episodes": 20,
    "eval_seed_base": RECIPE_EVAL_SEED_BASE,
    "buffer_size": 200_000,
}

_GROUND: Final[dict[str, Any]] = {
    **_MEASURED,
    "updates_per_step": 5.0,
    "target_entropy_per_dim": -0.5,
    "vmap_critics": False,
    "direct_loss": True,
}

_GROUND_CURRICULUM: Final[dict[str, Any]] = {
    **_GROUND,
    "updates_per_step": 3.0,
    "batched_sampling": True,
    "restart_prob": 0.5,
    "restart_goal_states": 8,
    "restart_goal_share": 0.5,
    "restart_goal_walks": 3,
    "restart_goal_walk_steps": 10,
    "env_kwargs": {"joint_limit_mode": "clamp", "alpha2": 8.6},
}

RECIPES: Final[dict[str, dict[str, Any]]] = {
    # TrainConfig's own defaults: one update per env step. Learns neither Ground nor Side in 60k
    # env steps; kept as the plain SAC + HER baseline.
    "base": {},
    # The -v0 Ground policy's recipe (shipped before the -v1 pair): five updates per env step,
    # target entropy −3, the direct loss. Learnt Ground within 60k steps in 3 of 7 runs on -v0, 0 of 2 on -v1.
    "ground": _GROUND,
    # Ground's default: three updates per env step over the ``ground`` recipe, a reverse
    # curriculum (half of the training episodes restart, half of those from 8 states that hold
    # the goal grasp or lie up to 10 random actions off it), the controller keeping the feasible
    # part of a command at the joint limits, the rotation error weighed as the success test
    # weighs it (10° like 3 cm), and LayerNorm in the critics' hidden layers. Reached ≥ 90 %
    # within 60k steps in 4 of seeds 0-4 on -v1, at 24k-52k (without LayerNorm: 3, at 36k-60k);
    # the journal's "Goal states walked off the grasp" and "LayerNorm critics on Ground's default".
    "ground-curriculum": {**_GROUND_CURRICULUM, "critic_layer_norm": True},
    # The -v0 Side policy's recipe: three updates per env step.
    "side": {**_MEASURED, "updates_per_step": 3.0},
    # Side's default: Ground's curriculum, whose goal states on Side are the box slid 7-10 cm off
    # the wall with the arm at the grasp, and the visited states archived by how far the box was
    # pushed (5 cells of shift) as well as its tilt, since a Side box slides instead of tipping;
    # and a discount of 0.95 (values of ~20 steps, not ~100), under which the final policies
    # centre the fingers round the box instead of stopping with one on its edge at the 3 cm
    # threshold; and LayerNorm in the critics, as Ground's. Over seeds 0-4 on -v1: all reached
    # >= 90 % by 20k steps and 56 of the 59 later evaluations stayed >= 80 % (without LayerNorm
    # 47 of 55). The journal's "A reverse curriculum for Side", "A shorter horizon" and
    # "LayerNorm critics on Side's default". (Ground keeps 0.99: at 0.95 it never once succeeded
    # from the task's start by 37k steps.)
    "side-curriculum": {
        **_GROUND_CURRICULUM,
        "restart_shift_bins": 5,
        "gamma": 0.95,
        "critic_layer_norm": True,
    },
    # CrossQ (Bhatt et al. 2024) as its authors run it, at this project's network size: one
    # update per env step, batch-renormalised critics without targets, the actor and temperature
    # every third update, Adam's beta1 0.5, learning rates 1e-3; the Ground recipe's entropy
    # target; the critics looped, not vmapped (with the fused batch-norm warm-up, about 40 %
    # less time per update on CPU). Under screening (docs/experiments), not a default.
    "crossq": {
        **_MEASURED,
        "algorithm": "crossq",
        "updates_per_step": 1.0,
        "policy_delay": 3,
        "adam_beta1": 0.5,
        "actor_lr": 1e-3,
        "critic_lr": 1e-3,
        "alpha_lr": 1e-3,
        "target_entropy_per_dim": -0.5,
        "clamp_target_q": False,
        "vmap_critics": False,
    },
}
#: Each task's recipe (by the env's ``occlusion`` setting). None is Side's box without the wall
#: (nothing to push away, so it keeps the curriculum-free ``side``); Mixed holds Ground's case,
#: the harder one.
TASK_RECIPES: Final[dict[str, str]] = {
    "ground": "ground-curriculum",
    "side": "side-curriculum",
    "none": "side",
    "mixed": "ground-curriculum",
}


def default_recipe(env_id: str) -> str:
    """The recipe ``occluded-grasp-train`` runs on ``env_id`` when no ``--recipe`` is given."""
    if env_id not in ENV_IDS:
        raise ValueError(f"env_id={env_id!r} is not an occluded-grasp id; registered: {list(ENV_IDS)}")
    return TASK_RECIPES[ENV_IDS[env_id]]


def recipe_config(env_id: str, recipe: str | None = None, **overrides: Any) -> TrainConfig:
    """``TrainConfig`` for ``env_id``: its defaults, then the recipe's settings, then ``overrides``."""
    name = recipe or default_recipe(env_id)
    if name not in RECIPES:
        raise ValueError(f"recipe={name!r}; allowed: {list(RECIPES)}")
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown config field(s) {unknown}; allowed: {sorted(known)}")
    settings = {**RECIPES[name], **overrides, "env_id": env_id, "recipe": name}
    if "env_kwargs" in RECIPES[name] and "env_kwargs" in overrides:
        # Env arguments merge, the caller's winning: --env-kwargs '{"physics": "reference"}'
        # changes the physics, not the recipe's other env arguments.
        settings["env_kwargs"] = {**RECIPES[name]["env_kwargs"], **overrides["env_kwargs"]}
    return TrainConfig(**settings)


def describe_recipes() -> str:
    """One line per recipe with its settings, for the command line's help."""
    lines = []
    for name, settings in RECIPES.items():
        values = ", ".join(f"{k}={v}" for k, v in settings.items()) or "TrainConfig's defaults"
        tasks = [task for task, recipe in TASK_RECIPES.items() if recipe == name]
        used = f" (default for {', '.join(tasks)})" if tasks else ""
        lines.append(f"  {name}{used}: {values}")
    return "recipes:\n" + "\n".join(lines)


def config_from_argv(argv: Sequence[str], others: bool = False) -> TrainConfig:
    """The config an ``occluded-grasp-train`` command line asks for: the recipe of its ``--env-id``
    (or its ``--recipe``), with every flag it gives on top. Raises ``ValueError`` on arguments
    that are not config options, unless ``others`` (the caller parses those, e.g. ``--out``).
    """
    given, rest = parse_config_arguments(argv)
    if rest and not others:
        raise ValueError(f"{rest}: not occluded-grasp-train options")
    env_id = given.pop("env_id", TrainConfig().env_id)
    recipe = given.pop("recipe", "") or None
    return recipe_config(env_id, recipe, **given)
