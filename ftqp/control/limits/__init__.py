"""Whole-body limits (issue 7 §3): box bounds on the velocity variable and inequality rows."""

from ftqp.control.limits.box import BaseVelocityLimit, JointPositionLimit, RateCap
from ftqp.control.limits.com_support import ComSupport, convex_hull

#: inequality limit type name -> class (YAML ``limits:`` items)
LIMIT_TYPES = {"com_support": ComSupport}

__all__ = ["LIMIT_TYPES", "BaseVelocityLimit", "ComSupport", "JointPositionLimit", "RateCap", "convex_hull"]
