"""Choose, per episode, which occluded-grasping policy to run.

``SelectorPolicy`` puts several policies behind the one :class:`Policy` interface; the
``SizeSelector`` (box size against the gripper), ``QValueSelector`` (the policies' own critics) and
``OracleSelector`` (the true occlusion type, for evaluation) decide which runs.
"""

from policy_selector.protocol import Policy
from policy_selector.selector_policy import SELECTORS, SelectorPolicy, make_selector
from policy_selector.selectors import Decision, OracleSelector, QValueSelector, Selector, SizeSelector

__version__ = "0.1.0"

__all__ = [
    "SELECTORS",
    "Decision",
    "OracleSelector",
    "Policy",
    "QValueSelector",
    "Selector",
    "SelectorPolicy",
    "SizeSelector",
    "make_selector",
]
