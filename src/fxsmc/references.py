r"""Desired trajectories q_d(t) with exact q̇_d and q̈_d.

* :func:`paper_reference`, eq. (69):
  q_d1 = 1.25 - 7/5 e^{-t} + 7/20 e^{-4t}, q_d2 = 1.25 + e^{-t} - 1/4 e^{-4t}; q_d(0) = [0.2, 2.0].
* :func:`experiment_reference`, Section 5: q_d = [π/4 sin(0.5 t + 0.1), 1.2 - e^{-0.1 t}].
* for n joints: :func:`sine_reference`, :func:`quintic_reference` (rest to rest) and
  :func:`table_reference` (a CSV of samples, derivatives from a smoothing spline);
* anything else as a :class:`~fxsmc.signals.SeriesSignal` or
  :class:`~fxsmc.signals.TabulatedSignal` (from samples or a Python callable).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ._validation import ParameterError
from .signals import QuinticSignal, SeriesSignal, Signal, TabulatedSignal, Term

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
    """A set point: q_d (one value per joint, rad), held for all t."""
    return SeriesSignal(offset=tuple(float(v) for v in q_d))


def sine_reference(offset, amplitude, omega, phase=None) -> SeriesSignal:
    """q_d,i = offset_i + amplitude_i sin(omega_i t + phase_i), with exact derivatives."""
    offset = _joint_list("offset", offset)
    n = len(offset)
    amplitude = _joint_list("amplitude", amplitude, n)
    omega = _joint_list("omega", omega, n)
    phase = [0.0] * n if phase is None else _joint_list("phase", phase, n)
    return SeriesSignal(tuple(offset), tuple(Term(i, "sin", amplitude[i], omega[i], phase[i]) for i in range(n)))


def quintic_reference(start, goal, duration: float) -> QuinticSignal:
    """Rest to rest from ``start`` to ``goal`` in ``duration`` seconds (quintic), then hold."""
    start = _joint_list("start", start)
    goal = _joint_list("goal", goal, len(start))
    if not (np.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration must be a number > 0 (s), got {duration!r}")
    return QuinticSignal(tuple(start), tuple(goal), float(duration))


#: the most grid points a table is resampled to (per channel, y, ẏ, ÿ: 24 bytes each)
MAX_TABLE_SAMPLES = 2_000_000


def table_reference(path, n: int | None = None, *, smoothing: float | None = None) -> TabulatedSignal:
    """A reference from a CSV file with columns t, q1..qn (a header line is optional).

    Velocities and accelerations come from a cubic smoothing spline per joint
    (``scipy.interpolate.make_smoothing_spline``; ``smoothing`` is its λ, None: chosen by
    generalised cross-validation), so measured or hand-made samples give usable derivatives.
    The signal is resampled on a uniform grid at the smallest sample spacing and held after the
    last sample.
    """
    return read_table(path, n, smoothing=smoothing, what="reference", columns="t, q1..qn")


def read_table(path, n: int | None = None, *, smoothing: float | None = None, what: str = "reference",
               columns: str = "t, q1..qn") -> TabulatedSignal:
    """A signal from a CSV file of ``columns`` (t, then one value per channel), smoothed and
    resampled as :func:`table_reference` says; ``what`` names the signal in error messages."""
    from scipy.interpolate import make_smoothing_spline

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{what} table not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    rows = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if rows and not _numeric(rows[0]):
        rows = rows[1:]  # a header
    try:
        data = np.array([[float(v) for v in line.split(",")] for line in rows], dtype=float)
    except ValueError:
        raise ParameterError(f"{path}: every row must be numbers separated by commas ({columns})") from None
    if data.ndim != 2 or data.shape[0] < 5 or data.shape[1] < 2:
        raise ParameterError(f"{path}: need at least 5 rows of {columns}, got shape {data.shape}")
    if n is not None and data.shape[1] != n + 1:
        raise ParameterError(f"{path}: need {n + 1} columns ({columns}: t and one per joint), got {data.shape[1]}")
    if not np.all(np.isfinite(data)):
        raise ParameterError(f"{path}: values must be finite")
    t, y = data[:, 0], data[:, 1:]
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"{path}: times must be strictly increasing")
    h = float(np.min(np.diff(t)))
    samples = math.floor((t[-1] - t[0]) / h + 1e-9) + 1
    if samples > MAX_TABLE_SAMPLES:
        raise ParameterError(f"{path}: the smallest time step {h:g} s over {t[-1] - t[0]:g} s resamples to {samples:.3g} "
                             f"points, above {MAX_TABLE_SAMPLES:,}: the table is resampled at its smallest spacing, so "
                             "space its times more evenly")
    if smoothing is not None and not (math.isfinite(smoothing) and smoothing >= 0.0):
        raise ParameterError(f"smoothing must be a finite number >= 0 (the smoothing spline's λ; omit it to choose λ "
                             f"by cross-validation), got {smoothing!r}")
    grid = t[0] + h * np.arange(samples)
    values = np.empty((grid.size, y.shape[1], 3))
    for i in range(y.shape[1]):
        spline = make_smoothing_spline(t, y[:, i], lam=smoothing)
        _check_spline_solve(path, t, y[:, i], spline(t), smoothing, i)
        values[:, i, 0] = spline(grid)
        values[:, i, 1] = spline(grid, 1)
        values[:, i, 2] = spline(grid, 2)
    return TabulatedSignal(float(t[0]), h, values)


def _check_spline_solve(path, t, y, fitted, smoothing, channel) -> None:
    """The smoothing spline minimises RSS + λ ∫ g''², and the least-squares line is a candidate of
    zero penalty, so the spline's RSS can never exceed the line's; where it does, the banded solve
    lost its precision (a λ far beyond the line's limit, about λ / h³ > 1e12 for the samples'
    spacing h), and the signal would be silently wrong."""
    if smoothing is None:
        return
    line = np.polyval(np.polyfit(t, y, 1), t)
    rss_line, rss = float(np.sum((y - line) ** 2)), float(np.sum((y - fitted) ** 2))
    if not (math.isfinite(rss) and rss <= rss_line * (1.0 + 1e-9) + 1e-12 * float(np.sum(y * y))):
        raise ParameterError(f"{path}: smoothing = {smoothing:g} is too large for column {channel + 2}'s sampling: the "
                             "spline solve lost its precision (its residual exceeds the least-squares line's, which "
                             "a smoothing spline never does); a smaller λ gives the same straight line")


def _numeric(line: str) -> bool:
    try:
        [float(v) for v in line.split(",")]
        return True
    except ValueError:
        return False


def _joint_list(name: str, value, n: int | None = None) -> list[float]:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (n is not None and arr.size != n):
        raise ParameterError(f"{name} must have {n} entries, one per joint, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    return arr.tolist()


__all__ = ["Reference", "paper_reference", "experiment_reference", "constant_reference", "sine_reference",
           "quintic_reference", "table_reference", "SeriesSignal", "TabulatedSignal", "QuinticSignal", "Term"]
