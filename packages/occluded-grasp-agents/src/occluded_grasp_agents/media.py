"""Videos and pictures of episodes, each file written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from occluded_grasp_agents.io import atomic_path

VIDEO_SUFFIXES = (".mp4", ".gif")


def write_video(path: Path, frames: list[np.ndarray], fps: int = 4) -> None:
    """MP4 or GIF by suffix."""
    import imageio.v3 as iio

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video {path}: the file name must end in one of {list(VIDEO_SUFFIXES)}")
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            iio.imwrite(tmp, np.stack(frames), duration=1000 / fps, loop=0, extension=".gif")
        else:
            iio.imwrite(tmp, np.stack(frames), fps=fps, extension=".mp4")


def write_png(path: Path, image: np.ndarray) -> None:
    """An RGB image as a PNG."""
    import imageio.v3 as iio

    with atomic_path(Path(path)) as tmp:
        iio.imwrite(tmp, image, extension=".png")
