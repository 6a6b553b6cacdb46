"""Command lines: ``occluded-grasp-train``, ``occluded-grasp-eval``, ``occluded-grasp-plot``."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from occluded_grasp_agents.config import TrainConfig, add_config_arguments, config_from_args, load_json


def _environment() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


def train_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="occluded-grasp-train",
        description="Train a SAC + HER (+ ADR) policy on an occluded-grasp env, resumably.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--out", type=Path, help="run folder (config, logs, state/, policy/)")
    parser.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the run in DIR from its last checkpoint (its config is reused; "
        "only --total-steps may change)",
    )
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    _environment()
    from occluded_grasp_agents.trainer import Trainer, describe

    if args.resume is not None:
        if args.out is not None and args.out != args.resume:
            parser.error(f"--out {args.out} and --resume {args.resume} name different folders")
        saved = args.resume / "config.json"
        if not saved.is_file():
            parser.error(f"--resume {args.resume}: no config.json there (not a run folder)")
        values = load_json(saved)
        if "--total-steps" in (argv if argv is not None else sys.argv[1:]):
            values["total_steps"] = args.total_steps
        config, out = TrainConfig.from_json(values), args.resume
    else:
        if args.out is None:
            parser.error("--out DIR is required (or --resume DIR)")
        if (args.out / "state").exists():
            parser.error(f"--out {args.out} already holds a run; use --resume {args.out} or another folder")
        config, out = config_from_args(args), args.out
        if config.warm_start and not (Path(config.warm_start) / "state" / "trainer.json").is_file():
            parser.error(f"--warm-start {config.warm_start}: no training state there (not a run folder)")
    try:
        config.validate()
        if config.adr != "none":
            from occluded_grasp_agents.adr import load_adr_config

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
        description="Evaluate a policy checkpoint (folder) or pretrained policy (name) deterministically.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("policy", help="checkpoint folder or pretrained policy name")
    parser.add_argument("--episodes", type=int, default=100, help="episodes (seeds 1000000 + i)")
    parser.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    parser.add_argument("--env-id", help="evaluate on this env instead of the one trained on")
    parser.add_argument(
        "--env-kwargs",
        type=json.loads,
        default={},
        help='JSON object merged over the trained env arguments, e.g. \'{"physics": "reference"}\'',
    )
    parser.add_argument("--json", type=Path, help="write the summary and every episode here")
    parser.add_argument("--video", type=Path, help="write all episodes to this .mp4 or .gif")
    parser.add_argument("--camera", default="sideview", help="camera of the video")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    if not isinstance(args.env_kwargs, dict):
        parser.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    _environment()
    from occluded_grasp_agents.evaluate import run_episodes, summarize
    from occluded_grasp_agents.policy import load_policy

    try:
        policy = load_policy(args.policy)
        env_id = args.env_id or policy.env_id
        kwargs = {**policy.env_kwargs, **args.env_kwargs}
        results = run_episodes(
            policy.act, env_id, kwargs, args.episodes, lift=args.lift, video=args.video, camera=args.camera
        )
    except (FileNotFoundError, ValueError, TypeError) as err:
        parser.error(str(err))
    summary = summarize(results)
    low, high = summary.success_ci95
    print(f"policy {args.policy} on {env_id} {json.dumps(kwargs)}: {summary.episodes} episodes")
    print(f"success      {summary.success_rate:6.1%}  (95% CI {low:.1%}–{high:.1%})")
    print(f"final reward {summary.mean_final_reward:7.3f}")
    if summary.lift_rate is not None and summary.lift_ci95 is not None:
        lift_low, lift_high = summary.lift_ci95
        print(f"lift success {summary.lift_rate:6.1%}  (95% CI {lift_low:.1%}–{lift_high:.1%})")
    if args.json is not None:
        from dataclasses import asdict

        from occluded_grasp_agents.io import write_json

        payload: dict[str, Any] = {
            "policy": str(args.policy),
            "env_id": env_id,
            "env_kwargs": kwargs,
            "summary": summary.to_json(),
            "episodes": [asdict(r) for r in results],
        }
        write_json(args.json, payload)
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
    from occluded_grasp_agents.plot import plot_runs

    try:
        plot_runs(args.runs, args.out)
    except FileNotFoundError as err:
        parser.error(str(err))
    print(f"wrote {args.out}")
    return 0
