"""MuJoCo simulation of occluded grasping: a Panda pushes or tips a box until a blocked grasp is free.

Importing the package registers the Gymnasium ids ``OccludedGrasp-Ground-v0``, ``-Side-v0``,
``-None-v0`` and ``-Mixed-v0``.
"""

from occluded_grasp_env.controllers import Gains, OperationalSpaceController
from occluded_grasp_env.env import CAMERAS, INITIAL_JOINTS, MAX_EPISODE_STEPS, OccludedGraspEnv
from occluded_grasp_env.goals import OCCLUSION_TYPES, grasp_pose
from occluded_grasp_env.physics import PRESETS, PhysicsPreset
from occluded_grasp_env.randomization import Randomization, Range, default_randomization
from occluded_grasp_env.registration import ENV_IDS, make_env, register_envs
from occluded_grasp_env.reward import RewardWeights, reward_terms

__version__ = "0.1.0"

__all__ = [
    "CAMERAS",
    "ENV_IDS",
    "INITIAL_JOINTS",
    "MAX_EPISODE_STEPS",
    "OCCLUSION_TYPES",
    "PRESETS",
    "Gains",
    "OccludedGraspEnv",
    "OperationalSpaceController",
    "PhysicsPreset",
    "Randomization",
    "Range",
    "RewardWeights",
    "default_randomization",
    "grasp_pose",
    "make_env",
    "register_envs",
    "reward_terms",
]

register_envs()
