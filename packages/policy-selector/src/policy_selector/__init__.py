"""Choose which occluded-grasping policy to run in each episode (size and Q-value rules).

The selectors are being built (see the project's issue tracker); this release only reserves the
package and its dependency set.
"""

__version__ = "0.1.0"
