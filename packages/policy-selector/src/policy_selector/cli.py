"""``policy-selector evaluate``: a selector over the pretrained (or given) policies, per scenario."""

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
    args = parser.parse_args(argv)
    if args.episodes < 1:
        evaluate.error(f"--episodes {args.episodes}: must be >= 1")
    if not isinstance(args.env_kwargs, dict):
        evaluate.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from policy_selector.evaluate import format_table, run_scenario, summarize_scenario
    from policy_selector.selector_policy import SelectorPolicy

    try:
        policy = SelectorPolicy.from_checkpoints(args.selector, {"ground": args.ground, "side": args.side})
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
            "policies": {"ground": str(args.ground), "side": str(args.side)},
            "env_kwargs": args.env_kwargs,
            "lift": args.lift,
            "summaries": [s.to_json() for s in summaries],
            "episodes": episodes,
        }
        write_json(args.json, payload)
    return 0
