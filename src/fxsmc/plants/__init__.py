"""Manipulator models."""

from .base import Plant
from .two_link import PAPER_NOMINAL, PAPER_TRUE, TwoLinkArm

__all__ = ["Plant", "TwoLinkArm", "PAPER_TRUE", "PAPER_NOMINAL"]
