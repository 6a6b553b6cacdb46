"""Many worlds in one process: a Gymnasium ``VectorEnv`` over ``OccludedGraspEnv`` worlds.

``gymnasium.make_vec("OccludedGrasp-Ground-v1", num_envs=16, vectorization_mode=
"vector_entry_point")`` returns one (every registered id has it). Each world is a full
``OccludedGraspEnv`` with its own compiled model (so a batch may mix box sizes and occlusion
types), physics parameters and random stream. The physics of a step, each world's compiled
control loop, runs on ``num_threads`` threads without the GIL (``vector_physics``); the
observation, reward and info are batched in numpy over the worlds. World i reset with seed s
gives, action for action, the episode of a single env reset with seed s, bit for bit.

Reset: ``reset(seed=s)`` seeds world i with ``s + i`` (a list gives one seed per world);
``options={"reset_mask": mask}`` resets only the masked worlds. Autoreset (``autoreset_mode``,
declared in ``metadata``): ``SAME_STEP`` (default) resets a world whose episode ended within the
step; its last observation and info are in ``infos["final_obs"]`` and ``infos["final_info"]``
(with the ``"_final_obs"`` mask), and the returned observation is the new episode's first.
``DISABLED`` (what TorchRL's wrapper prefers) leaves ended worlds to a masked ``reset``. Episodes
truncate after ``max_episode_steps`` (the registered ids' 40) or at a physics blow-up of that
world (``physics_error`` in its info).

Batched in numpy: the observation, the reward and the reward's info (``observation``, the
functions the single env calls for its one world). World by world: the action's goal
(``set_action``), resets, and, on the thread pool, the physics and grasp-and-lift (each the
single env's own code). Rendering is not supported.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from occluded_grasp_env.env import MAX_EPISODE_STEPS
from occluded_grasp_env.observation import evaluate, observe, row
from occluded_grasp_env.registration import make_env
from occluded_grasp_env.rotations import FloatArray
from occluded_grasp_env.vector_physics import WorldStep, WorldStepper

ObsDict = dict[str, FloatArray]
OBSERVATION_KEYS = ("observation", "achieved_goal", "desired_goal")


class OccludedGraspVectorEnv(VectorEnv[Any, Any, Any]):
    """``num_envs`` occluded-grasp worlds stepped together (see the module docstring).

    ``num_threads`` (default: all cores) is the size of the physics thread pool; every other
    keyword goes to each world's ``OccludedGraspEnv``.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}  # noqa: RUF012  (VectorEnv declares it an instance attribute)

    def __init__(
        self,
        num_envs: int,
        *,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        num_threads: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        **env_kwargs: Any,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs={num_envs!r} must be an int >= 1")
        if not (isinstance(max_episode_steps, int) and max_episode_steps >= 1):
            raise ValueError(f"max_episode_steps={max_episode_steps!r} must be an int >= 1")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(f"render_mode={env_kwargs['render_mode']!r}: the vector env does not render")
        # By enum, by its value ("SameStep") or by its name in any case ("same_step").
        modes = {AutoresetMode.SAME_STEP, AutoresetMode.DISABLED}
        names = {key: m for m in modes for key in (m, m.value, m.name.lower())}
        key = (
            autoreset_mode.lower()
            if isinstance(autoreset_mode, str) and autoreset_mode.isupper()
            else autoreset_mode
        )
        if key not in names:
            allowed = sorted(m.name for m in modes)
            raise ValueError(
                f"autoreset_mode={autoreset_mode!r}; allowed: {allowed} (NEXT_STEP is not supported)"
            )
        self.autoreset_mode = names[key]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        threads = num_threads if num_threads is not None else (os.cpu_count() or 1)
        self.stepper = WorldStepper(threads)
        self.envs = [make_env(**env_kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._started = np.zeros(num_envs, dtype=bool)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._obs: list[ObsDict] = [{} for _ in range(num_envs)]
        # Every world is made from the same keywords, so they share these (the batched
        # observation and reward depend on it).
        self._planar = self.envs[0].controller.mapping != "osc6d"
        self._weights = self.envs[0].weights

    @property
    def num_threads(self) -> int:
        return self.stepper.num_threads

    # --- reset ---------------------------------------------------------------------------------

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsDict, dict[str, Any]]:
        seeds = self._seeds(seed)
        opts = dict(options or {})
        mask = np.asarray(opts.pop("reset_mask", np.ones(self.num_envs, dtype=bool)), dtype=bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"options['reset_mask'] has shape {mask.shape}, expected ({self.num_envs},)")
        if not np.all(self._started | mask):
            raise ValueError("reset_mask leaves worlds that were never reset: reset them all first")
        starts = self._starts(opts.pop("start_from", None))
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            world_opts = opts if starts[i] is None else {**opts, "start_from": starts[i]}
            obs, info = self.envs[i].reset(seed=seeds[i], options=world_opts or None)
            self._obs[i] = obs
            self._elapsed[i] = 0
            self._started[i] = True
            self._ended[i] = False
            infos = self._add_info(infos, info, int(i))
        return self._stack_obs(), infos

    def _starts(self, start_from: Any) -> list[Any]:
        """``options["start_from"]``: one snapshot for every reset world, or a list with one
        entry per world (``None``: the task's start)."""
        if not isinstance(start_from, (list, tuple)):
            return [start_from] * self.num_envs
        if len(start_from) != self.num_envs:
            raise ValueError(
                f"options['start_from'] has {len(start_from)} entries, "
                f"expected one per world ({self.num_envs})"
            )
        return list(start_from)

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed has {len(seeds)} entries, expected one per world ({self.num_envs})")
        return seeds

    # --- step ----------------------------------------------------------------------------------

    def step(self, actions: Any) -> tuple[ObsDict, FloatArray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not np.all(self._started):
            raise RuntimeError("call reset() before step()")
        if np.any(self._ended):
            raise RuntimeError(
                f"worlds {np.flatnonzero(self._ended).tolist()} have ended (autoreset_mode=DISABLED): "
                "reset them first (options={'reset_mask': ...})"
            )
        actions = self._check_actions(actions)
        stepped = self.stepper.step(self.envs, actions)
        errors = [world.physics_error for world in stepped]
        rewards = np.zeros(self.num_envs)
        terminations = np.zeros(self.num_envs, dtype=bool)
        truncations = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        finished: dict[int, tuple[ObsDict, dict[str, Any]]] = {}
        computed = self._observe_and_evaluate(stepped)
        lifting = [i for i, env in enumerate(self.envs) if not errors[i] and env._lifts_this_step()]
        lifts = dict(zip(lifting, self.stepper.grasp_and_lift(self.envs, lifting), strict=True))
        for i, env in enumerate(self.envs):
            obs, reward, terminated, truncated, info = env._finish_step(errors[i], computed[i], lifts.get(i))
            self._elapsed[i] += 1
            truncated = truncated or bool(self._elapsed[i] >= self.max_episode_steps)
            rewards[i], terminations[i], truncations[i] = reward, terminated, truncated
            if (terminated or truncated) and self.autoreset_mode == AutoresetMode.SAME_STEP:
                finished[i] = (obs, info)
                obs, info = env.reset()
                self._elapsed[i] = 0
            elif terminated or truncated:
                self._ended[i] = True
            self._obs[i] = obs
            infos = self._add_info(infos, info, i)
        if finished:
            infos = self._final(infos, finished)
        return self._stack_obs(), rewards, terminations, truncations, infos

    def _observe_and_evaluate(
        self, stepped: Sequence[WorldStep]
    ) -> list[tuple[ObsDict, float, dict[str, Any]] | None]:
        """Each world's observation, reward and info, batched over the worlds whose physics held
        (``None`` for the others, which report their last good step as a single env does)."""
        alive = [i for i, world in enumerate(stepped) if not world.physics_error]
        computed: list[tuple[ObsDict, float, dict[str, Any]] | None] = [None] * self.num_envs
        if not alive:
            return computed
        worlds = [self.envs[i] for i in alive]
        hand_pos, hand_quat, object_pose, seen_pos, seen_quat = (
            np.stack(part) for part in zip(*(stepped[i].poses for i in alive), strict=True)
        )
        goals = np.stack([env._goal for env in worlds])
        obs = observe(hand_pos, hand_quat, object_pose, seen_pos, seen_quat, goals, planar=self._planar)
        geometry = [env._geometry() for env in worlds]
        reward, terms = evaluate(
            obs["achieved_goal"],
            obs["desired_goal"],
            object_pose,
            np.array([floor for floor, _ in geometry]),
            np.array([wall for _, wall in geometry]),
            np.array([env._wall_counts() for env in worlds]),
            self._weights,
        )
        for k, (i, env) in enumerate(zip(alive, worlds, strict=True)):
            world_obs = {key: value[k] for key, value in obs.items()}
            computed[i] = (world_obs, float(reward[k]), {**row(terms, k), **env._episode_info()})
        return computed

    def _check_actions(self, actions: Any) -> FloatArray:
        try:
            batch = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be numeric, got {type(actions).__name__}") from None
        expected = (self.num_envs, *self.single_action_space.shape)  # type: ignore[misc]
        if batch.shape != expected:
            raise ValueError(f"actions have shape {batch.shape}, expected {expected}")
        bad = np.flatnonzero(~np.all(np.isfinite(batch), axis=1))
        if bad.size:
            raise ValueError(
                f"actions[{int(bad[0])}] (world {int(bad[0])}) contains NaN or inf: {batch[bad[0]].tolist()}"
            )
        return batch

    def _final(
        self, infos: dict[str, Any], finished: dict[int, tuple[ObsDict, dict[str, Any]]]
    ) -> dict[str, Any]:
        mask = np.zeros(self.num_envs, dtype=bool)
        final_obs = np.full(self.num_envs, None, dtype=object)
        final_info = np.full(self.num_envs, None, dtype=object)
        for i, (obs, info) in finished.items():
            mask[i], final_obs[i], final_info[i] = True, obs, info
        return {
            **infos,
            "final_obs": final_obs,
            "_final_obs": mask,
            "final_info": final_info,
            "_final_info": mask,
        }

    def _stack_obs(self) -> ObsDict:
        return {key: np.stack([obs[key] for obs in self._obs]) for key in OBSERVATION_KEYS}

    # --- the rest of the API --------------------------------------------------------------------

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The single env's batched ``compute_reward`` (for hindsight relabelling)."""
        return self.envs[0].compute_reward(achieved_goal, desired_goal, info)

    def set_randomization_ranges(self, ranges: Any) -> None:
        """Set randomization ranges on every world (takes effect at each world's next reset)."""
        for env in self.envs:
            env.set_randomization_ranges(ranges)

    def close_extras(self, **kwargs: Any) -> None:
        self.stepper.close()
        for env in self.envs:
            env.close()


def make_vector_env(num_envs: int, **kwargs: Any) -> OccludedGraspVectorEnv:
    """The registered ids' ``vector_entry_point``."""
    return OccludedGraspVectorEnv(num_envs, **kwargs)
