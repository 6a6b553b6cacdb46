"""The physics of one env step for many worlds at once: each world's compiled control loop, on
a thread pool.

Why threads work here: a world's env step is ``control_loop.run_impedance_ticks``, machine code
that holds no GIL from its first torque update to its last substep, so ``num_threads`` worlds
step truly in parallel, each straight through its own step (its data stays in one core's
caches). What runs under the GIL per world is a few microseconds of setup. Every world runs
the single env's own ``_simulate`` and ``_grasp_and_lift``, so world i is bit for bit a single
env (``tests/test_vector.py``). Worlds on the ``operational`` law run the Python loop, which
holds the GIL: correct, but not faster on more threads.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, NamedTuple, TypeVar

from occluded_grasp_env.grasp import LiftOutcome
from occluded_grasp_env.rotations import FloatArray

if TYPE_CHECKING:
    from occluded_grasp_env.env import OccludedGraspEnv

_Result = TypeVar("_Result")
Poses = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


class WorldStep(NamedTuple):
    """One world's env step: whether its physics blew up, and (if not) its poses."""

    physics_error: bool
    poses: Poses | None


class WorldStepper:
    """Steps and lifts the vector env's worlds, ``num_threads`` at a time."""

    def __init__(self, num_threads: int) -> None:
        if not (isinstance(num_threads, int) and num_threads >= 1):
            raise ValueError(f"num_threads={num_threads!r} must be an int >= 1")
        self.num_threads = num_threads
        self._pool: ThreadPoolExecutor | None = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def step(self, envs: Sequence[OccludedGraspEnv], actions: FloatArray) -> list[WorldStep]:
        """Set each env's goal from its action and simulate one env step; per env, whether its
        physics blew up (then reset, as ``OccludedGraspEnv`` does) and, if not, what its
        observation is made of (``OccludedGraspEnv._poses``). Both the goal and the poses are
        made in the world's task: their Python (under the GIL) overlaps the other threads'
        physics instead of running after all of it."""
        action_of = {id(env): action for env, action in zip(envs, actions, strict=True)}

        def step_world(env: OccludedGraspEnv) -> WorldStep:
            env._begin_step(action_of[id(env)])
            error = env._simulate(env.ticks_per_step)
            return WorldStep(error, None if error else env._poses())

        return self._map(step_world, list(envs))

    def grasp_and_lift(self, envs: Sequence[OccludedGraspEnv], worlds: Sequence[int]) -> list[LiftOutcome]:
        """``OccludedGraspEnv.grasp_and_lift`` for the worlds ``worlds`` of ``envs``."""
        return self._map(lambda env: env._grasp_and_lift(), [envs[w] for w in worlds])

    def _map(
        self, work: Callable[[OccludedGraspEnv], _Result], envs: list[OccludedGraspEnv]
    ) -> list[_Result]:
        """``[work(env) for env in envs]`` on ``num_threads`` threads (the calling thread one of
        them), each taking the next world from a shared queue until none is left. (A pool task
        per world scaled worse: each hand-over through a future needs the GIL twice.)"""
        threads = min(self.num_threads, len(envs))
        if threads <= 1:
            return [work(env) for env in envs]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.num_threads - 1, thread_name_prefix="occluded-grasp-world")
        results: list[_Result | None] = [None] * len(envs)
        queue = iter(range(len(envs)))  # next() on it is atomic under the GIL

        def drain() -> None:
            for i in queue:
                results[i] = work(envs[i])

        helpers = [self._pool.submit(drain) for _ in range(threads - 1)]
        drain()
        for helper in helpers:
            helper.result()
        return results  # type: ignore[return-value]
