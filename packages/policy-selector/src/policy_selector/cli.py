"""``policy-selector demo|evaluate|grid|calibrate``: the main job; a selector per scenario; the
selectors over a grid of boxes; re-fit critics."""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.fqe import FQEConfig
from occluded_grasp_agents.grid import Grid
from occluded_grasp_agents.io import write_json
from occluded_grasp_env import CAMERAS
from policy_selector.calibration import (
    CALIBRATION_HELP,
    CALIBRATION_SCENARIOS,
    CALIBRATION_SEED_BASE,
    calibrate,
    describe_calibration,
    resolve_calibration,
    save_calibration,
)
from policy_selector.demo import run_demo
from policy_selector.evaluate import format_table, run_scenario, summarize_scenario
from policy_selector.grid import evaluate_selectors_on_grid, format_grid_table, plot_selector_grid
from policy_selector.loading import from_checkpoints, load_candidates
from policy_selector.scenarios import SCENARIOS, SINGLE_TYPE_SCENARIOS
from policy_selector.selectors import SELECTORS


def _add_policy_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ground", default="ground", help="ground policy: checkpoint folder or pretrained name"
    )
    parser.add_argument(
        "--side", default="side", help="top-grasp policy: checkpoint folder or pretrained name"
    )


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = argparse.ArgumentParser(
        prog="policy-selector", description="Choose, per episode, which occluded-grasping policy runs."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    defaults = argparse.ArgumentDefaultsHelpFormatter

    demo = commands.add_parser(
        "demo",
        help="both selectors on the three situations: tables, videos, montage",
        formatter_class=defaults,
    )
    demo.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    demo.add_argument("--episodes", type=int, default=10, help="episodes per scenario and selector")
    _add_policy_arguments(demo)
    demo.add_argument("--calibration", default="auto", metavar="DIR|auto|none", help=CALIBRATION_HELP)
    demo.add_argument("--camera", default="sideview", choices=CAMERAS, help="the videos' camera")
    demo.add_argument("--size", type=int, default=352, help="video frame side in pixels (a multiple of 16)")

    evaluate = commands.add_parser(
        "evaluate",
        help="success, lift success, selection accuracy and final reward per scenario",
        formatter_class=defaults,
    )
    evaluate.add_argument("--selector", choices=list(SELECTORS), default="size", help="the selection rule")
    evaluate.add_argument(
        "--scenario", nargs="+", choices=list(SCENARIOS), default=list(SCENARIOS), help="scenarios to run"
    )
    evaluate.add_argument(
        "--episodes", type=int, default=100, help="episodes per scenario (seeds 1000000 + i)"
    )
    evaluate.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    _add_policy_arguments(evaluate)
    evaluate.add_argument(
        "--env-kwargs",
        type=json.loads,
        default={},
        help='JSON object merged over the policies\' env arguments, e.g. \'{"physics": "reference"}\'',
    )
    evaluate.add_argument("--video", type=Path, metavar="DIR", help="write DIR/<scenario>.mp4")
    evaluate.add_argument(
        "--num-envs",
        type=int,
        default=1,
        help="episodes at a time in the batched vector env (the same episodes; not with --video)",
    )
    evaluate.add_argument("--json", type=Path, metavar="FILE", help="write summaries and every episode here")
    evaluate.add_argument("--calibration", default="auto", metavar="DIR|auto|none", help=CALIBRATION_HELP)

    grid = commands.add_parser(
        "grid",
        help="the selectors and each policy alone over a grid of boxes and physics, in one scenario",
        formatter_class=defaults,
    )
    grid.add_argument("--scenario", choices=list(SCENARIOS), required=True, help="the scenario to run")
    grid.add_argument(
        "--grid",
        nargs="+",
        metavar="NAME=V1,V2",
        required=True,
        help="every combination of these randomization values, e.g. object_size_z=0.04,0.06 "
        "(names: occluded_grasp_env.Randomization); the heatmaps (--png) show the first two axes",
    )
    grid.add_argument(
        "--selector",
        nargs="+",
        choices=list(SELECTORS),
        default=["size", "qvalue"],
        help="the rules to compare",
    )
    grid.add_argument(
        "--episodes", type=int, default=20, help="episodes per cell and rule (seeds 1000000 + i)"
    )
    grid.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    _add_policy_arguments(grid)
    grid.add_argument(
        "--env-kwargs", type=json.loads, default={}, help="JSON object merged over the env arguments"
    )
    grid.add_argument("--num-envs", type=int, default=1, help="episodes at a time in the batched vector env")
    grid.add_argument("--json", type=Path, metavar="FILE", help="write every cell's summaries here")
    grid.add_argument("--png", type=Path, metavar="FILE", help="one heatmap per rule and of the best of both")
    grid.add_argument("--calibration", default="auto", metavar="DIR|auto|none", help=CALIBRATION_HELP)

    fit = commands.add_parser(
        "calibrate",
        help="re-fit each policy's critics on every scenario (for the Q-value rule)",
        formatter_class=defaults,
    )
    fit.add_argument("--out", type=Path, required=True, help="write OUT/<policy>/ here")
    _add_policy_arguments(fit)
    fit.add_argument(
        "--scenario",
        nargs="+",
        choices=list(SINGLE_TYPE_SCENARIOS),
        default=list(CALIBRATION_SCENARIOS),
        help="scenarios whose rollouts the critics are fitted on",
    )
    fit.add_argument(
        "--episodes",
        type=int,
        default=100,
        help=f"rollouts per policy and scenario (seeds {CALIBRATION_SEED_BASE} + i)",
    )
    fit.add_argument("--updates", type=int, default=20_000, help="critic gradient steps per policy")
    fit.add_argument(
        "--gamma",
        type=float,
        default=None,
        help="the one discount every policy is fitted at (default: the policies' training γ, "
        "which must then agree)",
    )
    fit.add_argument("--seed", type=int, default=0, help="torch seed of the fit")
    fit.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    return parser, {"demo": demo, "evaluate": evaluate, "grid": grid, "calibrate": fit}


def main(argv: list[str] | None = None) -> int:
    parser, subcommands = build_parser()
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    sub = subcommands[args.command]
    if args.episodes < 1:
        sub.error(f"--episodes {args.episodes}: must be >= 1")
    try:
        if args.command == "demo":
            return _demo(sub, args)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "grid":
            return _grid(sub, args)
        return _evaluate(sub, args)
    except (FileNotFoundError, ValueError) as err:
        sub.error(str(err))


def _demo(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    if args.size % 16 or not 64 <= args.size <= 1280:
        parser.error(f"--size {args.size}: must be a multiple of 16 within [64, 1280]")
    sources = {"ground": args.ground, "side": args.side}
    calibration = resolve_calibration(args.calibration, sources)
    print(f"critics for the Q-value rule: {describe_calibration(calibration)}")
    run_demo(
        args.out,
        sources=sources,
        calibration=calibration,
        episodes=args.episodes,
        camera=args.camera,
        size=args.size,
    )
    return 0


def _check_env_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``--env-kwargs`` and ``--num-envs``, shared by ``evaluate`` and ``grid``."""
    if not isinstance(args.env_kwargs, dict):
        parser.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    if args.num_envs < 1:
        parser.error(f"--num-envs {args.num_envs}: must be >= 1")


def _sources_and_calibration(args: argparse.Namespace) -> tuple[dict[str, str], Path | None]:
    """The pair's sources and the critics the Q-value rule will read (printed)."""
    sources = {"ground": args.ground, "side": args.side}
    calibration = resolve_calibration(args.calibration, sources)
    print(f"critics: {describe_calibration(calibration)}")
    return sources, calibration


def _evaluate(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _check_env_options(parser, args)
    if args.num_envs > 1 and args.video is not None:
        parser.error("--num-envs > 1 cannot record --video (the vector env does not render)")
    sources, calibration = _sources_and_calibration(args)
    policy = from_checkpoints(args.selector, sources, calibration=calibration)
    summaries, episodes = [], {}
    for scenario in args.scenario:
        video = args.video / f"{scenario}.mp4" if args.video is not None else None
        results = run_scenario(
            policy,
            scenario,
            args.episodes,
            lift=args.lift,
            video=video,
            env_kwargs=args.env_kwargs,
            num_envs=args.num_envs,
        )
        summaries.append(summarize_scenario(scenario, results))
        episodes[scenario] = [asdict(r) for r in results]
    print(format_table(args.selector, summaries))
    if args.json is not None:
        payload: dict[str, Any] = {
            "selector": args.selector,
            "policies": sources,
            "calibration": describe_calibration(calibration),
            "env_kwargs": args.env_kwargs,
            "lift": args.lift,
            "summaries": [s.to_json() for s in summaries],
            "episodes": episodes,
        }
        write_json(args.json, payload)
    return 0


def _grid(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _check_env_options(parser, args)
    grid = Grid.parse(args.grid)
    sources, calibration = _sources_and_calibration(args)
    policies = load_candidates(sources, calibration=calibration)
    result = evaluate_selectors_on_grid(
        policies,
        args.selector,
        args.scenario,
        grid,
        args.episodes,
        lift=args.lift,
        num_envs=args.num_envs,
        env_kwargs=args.env_kwargs,
        log=print,
    )
    result = {"policies": sources, "calibration": describe_calibration(calibration), **result}
    print(format_grid_table(result))
    if args.json is not None:
        write_json(args.json, result)
    if args.png is not None:
        plot_selector_grid(result, args.png)
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    config = FQEConfig(updates=args.updates, seed=args.seed, gamma=args.gamma)
    policies = {"ground": load_policy(args.ground), "side": load_policy(args.side)}
    records = calibrate(policies, scenarios=args.scenario, episodes=args.episodes, config=config, log=print)
    for record in records.values():
        record["sources"] = {"ground": str(args.ground), "side": str(args.side)}
    save_calibration(args.out, records)
    print(f"wrote {', '.join(str(args.out / name) for name in records)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
