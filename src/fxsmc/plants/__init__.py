"""Manipulator models."""

from .base import Plant
from .two_link import COBOT_NOMINAL, COBOT_TRUE, PAPER_NOMINAL, PAPER_TRUE, TwoLinkArm
from .user import UserPlant

__all__ = ["Plant", "TwoLinkArm", "UserPlant", "PAPER_TRUE", "PAPER_NOMINAL", "COBOT_TRUE", "COBOT_NOMINAL"]
