"""Choose, per episode, which occluded-grasping policy to run.

``SelectorPolicy`` puts several policies behind the one ``Policy`` interface; the
``SizeSelector`` (box size against the gripper), ``QValueSelector`` (the policies' own critics) and
``OracleSelector`` (the true occlusion type, for evaluation) decide which runs. ``from_pretrained``
and ``from_checkpoints`` build one over trained policies.

Modules depend on each other in one direction: protocol → selectors → selector_policy →
scenarios → calibration → loading → evaluate → grid, demo → cli.
"""

from policy_selector.loading import from_checkpoints, from_pretrained
from policy_selector.protocol import Policy
from policy_selector.selector_policy import SelectorPolicy
from policy_selector.selectors import (
    POLICY_FOR_OCCLUSION,
    SELECTORS,
    Decision,
    FixedSelector,
    OracleSelector,
    QValueSelector,
    Selector,
    SizeSelector,
    make_selector,
)

__version__ = "0.1.0"

__all__ = [
    "POLICY_FOR_OCCLUSION",
    "SELECTORS",
    "Decision",
    "FixedSelector",
    "OracleSelector",
    "Policy",
    "QValueSelector",
    "Selector",
    "SelectorPolicy",
    "SizeSelector",
    "from_checkpoints",
    "from_pretrained",
    "make_selector",
]
