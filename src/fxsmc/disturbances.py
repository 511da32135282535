r"""External disturbances τ_d(t) of eq. (9).

:func:`paper_disturbance` is Section 4.2's, read as (paper-notes item 2)
τ_d = [2 sin t + 0.5 sin(ω t), cos 2t + 0.5 sin(ω t)] with ω = 200π rad/s by default;
``frequency="200"`` gives the ω = 200 rad/s reading also found in public code of the
benchmark. For an n-joint robot: :func:`constant_disturbance`, :func:`sine_disturbance` and
:func:`table_disturbance` (a torque log replayed), the same signals as the references of those
names, in N m (or N for a prism joint).
"""

from __future__ import annotations

import math

from ._validation import check_choice
from .paper import DISTURBANCE_FREQUENCIES
from .references import _joint_list, read_table, sine_reference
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


def constant_disturbance(value) -> SeriesSignal:
    """τ_d = value (one entry per joint, N m), for all t: a steady load the law must reject."""
    return SeriesSignal(offset=tuple(_joint_list("value", value)))


def sine_disturbance(offset, amplitude, omega, phase=None) -> SeriesSignal:
    """τ_d,i = offset_i + amplitude_i sin(omega_i t + phase_i) (N m, rad/s, rad), per joint."""
    return sine_reference(offset, amplitude, omega, phase)


def table_disturbance(path, n: int | None = None, *, smoothing: float | None = None) -> TabulatedSignal:
    """τ_d(t) from a CSV file with columns t, tau1..taun (a header line is optional), smoothed
    and resampled like :func:`fxsmc.references.table_reference` and held after the last sample."""
    return read_table(path, n, smoothing=smoothing, what="disturbance", columns="t, tau1..taun")


__all__ = ["Disturbance", "no_disturbance", "paper_disturbance", "constant_disturbance", "sine_disturbance",
           "table_disturbance", "TabulatedSignal", "SeriesSignal", "Term"]
