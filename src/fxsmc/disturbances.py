r"""External disturbances τ_d(t) of eq. (9).

:func:`paper_disturbance` is Section 4.2's, read as (paper-notes item 2)
τ_d = [2 sin t + 0.5 sin(ω t), cos 2t + 0.5 sin(ω t)] with ω = 200π rad/s by default;
``frequency="200"`` gives the ω = 200 rad/s reading also found in public code of the
benchmark.
"""

from __future__ import annotations

import math

from ._validation import check_choice
from .paper import DISTURBANCE_FREQUENCIES
from .signals import SeriesSignal, Signal, TabulatedSignal, Term, ZeroSignal

Disturbance = Signal

#: the two readings of the high-frequency term of Section 4.2 (paper-notes item 2)
PAPER_DISTURBANCE_FREQUENCIES = dict(DISTURBANCE_FREQUENCIES)


def no_disturbance(n: int = 2) -> ZeroSignal:
    """τ_d = 0 on each of the n joints."""
    return ZeroSignal(n)


def paper_disturbance(frequency: str = "200pi") -> SeriesSignal:
    """Section 4.2's disturbance; ``frequency`` is ``"200pi"`` (default) or ``"200"``."""
    check_choice("frequency", frequency, tuple(PAPER_DISTURBANCE_FREQUENCIES), "Section 4.2, paper-notes item 2")
    w = PAPER_DISTURBANCE_FREQUENCIES[frequency]
    return SeriesSignal(
        offset=(0.0, 0.0),
        terms=(
            Term(0, "sin", 2.0, 1.0),
            Term(0, "sin", 0.5, w),
            Term(1, "sin", 1.0, 2.0, math.pi / 2.0),  # cos 2t
            Term(1, "sin", 0.5, w),
        ),
    )


__all__ = ["Disturbance", "no_disturbance", "paper_disturbance", "TabulatedSignal", "SeriesSignal", "Term"]
