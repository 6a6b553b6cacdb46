"""Both selectors over a Ground and a Side policy, on the three grasping situations.

The README's main job (``nox -s demo``). ``--ground`` and ``--side`` default to the pretrained
policies; pass a run's ``best_policy`` folder to try your own.

For each selector (``size``: the box's size decides; ``qvalue``: the critics decide) and each
scenario (ground-occluded, side-occluded, unoccluded box), it runs ``--episodes`` deterministic
episodes with grasp-and-lift at the end, prints the report's Table II/III layout (success, lift
success, how often the selector picked the right policy, final reward), renders the first
episode of each scenario under the size selector, and writes, each file atomically:

* ``OUT/<scenario>.mp4``: the rendered episode, captioned with the chosen policy;
* ``OUT/montage.png``: first, middle and last frame of each of those episodes;
* ``OUT/results.json``: every summary and every episode.

    python scripts/selector_demo.py [--ground ground] [--side side] [--out out/selector-demo] [--episodes 10]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np
from _demo_options import add_video_arguments, atomic_path, check_video_arguments

SELECTORS = ("size", "qvalue")
SCENARIOS = ("ground", "side", "none")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("out/selector-demo"), help="output folder")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per scenario and selector")
    parser.add_argument(
        "--ground", default="ground", help="ground policy: checkpoint folder or pretrained name"
    )
    parser.add_argument(
        "--side", default="side", help="top-grasp policy: checkpoint folder or pretrained name"
    )
    from policy_selector.calibration import CALIBRATION_HELP

    parser.add_argument("--calibration", default="auto", metavar="DIR|auto|none", help=CALIBRATION_HELP)
    add_video_arguments(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    check_video_arguments(parser, args)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from occluded_grasp_agents.io import write_json
    from policy_selector import SelectorPolicy
    from policy_selector.calibration import describe_calibration, resolve_calibration
    from policy_selector.evaluate import format_table, run_scenario, summarize_scenario

    sources = {"ground": args.ground, "side": args.side}
    try:
        calibration = resolve_calibration(args.calibration, sources)
    except FileNotFoundError as err:
        parser.error(str(err))
    print(f"critics for the Q-value rule: {describe_calibration(calibration)}")

    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    payload: dict[str, Any] = {
        "policies": sources,
        "calibration": describe_calibration(calibration),
        "selectors": {},
    }
    stills: list[np.ndarray] = []
    for selector in SELECTORS:
        try:
            policy = SelectorPolicy.from_checkpoints(selector, sources, calibration=calibration)
        except (FileNotFoundError, ValueError) as err:
            parser.error(str(err))
        summaries, episodes = [], {}
        for scenario in SCENARIOS:
            record = selector == SELECTORS[0]
            frames: list[np.ndarray] = []
            video = args.out / f"{scenario}.mp4" if record else None
            results = run_scenario(
                policy,
                scenario,
                args.episodes,
                lift=True,
                video=video,
                camera=args.camera,
                size=args.size,
                video_episodes=1,
                frames=frames,
            )
            if record:
                stills.append(np.concatenate([frames[0], frames[len(frames) // 2], frames[-1]], axis=1))
            summaries.append(summarize_scenario(scenario, results))
            episodes[scenario] = [asdict(r) for r in results]
        print(format_table(selector, summaries))
        payload["selectors"][selector] = {
            "summaries": [s.to_json() for s in summaries],
            "episodes": episodes,
        }

    montage = args.out / "montage.png"
    with atomic_path(montage) as tmp:
        iio.imwrite(tmp, np.concatenate(stills, axis=0), extension=".png")
    results_path = args.out / "results.json"
    write_json(results_path, payload)
    seconds = time.perf_counter() - start
    print(f"wrote {', '.join(f'{s}.mp4' for s in SCENARIOS)}, {montage} and {results_path} ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
