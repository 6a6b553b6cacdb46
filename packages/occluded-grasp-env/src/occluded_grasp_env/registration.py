"""Gymnasium registration of the occluded-grasping tasks, one id per task and version.

Versions follow Gymnasium's convention: a change that can change learning results gets a new
version, and the old one stays registered with its old behaviour, so a policy trained on it
keeps working. ``-v1`` computes the torque law from the current kinematics; ``-v0`` from those
of one physics step before (see ``OccludedGraspEnv``'s version history).
"""

from __future__ import annotations

import inspect
from typing import Any, Final

import gymnasium

from occluded_grasp_env.env import MAX_EPISODE_STEPS, OccludedGraspEnv

#: Task name in the id → the env's ``occlusion`` setting.
TASKS: Final[dict[str, str]] = {"Ground": "ground", "Side": "side", "None": "none", "Mixed": "mixed"}
#: Version → the env arguments that make it (anything not named takes the env's default).
VERSIONS: Final[dict[str, dict[str, Any]]] = {
    "v0": {"osc_kinematics": "previous_step"},
    "v1": {"osc_kinematics": "current"},
}
LATEST_VERSION: Final = "v1"
#: Every registered env id → occlusion setting, all versions.
ENV_IDS: Final[dict[str, str]] = {
    f"OccludedGrasp-{task}-{version}": occlusion for version in VERSIONS for task, occlusion in TASKS.items()
}
_ALLOWED = tuple(
    name
    for name, param in inspect.signature(OccludedGraspEnv.__init__).parameters.items()
    if param.kind is inspect.Parameter.KEYWORD_ONLY
)


def env_id(occlusion: str, version: str = LATEST_VERSION) -> str:
    """The registered id of a task (by its ``occlusion`` setting) in one version."""
    if version not in VERSIONS:
        raise ValueError(f"version={version!r}; allowed: {list(VERSIONS)}")
    by_occlusion = {occlusion: task for task, occlusion in TASKS.items()}
    if occlusion not in by_occlusion:
        raise ValueError(f"occlusion={occlusion!r}; allowed: {list(by_occlusion)}")
    return f"OccludedGrasp-{by_occlusion[occlusion]}-{version}"


def version_of(registered_id: str) -> str:
    """The version suffix of a registered id (``"OccludedGrasp-Ground-v0"`` → ``"v0"``)."""
    if registered_id not in ENV_IDS:
        raise ValueError(f"env id {registered_id!r} is not an occluded-grasp id; registered: {list(ENV_IDS)}")
    return registered_id.rsplit("-", 1)[1]


def make_env(**kwargs: Any) -> OccludedGraspEnv:
    """Entry point of the registered ids: rejects unknown keywords with the allowed ones."""
    unknown = sorted(set(kwargs) - set(_ALLOWED))
    if unknown:
        # Python's own wording, which tools such as TorchRL's GymEnv recognise and recover from.
        names = ", ".join(repr(name) for name in unknown)
        raise TypeError(
            f"OccludedGraspEnv got an unexpected keyword argument {names}; allowed: {list(_ALLOWED)}"
        )
    return OccludedGraspEnv(**kwargs)


make_env.metadata = OccludedGraspEnv.metadata  # type: ignore[attr-defined]


def register_envs() -> None:
    """Register every id (idempotent, so re-importing the package is harmless), each with the
    batched vector env as its ``vector_entry_point`` (``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")``)."""
    for registered_id, occlusion in ENV_IDS.items():
        if registered_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=registered_id,
            entry_point="occluded_grasp_env.registration:make_env",
            vector_entry_point="occluded_grasp_env.vector:make_vector_env",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"occlusion": occlusion, **VERSIONS[version_of(registered_id)]},
        )
