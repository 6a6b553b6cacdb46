"""``policy-selector evaluate|calibrate``: run a selector per scenario; re-fit critics for it."""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from policy_selector.selector_policy import SELECTORS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="policy-selector", description="Choose, per episode, which occluded-grasping policy runs."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    evaluate = commands.add_parser(
        "evaluate",
        help="success, lift success, selection accuracy and final reward per scenario",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    from policy_selector.evaluate import SCENARIOS

    evaluate.add_argument("--selector", choices=SELECTORS, default="size", help="the selection rule")
    evaluate.add_argument(
        "--scenario", nargs="+", choices=list(SCENARIOS), default=list(SCENARIOS), help="scenarios to run"
    )
    evaluate.add_argument(
        "--episodes", type=int, default=100, help="episodes per scenario (seeds 1000000 + i)"
    )
    evaluate.add_argument("--lift", action="store_true", help="grasp and lift after the last step")
    evaluate.add_argument(
        "--ground", default="ground", help="ground policy: checkpoint folder or pretrained name"
    )
    evaluate.add_argument(
        "--side", default="side", help="top-grasp policy: checkpoint folder or pretrained name"
    )
    evaluate.add_argument(
        "--env-kwargs",
        type=json.loads,
        default={},
        help='JSON object merged over the policies\' env arguments, e.g. \'{"physics": "reference"}\'',
    )
    evaluate.add_argument("--video", type=Path, metavar="DIR", help="write DIR/<scenario>.mp4")
    evaluate.add_argument("--json", type=Path, metavar="FILE", help="write summaries and every episode here")
    from policy_selector.calibration import CALIBRATION_HELP

    evaluate.add_argument("--calibration", default="auto", metavar="DIR|auto|none", help=CALIBRATION_HELP)
    calibrate = commands.add_parser(
        "calibrate",
        help="re-fit each policy's critics on every scenario (for the Q-value rule)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    from policy_selector.calibration import CALIBRATION_SCENARIOS, CALIBRATION_SEED_BASE

    calibrate.add_argument("--out", type=Path, required=True, help="write OUT/<policy>/ here")
    calibrate.add_argument("--ground", default="ground", help="ground policy: folder or pretrained name")
    calibrate.add_argument("--side", default="side", help="top-grasp policy: folder or pretrained name")
    calibrate.add_argument(
        "--scenario",
        nargs="+",
        choices=[s for s in SCENARIOS if s != "mixed"],
        default=list(CALIBRATION_SCENARIOS),
        help="scenarios whose rollouts the critics are fitted on",
    )
    calibrate.add_argument(
        "--episodes",
        type=int,
        default=100,
        help=f"rollouts per policy and scenario (seeds {CALIBRATION_SEED_BASE} + i)",
    )
    calibrate.add_argument("--updates", type=int, default=20_000, help="critic gradient steps per policy")
    calibrate.add_argument("--seed", type=int, default=0, help="torch seed of the fit")
    calibrate.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.command == "calibrate":
        return _calibrate(calibrate, args)
    if args.episodes < 1:
        evaluate.error(f"--episodes {args.episodes}: must be >= 1")
    if not isinstance(args.env_kwargs, dict):
        evaluate.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    from policy_selector.calibration import describe_calibration, resolve_calibration
    from policy_selector.evaluate import format_table, run_scenario, summarize_scenario
    from policy_selector.selector_policy import SelectorPolicy

    try:
        sources = {"ground": args.ground, "side": args.side}
        calibration = resolve_calibration(args.calibration, sources)
        print(f"critics: {describe_calibration(calibration)}")
        policy = SelectorPolicy.from_checkpoints(args.selector, sources, calibration=calibration)
        summaries, episodes = [], {}
        for scenario in args.scenario:
            video = args.video / f"{scenario}.mp4" if args.video is not None else None
            results = run_scenario(
                policy, scenario, args.episodes, lift=args.lift, video=video, env_kwargs=args.env_kwargs
            )
            summaries.append(summarize_scenario(scenario, results))
            episodes[scenario] = [asdict(r) for r in results]
    except (FileNotFoundError, ValueError) as err:
        evaluate.error(str(err))
    print(format_table(args.selector, summaries))
    if args.json is not None:
        from occluded_grasp_agents.io import write_json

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


def _calibrate(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    import torch

    from occluded_grasp_agents import load_policy
    from occluded_grasp_agents.fqe import FQEConfig
    from policy_selector.calibration import calibrate, save_calibration

    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        config = FQEConfig(updates=args.updates, seed=args.seed)
        policies = {"ground": load_policy(args.ground), "side": load_policy(args.side)}
        records = calibrate(
            policies, scenarios=args.scenario, episodes=args.episodes, config=config, log=print
        )
    except (FileNotFoundError, ValueError) as err:
        parser.error(str(err))
    for record in records.values():
        record["sources"] = {"ground": str(args.ground), "side": str(args.side)}
    save_calibration(args.out, records)
    print(f"wrote {', '.join(str(args.out / name) for name in records)}")
    return 0
