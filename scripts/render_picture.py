"""Render the README picture: the goal grasp of each task, blocked by the floor or the wall.

python scripts/render_picture.py docs/images/tasks.png
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import gymnasium
import numpy as np

import occluded_grasp_env  # noqa: F401  (registers the ids)
from occluded_grasp_agents.media import write_png


def main(out: Path) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    panels = []
    for name in ("Ground", "Side", "None"):
        env = gymnasium.make(
            f"OccludedGrasp-{name}-v1",
            render_mode="rgb_array",
            camera="sideview",
            width=480,
            height=360,
            joint_noise=0.0,
        )
        env.reset(seed=0)
        panels.append(np.asarray(env.render()))
        env.close()
    write_png(out, np.concatenate(panels, axis=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/images/tasks.png"))
