"""Command lines: ``occluded-grasp-train``, ``occluded-grasp-eval``, ``occluded-grasp-plot``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path
from typing import Any

from occluded_grasp_agents.adr import load_adr_config
from occluded_grasp_agents.config import (
    RUNTIME_SETTINGS,
    TrainConfig,
    add_config_arguments,
    explicit_fields,
    load_json,
)
from occluded_grasp_agents.envelope import DEFAULT_MIN_SUCCESS, SIZE_AXES, GraspEnvelope, record_envelope
from occluded_grasp_agents.evaluate import EVAL_SEED_BASE, run_episodes, summarize
from occluded_grasp_agents.goal_sweep import check_goals, check_labels, plot_sweeps, sweep
from occluded_grasp_agents.grid import Grid, evaluate_grid, plot_grid, policy_trained_ranges
from occluded_grasp_agents.io import read_json, write_json
from occluded_grasp_agents.plot import plot_runs
from occluded_grasp_agents.policy import LoadedPolicy, load_policy
from occluded_grasp_agents.ray_support import check_ray_address
from occluded_grasp_agents.recipes import config_from_argv, describe_recipes
from occluded_grasp_agents.sweep import parse_seeds, run_sweep
from occluded_grasp_agents.trainer import Trainer, describe
from occluded_grasp_env import CAMERAS


def _environment() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the help, and the recipe list in the epilog kept one per line."""


def train_parser() -> argparse.ArgumentParser:
    """``occluded-grasp-train``'s options: one per ``TrainConfig`` field, plus the run folder."""
    parser = argparse.ArgumentParser(
        prog="occluded-grasp-train",
        description="Train a SAC + HER (+ ADR) policy on an occluded-grasp env, resumably. Without "
        "--recipe the env's task picks one (listed below); the defaults shown are TrainConfig's, "
        "which a recipe replaces, and every flag given overrides both.",
        epilog=describe_recipes(),
        formatter_class=_HelpFormatter,
    )
    parser.add_argument("--out", type=Path, help="run folder (config, logs, state/, policy/)")
    parser.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the run in DIR from its last checkpoint (its config is reused; "
        "only --total-steps, --progress/--no-progress and --checkpoint-minutes may be given)",
    )
    add_config_arguments(parser)
    return parser


def train_main(argv: list[str] | None = None) -> int:
    parser = train_parser()
    args = parser.parse_args(argv)
    _environment()
    if args.resume is not None:
        if args.out is not None and args.out != args.resume:
            parser.error(f"--out {args.out} and --resume {args.resume} name different folders")
        saved = args.resume / "config.json"
        if not saved.is_file():
            parser.error(f"--resume {args.resume}: no config.json there (not a run folder)")
        given = explicit_fields(argv if argv is not None else sys.argv[1:])
        fixed = sorted(set(given) - set(RUNTIME_SETTINGS))
        if fixed:
            flags = [f"--{name.replace('_', '-')}" for name in fixed]
            allowed = [f"--{name.replace('_', '-')}" for name in RUNTIME_SETTINGS]
            parser.error(
                f"--resume {args.resume}: {flags} cannot change in a resumed run (its config.json "
                f"holds them); only {allowed} may be given"
            )
        values = {**load_json(saved), **{name: getattr(args, name) for name in given}}
        config, out = TrainConfig.from_json(values), args.resume
    else:
        if args.out is None:
            parser.error("--out DIR is required (or --resume DIR)")
        if (args.out / "state").exists():
            parser.error(f"--out {args.out} already holds a run; use --resume {args.out} or another folder")
        try:
            config = config_from_argv(argv if argv is not None else sys.argv[1:], others=True)
        except ValueError as err:
            parser.error(str(err))
        out = args.out
        if config.warm_start and not (Path(config.warm_start) / "state" / "trainer.json").is_file():
            parser.error(f"--warm-start {config.warm_start}: no training state there (not a run folder)")
    try:
        config.validate()
        if config.adr != "none":
            load_adr_config(config.adr)
        trainer = Trainer(config, out)
    except ValueError as err:
        parser.error(str(err))
    progress = trainer.run(resume=args.resume is not None)
    print(describe(progress))
    return 0


