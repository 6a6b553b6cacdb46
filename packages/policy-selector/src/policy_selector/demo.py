"""The project's main job: both selectors over a Ground and a Side policy on three situations.

For each selector (``size``: the box's size decides; ``qvalue``: the critics decide) and each
scenario (ground-occluded, side-occluded, unoccluded box) it runs deterministic episodes with
grasp-and-lift at the end, prints the DeepRob report's Table II/III layout, renders the first
episode of each scenario under the first selector, and writes, each file atomically:

* ``OUT/<scenario>.mp4``: the rendered episode, captioned with the chosen policy;
* ``OUT/<scenario>.gif``: the same frames as an animation a web page shows inline (the docs'
  animations are these files);
* ``OUT/montage.png``: first, middle and last frame of each of those episodes;
* ``OUT/results.json``: every summary and every episode.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, Final

import numpy as np

from occluded_grasp_agents.io import write_json
from occluded_grasp_agents.media import write_png, write_video
from policy_selector.calibration import describe_calibration
from policy_selector.evaluate import format_table, run_scenario, summarize_scenario
from policy_selector.loading import from_checkpoints

#: The selectors the demo compares, the first one rendered.
DEMO_SELECTORS: Final = ("size", "qvalue")
#: The DeepRob report's three situations.
DEMO_SCENARIOS: Final = ("ground", "side", "none")


def run_demo(
    out: Path,
    *,
    sources: Mapping[str, str | Path],
    calibration: Path | None,
    episodes: int = 10,
    camera: str = "sideview",
    size: int = 352,
    selectors: Sequence[str] = DEMO_SELECTORS,
    scenarios: Sequence[str] = DEMO_SCENARIOS,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the demo into ``out``; returns what ``OUT/results.json`` holds."""
    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be >= 1")
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    payload: dict[str, Any] = {
        "policies": {name: str(source) for name, source in sources.items()},
        "calibration": describe_calibration(calibration),
        "selectors": {},
    }
    stills: list[np.ndarray] = []
    for selector in selectors:
        policy = from_checkpoints(selector, sources, calibration=calibration)
        record = selector == selectors[0]
        summaries, results_by_scenario = [], {}
        for scenario in scenarios:
            frames: list[np.ndarray] = []
            results = run_scenario(
                policy,
                scenario,
                episodes,
                lift=True,
                video=out / f"{scenario}.mp4" if record else None,
                camera=camera,
                size=size,
                video_episodes=1,
                frames=frames,
            )
            if record:
                write_video(out / f"{scenario}.gif", frames)
                stills.append(np.concatenate([frames[0], frames[len(frames) // 2], frames[-1]], axis=1))
            summaries.append(summarize_scenario(scenario, results))
            results_by_scenario[scenario] = [asdict(r) for r in results]
        log(format_table(selector, summaries))
        payload["selectors"][selector] = {
            "summaries": [s.to_json() for s in summaries],
            "episodes": results_by_scenario,
        }
    montage = out / "montage.png"
    write_png(montage, np.concatenate(stills, axis=0))
    results_path = out / "results.json"
    write_json(results_path, payload)
    seconds = time.perf_counter() - start
    videos = ", ".join(f"{s}.mp4/.gif" for s in scenarios)
    log(f"wrote {videos}, {montage} and {results_path} ({seconds:.0f} s)")
    return payload
