"""MuJoCo simulation of occluded grasping: a Panda pushes or tips a box until a blocked grasp is free.

Importing the package registers the Gymnasium ids ``OccludedGrasp-Ground-v1``, ``-Side-v1``,
``-None-v1`` and ``-Mixed-v1`` and their ``-v0`` versions (see ``registration``).
"""

from occluded_grasp_env.controllers import Gains, OperationalSpaceController
from occluded_grasp_env.env import (
    CAMERAS,
    INITIAL_JOINTS,
    MAX_EPISODE_STEPS,
    REWARD_ARGUMENTS,
    OccludedGraspEnv,
)
from occluded_grasp_env.goals import OCCLUSION_TYPES, grasp_pose
from occluded_grasp_env.physics import PRESETS, PhysicsPreset
from occluded_grasp_env.randomization import Randomization, Range, default_randomization
from occluded_grasp_env.registration import (
    ENV_IDS,
    LATEST_VERSION,
    VERSIONS,
    env_id,
    make_env,
    register_envs,
    version_of,
)
from occluded_grasp_env.reward import RewardWeights, reward_terms

__version__ = "0.1.0"

__all__ = [
    "CAMERAS",
    "ENV_IDS",
    "INITIAL_JOINTS",
    "LATEST_VERSION",
    "MAX_EPISODE_STEPS",
    "OCCLUSION_TYPES",
    "PRESETS",
    "REWARD_ARGUMENTS",
    "VERSIONS",
    "Gains",
    "OccludedGraspEnv",
    "OperationalSpaceController",
    "PhysicsPreset",
    "Randomization",
    "Range",
    "RewardWeights",
    "default_randomization",
    "env_id",
    "grasp_pose",
    "make_env",
    "register_envs",
    "reward_terms",
    "version_of",
]

register_envs()
