"""From a raw log to regression samples: resampling, zero-phase filtering, differentiation, split.

* Irregular sampling (the largest step more than 1 % above the smallest) is resampled onto a
  uniform grid at the median step by a cubic spline per column (``scipy.interpolate.CubicSpline``).
* Positions, velocities and torques pass through the same zero-phase Butterworth low-pass
  (``scipy.signal.butter`` + ``sosfiltfilt``, forward and backward, so no phase lag): filtering τ
  with the filter applied to q keeps the regression consistent (the "parallel filtering" of
  identification practice), and the cut-off removes the quantisation and torque noise above the
  trajectory's band.
* q̇ (when the log has none) and q̈ are central differences of the filtered signals
  (``numpy.gradient``, second order), then filtered again to damp the noise that differencing
  amplifies.
* The filter's start-up transient is cut: ``trim`` seconds at each end (default: 2/cutoff).
* Train/test split by time: the last ``test_fraction`` of the samples are held out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .log import JointLog, LogError


@dataclass(frozen=True)
class Samples:
    """Uniformly sampled states and torques: ``t`` (N,), ``q``, ``dq``, ``ddq``, ``tau`` (N, n)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray

    def __len__(self) -> int:
        return self.t.size

    def part(self, index) -> "Samples":
        return Samples(self.t[index], self.q[index], self.dq[index], self.ddq[index], self.tau[index])


@dataclass(frozen=True)
class FilterOptions:
    """The low-pass of every signal: Butterworth of ``order`` at ``cutoff_hz``, applied
    forward and backward (zero phase); ``trim`` seconds cut at each end (None: 2 / cutoff)."""

    cutoff_hz: float = 10.0
    order: int = 4
    trim: float | None = None


def uniform(log: JointLog) -> JointLog:
    """``log`` on a uniform time grid (unchanged when it already is one)."""
    step = np.diff(log.t)
    if step.max() <= 1.01 * step.min():
        return log
    from scipy.interpolate import CubicSpline

    dt = float(np.median(step))
    t = np.arange(log.t[0], log.t[-1] + 0.5 * dt, dt)
    t = t[t <= log.t[-1]]
    spline = lambda x: None if x is None else CubicSpline(log.t, x, axis=0)(t)  # noqa: E731
    return JointLog(t=t, q=spline(log.q), dq=spline(log.dq), tau=spline(log.tau), source=log.source)


def prepare(log: JointLog, options: FilterOptions = FilterOptions()) -> Samples:
    """Resample, filter and differentiate ``log`` (module docstring)."""
    from scipy.signal import butter, sosfiltfilt

    log = uniform(log)
    dt = float(log.t[1] - log.t[0])
    nyquist = 0.5 / dt
    if not 0 < options.cutoff_hz < nyquist:
        raise LogError(f"[identify] cutoff_hz must satisfy 0 < cutoff_hz < {nyquist:g} Hz (half the log's "
                       f"sampling rate {2 * nyquist:g} Hz), got {options.cutoff_hz:g}")
    sos = butter(options.order, options.cutoff_hz / nyquist, output="sos")
    pad = 3 * (2 * options.order + 1)
    if log.t.size <= pad:
        raise LogError(f"{log.source}: {log.t.size} samples, too few for the order-{options.order} filter (needs > {pad})")
    low = lambda x: sosfiltfilt(sos, x, axis=0)  # noqa: E731
    q = low(log.q)
    dq = low(log.dq) if log.dq is not None else low(np.gradient(q, dt, axis=0))
    ddq = low(np.gradient(dq, dt, axis=0))
    tau = low(log.tau)
    trim = 2.0 / options.cutoff_hz if options.trim is None else options.trim
    cut = int(round(trim / dt))
    if log.t.size - 2 * cut < 10:
        raise LogError(f"{log.source}: {log.t.size} samples over {log.t[-1] - log.t[0]:g} s leave "
                       f"{max(log.t.size - 2 * cut, 0)} after trimming {trim:g} s of filter transient at each end")
    keep = slice(cut, log.t.size - cut)
    return Samples(log.t[keep], q[keep], dq[keep], ddq[keep], tau[keep])


def split(samples: Samples, test_fraction: float) -> tuple[Samples, Samples]:
    """The first (1 - ``test_fraction``) of the samples for the fit, the rest held out."""
    cut = int(round(len(samples) * (1.0 - test_fraction)))
    return samples.part(slice(0, cut)), samples.part(slice(cut, None))
