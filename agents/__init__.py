"""Controllers that drive the plant: the paper's QP controller (and, later, learned policies).

They use the plant; the plant knows nothing about them.
"""

from agents.qp import Goal, QPController, minimum_jerk
from agents.qp_policy import QPPolicy

__all__ = ["QPController", "QPPolicy", "Goal", "minimum_jerk"]
