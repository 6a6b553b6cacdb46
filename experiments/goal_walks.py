"""Where the walked goal states of the start-state curriculum begin: hand to grasp, box tilt.

    python experiments/goal_walks.py [--goal-states 8] [--walks 3] [--max-steps 5 10 20]

For each ``--max-steps`` K, makes the states ``--restart-goal-walks W --restart-goal-walk-steps K``
adds to the goal cell (``goal_states.walked_goal_snapshots``) and restarts an episode from each:
the distance from the grip site to the goal grasp, the rotation to it, the box's tilt, and how
many still count as a success.
"""

from __future__ import annotations

import argparse
import math

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_env.curriculum import box_tilt
from occluded_grasp_env.goal_states import ground_goal_snapshots, walked_goal_snapshots


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env-id", default="OccludedGrasp-Ground-v1")
    parser.add_argument("--goal-states", type=int, default=8)
    parser.add_argument("--walks", type=int, default=3)
    parser.add_argument("--max-steps", type=int, nargs="+", default=[5, 10, 20])
    args = parser.parse_args()
    env = gymnasium.make(args.env_id)
    scene = env.unwrapped
    goals = ground_goal_snapshots(scene, args.goal_states)  # type: ignore[arg-type]
    print(
        "max steps | states | cm to the grasp (median, 10-90 %) | degrees off | box tilt ° (median)"
        " | successes"
    )
    print("--- | --- | --- | --- | --- | ---")
    for steps in args.max_steps:
        walked = walked_goal_snapshots(scene, goals, args.walks, steps)  # type: ignore[arg-type]
        infos = [env.reset(options={"start_from": snapshot})[1] for snapshot, _ in walked]
        cm = np.array([float(i["pos_diff_cm"]) for i in infos])
        deg = np.array([float(i["rot_diff_deg"]) for i in infos])
        tilt = np.array([math.degrees(box_tilt(np.asarray(i["object_pose"]))) for i in infos])
        wins = sum(bool(i["is_success"]) for i in infos)
        low, mid, high = np.percentile(cm, [10, 50, 90])
        print(
            f"{steps} | {len(walked)} | {mid:.1f} ({low:.1f}-{high:.1f}) | {np.median(deg):.0f} | "
            f"{np.median(tilt):.0f} | {wins} of {len(walked)}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
