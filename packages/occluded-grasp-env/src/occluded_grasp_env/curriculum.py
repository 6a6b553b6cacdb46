"""A start-state curriculum: some episodes start from states earlier episodes reached.

Why: in the Ground task a learner has to tip the box past about 40° and catch it before any
episode succeeds, and a run that never gets there never sees a success to learn from. Restarting
part of the training episodes from the furthest states the learner's own episodes reached (the
idea of Go-Explore, Ecoffet et al. 2021, and of reverse curricula, Florensa et al. 2017) gives
those states as much practice as the start state, without demonstrations: every start state is
one the env's physics produced under the learner's actions.

States are archived by *cell*: the box's tilt (the angle between its z axis and the world's, in
``tilt_bin_deg`` bins) and, with ``shift_bins > 1``, how far it moved horizontally from where its
episode began (in ``shift_bin_m`` bins, the last bin open-ended). States with the box tipped past
``max_tilt_deg`` are not archived. A restart picks a cell uniformly among those visited other
than the start cell, so rarely reached states are restarted from as often as common ones, then
one of the cell's states. Each cell keeps at most ``per_cell`` states (reservoir sampling, so a
cell's states are a uniform sample of its visits).

``goal_states=N`` seeds the archive with N states in which the goal grasp is already held
(``goal_states.goal_snapshots``: on Ground a box placed leaning on the wall, on Side and None a
box slid away from it; the arm at its goal grasp by inverse kinematics, settled by the env's
physics; no actions are given). They form one
more cell, ``GOAL_CELL``, so restarts begin at the solved state and spread backwards over the
states the learner reaches from there, a reverse curriculum (Florensa et al. 2017). By default
the goal cell is drawn like any other; ``goal_share=S`` draws it for a fraction S of the
restarts instead, however many cells the learner has visited. ``goal_walks=W`` adds to the goal
cell W states per goal state a few random actions away from it
(``goal_states.walked_goal_snapshots``, at most ``goal_walk_steps`` actions), so that the hand
starts off the grasp and has to return to it.

A Side box slides rather than tips, so on Side the cells need ``shift_bins > 1`` for the
learner's own states to be archived (with tilt cells alone they all fall in the start cell).
The defaults (tilt only, up to 90°) come from a screen on the Ground task: with shift cells and
no tilt limit an early learner's archive filled with boxes shoved 10 cm away or flipped over
(108 cells after 20k steps), and half the training episodes started from them.

Evaluation never uses this wrapper: it measures the task from its real start.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode

from occluded_grasp_env.env import OccludedGraspEnv
from occluded_grasp_env.goal_states import goal_snapshots, walked_goal_snapshots
from occluded_grasp_env.rotations import FloatArray
from occluded_grasp_env.snapshots import EpisodeSnapshot
from occluded_grasp_env.vector import OccludedGraspVectorEnv

Cell = tuple[int, int]
#: The cell of a box that lies as it started.
START_CELL: Cell = (0, 0)
#: The cell of the seeded goal states (no box pose maps to it).
GOAL_CELL: Cell = (-1, 0)


class StartStateArchive:
    """The archive behind the start-state curriculum: states by cell, the choice of restarts,
    and their random stream. One archive may collect the states of many worlds (the vector
    env's curriculum, ``VectorRestartFromVisited``); see the module docstring for the cells."""

    def __init__(
        self,
        scene: OccludedGraspEnv,
        restart_prob: float = 0.5,
        *,
        per_cell: int = 64,
        tilt_bin_deg: float = 10.0,
        shift_bin_m: float = 0.02,
        shift_bins: int = 1,
        max_tilt_deg: float = 90.0,
        goal_states: int = 0,
        goal_share: float | None = None,
        goal_walks: int = 0,
        goal_walk_steps: int = 10,
    ) -> None:
        if not (0.0 <= restart_prob < 1.0):
            raise ValueError(f"restart_prob={restart_prob!r} must be in [0, 1)")
        if per_cell < 1:
            raise ValueError(f"per_cell={per_cell!r} must be >= 1")
        if not (tilt_bin_deg > 0 and shift_bin_m > 0 and shift_bins >= 1):
            raise ValueError(
                f"tilt_bin_deg={tilt_bin_deg!r}, shift_bin_m={shift_bin_m!r} must be > 0 and "
                f"shift_bins={shift_bins!r} >= 1"
            )
        if not (0.0 < max_tilt_deg <= 180.0):
            raise ValueError(f"max_tilt_deg={max_tilt_deg!r} must be in (0, 180]")
        if goal_states < 0:
            raise ValueError(f"goal_states={goal_states!r} must be >= 0")
        if goal_share is not None and not (goal_states > 0 and 0.0 < goal_share <= 1.0):
            raise ValueError(f"goal_share={goal_share!r} must be in (0, 1] and needs goal_states > 0")
        if goal_walks < 0 or (goal_walks > 0 and goal_states == 0) or goal_walk_steps < 1:
            raise ValueError(
                f"goal_walks={goal_walks!r} must be >= 0 and needs goal_states > 0 (got {goal_states!r}); "
                f"goal_walk_steps={goal_walk_steps!r} must be >= 1"
            )
        self.restart_prob = float(restart_prob)
        self.per_cell = int(per_cell)
        self.tilt_bin = math.radians(tilt_bin_deg)
        self.shift_bin = float(shift_bin_m)
        self.shift_bins = int(shift_bins)
        self.max_tilt = math.radians(max_tilt_deg)
        self.goal_share = goal_share
        #: per cell: the archived snapshots, each with the box position its episode began at
        self.archive: dict[Cell, list[tuple[EpisodeSnapshot, FloatArray]]] = {}
        self.visits: dict[Cell, int] = {}
        self.rng = np.random.default_rng(0)
        if goal_states:
            goals = goal_snapshots(scene, goal_states)
            walked = walked_goal_snapshots(scene, goals, goal_walks, goal_walk_steps) if goal_walks else []
            self.archive[GOAL_CELL] = goals + walked
            self.visits[GOAL_CELL] = 0

    def cell(self, object_pose: FloatArray, origin: FloatArray) -> Cell | None:
        """The archive cell of a box pose (position, quaternion wxyz) whose episode began at
        ``origin``; None for a box tipped past ``max_tilt_deg``."""
        tilt = box_tilt(object_pose)
        if tilt > self.max_tilt:
            return None
        shift = float(np.linalg.norm(object_pose[:2] - origin[:2]))
        return int(tilt // self.tilt_bin), min(int(shift // self.shift_bin), self.shift_bins - 1)

    def record(self, env: OccludedGraspEnv, object_pose: FloatArray, origin: FloatArray) -> None:
        """Archive ``env``'s current state (its box at ``object_pose``, its episode begun at
        ``origin``), unless its cell is the start cell or none."""
        cell = self.cell(object_pose, origin)
        if cell is None or cell == START_CELL:
            return
        count = self.visits.get(cell, 0) + 1
        self.visits[cell] = count
        entries = self.archive.setdefault(cell, [])
        if len(entries) < self.per_cell:
            entries.append((env.snapshot(), origin.copy()))
        else:
            slot = int(self.rng.integers(count))
            if slot < self.per_cell:
                entries[slot] = (env.snapshot(), origin.copy())

    def choose(self) -> tuple[EpisodeSnapshot, FloatArray] | None:
        """A start for the next episode: an archived state and its origin, or None (the task's
        start) with probability ``1 - restart_prob``."""
        if not self.archive or self.rng.random() >= self.restart_prob:
            return None
        cells = sorted(self.archive)
        if self.goal_share is not None:
            others = [c for c in cells if c != GOAL_CELL]
            cells = [GOAL_CELL] if not others or self.rng.random() < self.goal_share else others
        entries = self.archive[cells[int(self.rng.integers(len(cells)))]]
        return entries[int(self.rng.integers(len(entries)))]

    def state_dict(self) -> dict[str, Any]:
        """JSON-able: the archive, the visit counts and the random stream."""
        return {
            "rng": self.rng.bit_generator.state,
            "cells": [
                {
                    "cell": list(cell),
                    "visits": self.visits[cell],
                    "states": [{"snapshot": s.to_json(), "origin": o.tolist()} for s, o in entries],
                }
                for cell, entries in sorted(self.archive.items())
            ],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
        self.archive, self.visits = {}, {}
        for item in state["cells"]:
            cell = (int(item["cell"][0]), int(item["cell"][1]))
            self.visits[cell] = int(item["visits"])
            self.archive[cell] = [
                (EpisodeSnapshot.from_json(s["snapshot"]), np.asarray(s["origin"], dtype=np.float64))
                for s in item["states"]
            ]


class _ArchiveAccess:
    """What the trainer reads of either curriculum wrapper: its archive and checkpoint state."""

    states: StartStateArchive

    @property
    def archive(self) -> dict[Cell, list[tuple[EpisodeSnapshot, FloatArray]]]:
        return self.states.archive

    @property
    def visits(self) -> dict[Cell, int]:
        return self.states.visits

    def state_dict(self) -> dict[str, Any]:
        """JSON-able: the archive, the visit counts and the random stream."""
        return self.states.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.states.load_state_dict(state)


class RestartFromVisited(_ArchiveAccess, gymnasium.Wrapper[Any, Any, Any, Any]):
    """Start a fraction ``restart_prob`` of episodes from archived states of earlier episodes.

    The keywords are ``StartStateArchive``'s. ``info["restarted"]`` (reset and every step) says
    whether the episode began from a snapshot. ``enabled = False`` pauses restarts (e.g. for
    curriculum trials that must start fresh); recording goes on. ``state_dict()`` /
    ``load_state_dict()`` save and restore the archive and its random stream, so a resumed
    training run restarts from the same states.
    """

    def __init__(self, env: gymnasium.Env[Any, Any], restart_prob: float = 0.5, **archive: Any) -> None:
        super().__init__(env)
        scene = env.unwrapped
        if not isinstance(scene, OccludedGraspEnv):
            raise ValueError(
                f"RestartFromVisited needs an occluded-grasp env, got {type(env.unwrapped).__name__}"
            )
        self.states = StartStateArchive(scene, restart_prob, **archive)
        self.enabled = True
        self.restarted = False
        self._origin = np.zeros(3)

    def cell(self, object_pose: FloatArray, origin: FloatArray) -> Cell | None:
        return self.states.cell(object_pose, origin)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            # Its own stream, fixed by the reset seed: the env's stream stays what it would be.
            self.states.rng = np.random.default_rng((seed, 0x5EED))
        start = self.states.choose() if self.enabled and not (options or {}).get("start_from") else None
        if start is not None:
            snapshot, origin = start
            options = {**(options or {}), "start_from": snapshot}
        obs, info = self.env.reset(seed=seed, options=options)
        self.restarted = start is not None or bool((options or {}).get("start_from"))
        self._origin = origin if start is not None else np.array(info["object_pose"][:3], dtype=np.float64)
        info["restarted"] = np.bool_(self.restarted)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not info.get("physics_error", False):
            scene = self.env.unwrapped
            assert isinstance(scene, OccludedGraspEnv)
            self.states.record(scene, np.asarray(info["object_pose"], dtype=np.float64), self._origin)
        info["restarted"] = np.bool_(self.restarted)
        return obs, reward, terminated, truncated, info


class VectorRestartFromVisited(_ArchiveAccess, gymnasium.vector.VectorWrapper):
    """``RestartFromVisited`` for the batched vector env: one archive fed by every world's
    states, and each world that a masked ``reset`` starts afresh restarting from it with
    probability ``restart_prob``. The vector env must leave ended worlds to the caller
    (``autoreset_mode="disabled"``, what TorchRL's wrapper uses): a world reset inside ``step``
    could not be given its start. ``info["restarted"]`` holds each world's flag."""

    def __init__(self, env: gymnasium.vector.VectorEnv, restart_prob: float = 0.5, **archive: Any) -> None:
        super().__init__(env)
        vector = env.unwrapped
        if not isinstance(vector, OccludedGraspVectorEnv):
            raise ValueError(
                f"VectorRestartFromVisited needs the occluded-grasp vector env, got {type(vector).__name__}"
            )
        if vector.autoreset_mode != AutoresetMode.DISABLED:
            raise ValueError(
                f"VectorRestartFromVisited needs autoreset_mode=DISABLED, got {vector.autoreset_mode.name}"
            )
        self.worlds = vector.envs
        self.states = StartStateArchive(self.worlds[0], restart_prob, **archive)
        self.enabled = True
        self.restarted = np.zeros(self.num_envs, dtype=bool)
        self._origins = np.zeros((self.num_envs, 3))

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """The vector env's (TorchRL's wrapper reads it)."""
        return AutoresetMode.DISABLED

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        opts = dict(options or {})
        mask = np.asarray(opts.get("reset_mask", np.ones(self.num_envs, dtype=bool)), dtype=bool)
        if seed is not None:
            seeds = [seed] if isinstance(seed, int) else [s for s in seed if s is not None]
            self.states.rng = np.random.default_rng([*seeds, 0x5EED])
        given = opts.get("start_from")
        starts: list[tuple[EpisodeSnapshot, FloatArray] | None] = [None] * self.num_envs
        if self.enabled and given is None:
            for i in np.flatnonzero(mask):
                starts[int(i)] = self.states.choose()
            opts["start_from"] = [None if start is None else start[0] for start in starts]
        obs, info = self.env.reset(seed=seed, options=opts)  # type: ignore[arg-type]  # a list: a seed per world
        poses = np.asarray(info["object_pose"], dtype=np.float64)
        for i in np.flatnonzero(mask):
            start = starts[int(i)]
            self.restarted[i] = start is not None or given is not None
            self._origins[i] = poses[i, :3] if start is None else start[1]
        return obs, self._flagged(info)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        poses = np.asarray(info["object_pose"], dtype=np.float64)
        errors = info.get("physics_error", np.zeros(self.num_envs, dtype=bool))
        for i, world in enumerate(self.worlds):
            if not errors[i]:
                self.states.record(world, poses[i], self._origins[i])
        return obs, rewards, terminated, truncated, self._flagged(info)

    def _flagged(self, info: dict[str, Any]) -> dict[str, Any]:
        return {**info, "restarted": self.restarted.copy(), "_restarted": np.ones(self.num_envs, dtype=bool)}


def box_tilt(object_pose: FloatArray) -> float:
    """The angle (rad) between the box's z axis and the world's, from its pose (quaternion wxyz)."""
    _, x, y, _ = object_pose[3:7] / np.linalg.norm(object_pose[3:7])
    up_z = 1.0 - 2.0 * (x * x + y * y)  # the world-z component of the box's z axis
    return math.acos(max(-1.0, min(1.0, float(up_z))))