def eval_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="occluded-grasp-eval",
        description="Evaluate a policy checkpoint (folder) or pretrained policy (name) deterministically; "
        "with --goals, once per goal grasp u (a goal sweep); with --grid, once per cell of a grid of "
        "boxes and physics (the same episode seeds in every cell).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("policy", help="checkpoint folder or pretrained policy name")
    parser.add_argument("--episodes", type=int, default=100, help="episodes (per goal; seeds 1000000 + i)")
    parser.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    parser.add_argument("--env-id", help="evaluate on this env instead of the one trained on")
    parser.add_argument(
        "--env-kwargs",
        type=json.loads,
        default={},
        help='JSON object merged over the trained env arguments, e.g. \'{"physics": "reference"}\'',
    )
    parser.add_argument("--json", type=Path, help="write the summary and every episode (or the sweep) here")
    parser.add_argument("--video", type=Path, help="write all episodes to this .mp4 or .gif")
    parser.add_argument("--camera", default="sideview", choices=CAMERAS, help="camera of the video")
    parser.add_argument(
        "--num-envs",
        type=int,
        default=1,
        help="episodes at a time in the batched vector env (the same episodes; not with --video)",
    )
    sweep_options = parser.add_argument_group("goal sweep")
    sweep_options.add_argument(
        "--goals", type=float, nargs="+", metavar="U", help="evaluate at each goal grasp u in [0, 4] in turn"
    )
    sweep_options.add_argument(
        "--png", type=Path, help="plot the sweep's success against u (or the --grid's heatmap) here"
    )
    sweep_options.add_argument(
        "--compare", type=Path, nargs="*", default=[], help="earlier --json sweeps to draw beside this one"
    )
    sweep_options.add_argument(
        "--labels", nargs="*", help="legend labels: this sweep's, then each --compare's"
    )
    grid_options = parser.add_argument_group("grid of boxes and physics")
    grid_options.add_argument(
        "--grid",
        nargs="+",
        metavar="NAME=V1,V2",
        help="evaluate in every combination of these randomization values, e.g. object_size_z=0.04,0.06 "
        "table_friction=0.1,0.3 (names: occluded_grasp_env.Randomization); the heatmap (--png) shows the "
        "first two axes, pooled over the rest",
    )
    grid_options.add_argument(
        "--record-envelope",
        action="store_true",
        help="store the grid's measured success in the checkpoint folder's manifest as the policy's grasp "
        "envelope, which the size selector reads (box extents only: object_size_x/y/z)",
    )
    grid_options.add_argument(
        "--min-success",
        type=float,
        default=DEFAULT_MIN_SUCCESS,
        help="with --record-envelope: the success a cell needs to count as graspable",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    if args.grid is not None and (args.goals is not None or args.video is not None):
        parser.error("--grid runs one evaluation per cell: not with --goals or --video")
    if args.record_envelope and args.grid is None:
        parser.error("--record-envelope stores a grid's result: give --grid too")
    if args.record_envelope and not Path(args.policy).is_dir():
        parser.error(f"--record-envelope writes into a checkpoint folder; {args.policy!r} is not one")
    if not 0.0 < args.min_success <= 1.0:
        parser.error(f"--min-success {args.min_success}: must be in (0, 1]")
    if args.grid is not None and (args.compare or args.labels):
        parser.error("--compare and --labels belong to a goal sweep (--goals), not to --grid")
    if not isinstance(args.env_kwargs, dict):
        parser.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    if args.goals is None and args.grid is None and (args.png or args.compare or args.labels):
        parser.error("--png, --compare and --labels belong to a goal sweep: give --goals (or --grid) too")
    if args.goals is not None and args.video is not None:
        parser.error("--video records one evaluation; a goal sweep (--goals) runs one per goal")
    if args.num_envs < 1:
        parser.error(f"--num-envs {args.num_envs}: must be >= 1")
    if args.num_envs > 1 and (args.video is not None or args.goals is not None):
        parser.error(
            "--num-envs > 1 is for a plain or a --grid evaluation (the vector env neither renders "
            "nor sweeps goals)"
        )
    _environment()
    try:
        if args.grid is not None:
            return _grid(args)
        if args.goals is not None:
            return _goal_sweep(args)
        return _evaluate(args)
    except (FileNotFoundError, ValueError, TypeError) as err:
        parser.error(str(err))


def _policy_and_env(args: argparse.Namespace) -> tuple[LoadedPolicy, str, dict[str, Any]]:
    """The policy, and the env it is evaluated on: its own unless ``--env-id``/``--env-kwargs`` say."""
    policy = load_policy(args.policy)
    return policy, args.env_id or policy.env_id, {**policy.env_kwargs, **args.env_kwargs}


def _evaluate(args: argparse.Namespace) -> int:
    policy, env_id, kwargs = _policy_and_env(args)
    results = run_episodes(
        policy.act,
        env_id,
        kwargs,
        args.episodes,
        lift=args.lift,
        video=args.video,
        camera=args.camera,
        num_envs=args.num_envs,
    )
    summary = summarize(results)
    low, high = summary.success_ci95
    print(f"policy {args.policy} on {env_id} {json.dumps(kwargs)}: {summary.episodes} episodes")
    print(f"success      {summary.success_rate:6.1%}  (95% CI {low:.1%}–{high:.1%})")
    print(f"final reward {summary.mean_final_reward:7.3f}")
    if summary.lift_rate is not None and summary.lift_ci95 is not None:
        lift_low, lift_high = summary.lift_ci95
        print(f"lift success {summary.lift_rate:6.1%}  (95% CI {lift_low:.1%}–{lift_high:.1%})")
    if summary.physics_errors:
        print(f"physics blow-ups {summary.physics_errors} (counted as failures)")
    if args.json is not None:
        payload: dict[str, Any] = {
            "policy": str(args.policy),
            "env_id": env_id,
            "env_kwargs": kwargs,
            "summary": summary.to_json(),
            "episodes": [dataclasses.asdict(r) for r in results],
        }
        write_json(args.json, payload)
    return 0


def _goal_sweep(args: argparse.Namespace) -> int:
    check_goals(args.goals)
    labels = args.labels or [args.policy, *(path.stem for path in args.compare)]
    check_labels(labels, 1 + len(args.compare))  # before the sweep's episodes, not after
    earlier = [read_json(path) for path in args.compare]
    policy, env_id, kwargs = _policy_and_env(args)
    rows = sweep(policy.act, env_id, kwargs, args.goals, args.episodes, lift=args.lift, log=print)
    result = {
        "policy": str(args.policy),
        "env_id": env_id,
        "env_kwargs": kwargs,
        "episodes_per_goal": args.episodes,
        "lift": args.lift,
        "goals": rows,
    }
    if args.json is not None:
        write_json(args.json, result)
    if args.png is not None:
        plot_sweeps([result, *earlier], labels, args.png)
    return 0


def _grid(args: argparse.Namespace) -> int:
    grid = Grid.parse(args.grid)  # before loading anything: a bad axis fails at once
    if args.record_envelope and any(name not in SIZE_AXES for name in grid.names):
        raise ValueError(
            f"--record-envelope: the grid varies {[n for n in grid.names if n not in SIZE_AXES]}; "
            f"a grasp envelope is measured over box extents only ({list(SIZE_AXES)})"
        )
    policy, env_id, kwargs = _policy_and_env(args)
    trained = policy_trained_ranges(policy)
    adr = policy.manifest.get("train_config", {}).get("adr", "none")
    if args.record_envelope and trained is None:
        raise ValueError(
            f"--record-envelope: {args.policy} was trained with adr={adr!r}, and its manifest does not "
            "record the ranges ADR reached (adr_ranges), so the extents off the grid are unknown"
        )
    rows = evaluate_grid(
        policy.act,
        env_id,
        kwargs,
        grid,
        args.episodes,
        trained=trained,
        lift=args.lift,
        num_envs=args.num_envs,
        log=print,
    )
    result = {
        "policy": str(args.policy),
        "env_id": env_id,
        "env_kwargs": kwargs,
        "episodes_per_cell": args.episodes,
        "first_seed": EVAL_SEED_BASE,
        "lift": args.lift,
        "axes": list(grid.names),
        "trained_ranges": None if trained is None else {name: list(trained[name]) for name in grid.names},
        "cells": rows,
    }
    if args.json is not None:
        write_json(args.json, result)
    if args.png is not None:
        plot_grid(result, args.png, title=Path(args.policy).name)
    if args.record_envelope:
        assert trained is not None
        envelope = GraspEnvelope.from_grid(result, trained, args.min_success)
        record_envelope(Path(args.policy), envelope)
        print(f"recorded the grasp envelope in {Path(args.policy) / 'manifest.json'}")
    return 0


def plot_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="occluded-grasp-plot",
        description="Plot training curves of one or more run folders to a PNG.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (as written by occluded-grasp-train)")
    parser.add_argument("--out", type=Path, default=Path("curves.png"), help="PNG file to write")
    args = parser.parse_args(argv)
    if args.out.suffix.lower() != ".png":
        parser.error(f"--out {args.out}: must end in .png")
    try:
        plot_runs(args.runs, args.out)
    except FileNotFoundError as err:
        parser.error(str(err))
    print(f"wrote {args.out}")
    return 0


