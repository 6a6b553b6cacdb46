"""Learning agents for occluded grasping (SAC + HER + ADR on TorchRL).

The trainer, checkpoints and pretrained policies are being built (see the project's issue
tracker); this release only reserves the package and its dependency set.
"""

__version__ = "0.1.0"
