"""Learning agents for occluded grasping: SAC + hindsight relabelling + ADR on TorchRL.

``load_policy(path_or_name)`` loads a trained policy without the trainer; the command lines
``occluded-grasp-train``, ``occluded-grasp-eval`` and ``occluded-grasp-plot`` cover the rest.
"""

from occluded_grasp_agents.policy import LoadedPolicy, load_policy, pretrained_names

__version__ = "0.1.0"

__all__ = ["LoadedPolicy", "load_policy", "pretrained_names"]
