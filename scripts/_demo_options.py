"""What the scripts share: the demos' video options, and atomic file writes."""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import occluded_grasp_env


def add_video_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--camera", default="sideview", choices=occluded_grasp_env.CAMERAS)
    parser.add_argument(
        "--size", type=int, default=352, help="video frame height and width in pixels (a multiple of 16)"
    )


def check_video_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Video encoders want frame sides that are multiples of 16; the env renders 16–1280 px."""
    if args.size % 16 or not 64 <= args.size <= 1280:
        parser.error(f"--size {args.size}: must be a multiple of 16 within [64, 1280]")


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary sibling of ``path`` (same suffix, for the encoders) to write, renamed on success."""
    tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
