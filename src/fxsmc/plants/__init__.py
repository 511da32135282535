"""Manipulator models."""

from .base import Plant
from .two_link import COBOT_NOMINAL, COBOT_TRUE, PAPER_NOMINAL, PAPER_TRUE, TwoLinkArm
from .user import UserPlant


def __getattr__(name):
    # RobotArm needs the `robots` extra (Pinocchio) only when it is used
    if name == "RobotArm":
        from .robot import RobotArm

        return RobotArm
    raise AttributeError(name)

__all__ = ["Plant", "TwoLinkArm", "UserPlant", "RobotArm", "PAPER_TRUE", "PAPER_NOMINAL", "COBOT_TRUE", "COBOT_NOMINAL"]