def sweep_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="occluded-grasp-sweep",
        description="Run one occluded-grasp-train recipe over several seeds, resumably, and summarise it "
        "(summary.json with steps to 90 % per seed and their IQM; curves.png). Everything after -- "
        "goes to occluded-grasp-train.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--out", type=Path, required=True, help="sweep folder: OUT/seed-<s>/ per run")
    parser.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 0,2,7")
    parser.add_argument("--parallel", type=int, default=1, help="runs at a time (local processes)")
    parser.add_argument(
        "--ray-address",
        default="",
        help="run each seed as a Ray task instead (the ray extra): local (start Ray here), auto (the "
        "cluster on this machine) or HOST:PORT; as many run at once as the cluster has CPUs for",
    )
    parser.add_argument(
        "--ray-retries",
        type=int,
        default=3,
        help="with --ray-address: times a run whose worker was lost is retried from its checkpoint",
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="train nothing: summarise the runs as their last checkpoints left them (a sweep stopped early)",
    )
    parser.add_argument("train_args", nargs=argparse.REMAINDER, help="-- then occluded-grasp-train options")
    args = parser.parse_args(argv)
    train_args = args.train_args[1:] if args.train_args[:1] == ["--"] else args.train_args
    _environment()
    try:
        seeds = parse_seeds(args.seeds)
        if args.ray_address:
            check_ray_address(args.ray_address)
            if args.parallel != 1:
                raise ValueError(
                    f"--parallel {args.parallel} is for local runs; with --ray-address the cluster's "
                    "free CPUs decide how many run at once"
                )
        summary = run_sweep(
            args.out,
            seeds,
            train_args,
            parallel=args.parallel,
            train=not args.report_only,
            ray_address=args.ray_address,
            ray_retries=args.ray_retries,
        )
    except (ValueError, ImportError) as err:
        parser.error(str(err))
    except RuntimeError as err:
        print(f"occluded-grasp-sweep: {err}", file=sys.stderr)
        return 1
    print(
        f"{summary['reached_90']} of {summary['runs']} runs reached 90 %; IQM of steps to 90 %: "
        f"{summary['steps_to_90_iqm']:.0f} (95 % CI {summary['steps_to_90_iqm_ci95'][0]:.0f}–"
        f"{summary['steps_to_90_iqm_ci95'][1]:.0f}); wrote {args.out / 'summary.json'}"
    )
    return 0


def _dispatch(argv: list[str]) -> int:
    """``python -m occluded_grasp_agents.cli train|eval|plot|sweep ...`` (how the sweep starts runs)."""
    commands = {"train": train_main, "eval": eval_main, "plot": plot_main, "sweep": sweep_main}
    if not argv or argv[0] not in commands:
        print(f"usage: python -m occluded_grasp_agents.cli {{{','.join(commands)}}} ...", file=sys.stderr)
        return 2
    return commands[argv[0]](argv[1:])


if __name__ == "__main__":
    raise SystemExit(_dispatch(sys.argv[1:]))
