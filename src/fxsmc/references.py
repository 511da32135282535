r"""Desired trajectories q_d(t) with exact q̇_d and q̈_d.

* :func:`paper_reference`, eq. (69):
  q_d1 = 1.25 - 7/5 e^{-t} + 7/20 e^{-4t}, q_d2 = 1.25 + e^{-t} - 1/4 e^{-4t}; q_d(0) = [0.2, 2.0].
* :func:`experiment_reference`, Section 5: q_d = [π/4 sin(0.5 t + 0.1), 1.2 - e^{-0.1 t}].
* anything else as a :class:`~fxsmc.signals.SeriesSignal` or
  :class:`~fxsmc.signals.TabulatedSignal` (from samples or a Python callable).
"""

from __future__ import annotations

import math

from .signals import SeriesSignal, Signal, TabulatedSignal, Term

Reference = Signal


def paper_reference() -> SeriesSignal:
    """Eq. (69)."""
    return SeriesSignal(
        offset=(1.25, 1.25),
        terms=(
            Term(0, "exp", -7.0 / 5.0, -1.0),
            Term(0, "exp", 7.0 / 20.0, -4.0),
            Term(1, "exp", 1.0, -1.0),
            Term(1, "exp", -1.0 / 4.0, -4.0),
        ),
    )


def experiment_reference() -> SeriesSignal:
    """Section 5: q_d = [π/4 sin(0.5 t + 0.1), 1.2 - exp(-0.1 t)] (rad)."""
    return SeriesSignal(
        offset=(0.0, 1.2),
        terms=(Term(0, "sin", math.pi / 4.0, 0.5, 0.1), Term(1, "exp", -1.0, -0.1)),
    )


def constant_reference(q_d) -> SeriesSignal:
    """A set point."""
    return SeriesSignal(offset=tuple(float(v) for v in q_d))


__all__ = ["Reference", "paper_reference", "experiment_reference", "constant_reference", "SeriesSignal", "TabulatedSignal", "Term"]
