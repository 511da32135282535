r"""Time signals shared by references and disturbances, with a compiled evaluator.

Two forms cover the paper and user input:

* :class:`SeriesSignal`: per channel, ``c + Σ a·exp(λ t) + Σ b·sin(ω t + φ)``, exact
  first and second derivatives. Eq. (69), the Section 5 reference and the Section 4.2
  disturbance are all of this form.
* :class:`TabulatedSignal`: samples of y, ẏ, ÿ on a uniform grid, linearly interpolated
  and held beyond the ends; built from arrays or from any Python callable.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._jit import kernel
from ._kinds import SIGNAL_QUINTIC, SIGNAL_SERIES, SIGNAL_TABLE, SIGNAL_ZERO, TERM_EXP, TERM_SIN
from ._layout import Layout

# packed layouts: a series is [SERIES_HEADER, offset (n), TERM x terms]; a table is
# [TABLE_HEADER, values (samples x n x 3)]
SERIES_HEADER = Layout("channels", "terms")
TERM = Layout("channel", "shape", "amplitude", "rate", "phase")
TABLE_HEADER = Layout("channels", "samples", "t0", "h")
# a quintic is [QUINTIC_HEADER, start (n), goal (n)]
QUINTIC_HEADER = Layout("channels", "t0", "duration")
SH, TM, TH, QH = SERIES_HEADER.index, TERM.index, TABLE_HEADER.index, QUINTIC_HEADER.index
SERIES_HEADER_SIZE, TERM_SIZE, TABLE_HEADER_SIZE = SERIES_HEADER.size, TERM.size, TABLE_HEADER.size  # kernel constants
QUINTIC_HEADER_SIZE = QUINTIC_HEADER.size


@kernel
def signal_eval(kind, par, t, y, dy, ddy):
    """Evaluate signal ``kind`` with packed parameters ``par`` at time t into y, ẏ, ÿ."""
    n = y.shape[0]
    for i in range(n):
        y[i] = 0.0
        dy[i] = 0.0
        ddy[i] = 0.0
    if kind == SIGNAL_SERIES:
        n_terms = int(par[SH.terms])
        for i in range(n):
            y[i] = par[SERIES_HEADER_SIZE + i]
        base = SERIES_HEADER_SIZE + n
        last_rate = math.nan
        last_exp = 0.0
        for j in range(n_terms):
            o = base + TERM_SIZE * j
            ch = int(par[o + TM.channel])
            amp = par[o + TM.amplitude]
            rate = par[o + TM.rate]
            if int(par[o + TM.shape]) == TERM_EXP:
                if rate != last_rate:  # terms are packed sorted by rate: one exp per distinct rate
                    last_rate = rate
                    last_exp = math.exp(rate * t)
                v = amp * last_exp
                y[ch] += v
                dy[ch] += rate * v
                ddy[ch] += rate * rate * v
            else:
                arg = rate * t + par[o + TM.phase]
                sn = math.sin(arg)
                y[ch] += amp * sn
                dy[ch] += amp * rate * math.cos(arg)
                ddy[ch] -= amp * rate * rate * sn
    elif kind == SIGNAL_TABLE:
        count = int(par[TH.samples])
        t0 = par[TH.t0]
        h = par[TH.h]
        x = (t - t0) / h
        if x <= 0.0:
            k, w = 0, 0.0
        elif x >= count - 1:
            k, w = count - 2, 1.0
        else:
            k = int(x)
            w = x - k
        for i in range(n):
            for d in range(3):
                a = par[TABLE_HEADER_SIZE + (k * n + i) * 3 + d]
                b = par[TABLE_HEADER_SIZE + ((k + 1) * n + i) * 3 + d]
                v = a + w * (b - a)
                if d == 0:
                    y[i] = v
                elif d == 1:
                    dy[i] = v
                else:
                    ddy[i] = v
    elif kind == SIGNAL_QUINTIC:
        # rest to rest: y = start + (goal - start) σ(τ), σ = 10τ³ - 15τ⁴ + 6τ⁵, τ = (t - t0)/T in [0, 1]
        T = par[QH.duration]
        tau = min(max((t - par[QH.t0]) / T, 0.0), 1.0)
        inside = 0.0 < (t - par[QH.t0]) / T < 1.0
        sigma = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        dsigma = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / T if inside else 0.0
        ddsigma = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T) if inside else 0.0
        for i in range(n):
            start = par[QUINTIC_HEADER_SIZE + i]
            delta = par[QUINTIC_HEADER_SIZE + n + i] - start
            y[i] = start + delta * sigma
            dy[i] = delta * dsigma
            ddy[i] = delta * ddsigma


class SignalData(NamedTuple):
    """A signal as the compiled loop takes it."""

    kind: int
    par: np.ndarray


class Signal:
    """A vector signal of ``n`` channels with a compiled evaluator."""

    kind: int
    n: int

    def pack(self) -> np.ndarray:
        raise NotImplementedError

    def compiled(self) -> SignalData:
        return SignalData(int(self.kind), np.ascontiguousarray(self.pack(), dtype=float))

    def scaled(self, factor: float) -> "Signal":
        """The signal times ``factor`` (the batch engine's per-run disturbance amplitude)."""
        raise NotImplementedError(f"{type(self).__name__} cannot be scaled")

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """y(t), ẏ(t), ÿ(t)."""
        y, dy, ddy = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        signal_eval(self.kind, self.pack(), float(t), y, dy, ddy)
        return y, dy, ddy

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """y, ẏ, ÿ at each of ``times``, as three (len(times), n) arrays: :meth:`evaluate`'s values,
        packed once (a signal's check at a run's start costs about a tenth of evaluating it time
        by time)."""
        times = np.asarray(times, dtype=float).ravel()
        data = self.compiled()
        values = np.empty((3, times.size, self.n))
        for k, t in enumerate(times.tolist()):
            signal_eval(data.kind, data.par, t, values[0, k], values[1, k], values[2, k])
        return values[0], values[1], values[2]


@dataclass(frozen=True)
class Term:
    """One term of a series: ``amplitude·exp(rate t)`` or ``amplitude·sin(rate t + phase)``."""

    channel: int
    shape: str  # "exp" or "sin"
    amplitude: float
    rate: float
    phase: float = 0.0

    def __post_init__(self):
        if self.shape not in ("exp", "sin"):
            raise ValueError(f"term shape must be 'exp' or 'sin', got {self.shape!r}")


@dataclass(frozen=True)
class SeriesSignal(Signal):
    """``y_i(t) = offset_i + Σ terms on channel i``."""

    offset: tuple[float, ...]
    terms: tuple[Term, ...] = field(default_factory=tuple)
    kind = SIGNAL_SERIES

    def __post_init__(self):
        for term in self.terms:
            if not 0 <= term.channel < len(self.offset):
                raise ValueError(f"term channel {term.channel} out of range for a {len(self.offset)}-channel signal")

    @property
    def n(self) -> int:  # type: ignore[override]
        return len(self.offset)

    def scaled(self, factor: float) -> "SeriesSignal":
        return SeriesSignal(tuple(factor * c for c in self.offset),
                            tuple(Term(t.channel, t.shape, factor * t.amplitude, t.rate, t.phase) for t in self.terms))

    def pack(self) -> np.ndarray:
        rows = [TERM.pack(channel=t.channel, shape=TERM_EXP if t.shape == "exp" else TERM_SIN, amplitude=t.amplitude,
                          rate=t.rate, phase=t.phase) for t in self.terms]
        rows.sort(key=lambda row: (row[TM.shape], row[TM.rate]))  # equal exponential rates adjacent (see signal_eval)
        flat = np.concatenate(rows) if rows else np.empty(0)
        return np.concatenate([SERIES_HEADER.pack(channels=self.n, terms=len(self.terms)),
                               np.asarray(self.offset, dtype=float), flat])


@dataclass(frozen=True, eq=False)
class TabulatedSignal(Signal):
    """Samples ``values[k, i, d]`` (d = 0, 1, 2 for y, ẏ, ÿ) at ``t0 + k h``."""

    t0: float
    h: float
    values: np.ndarray
    kind = SIGNAL_TABLE

    def __post_init__(self):
        v = np.asarray(self.values, dtype=float)
        if v.ndim != 3 or v.shape[2] != 3 or v.shape[0] < 2:
            raise ValueError(f"values must have shape (samples >= 2, channels, 3), got {v.shape}")
        if not self.h > 0:
            raise ValueError(f"h must be > 0, got {self.h}")
        object.__setattr__(self, "values", v)

    @property
    def n(self) -> int:  # type: ignore[override]
        return self.values.shape[1]

    def scaled(self, factor: float) -> "TabulatedSignal":
        return TabulatedSignal(self.t0, self.h, factor * self.values)

    def pack(self) -> np.ndarray:
        return np.concatenate([TABLE_HEADER.pack(channels=self.n, samples=self.values.shape[0], t0=self.t0, h=self.h),
                               self.values.ravel()])

    @classmethod
    def from_callable(cls, fn: Callable[[float], Sequence], t_final: float, h: float, t0: float = 0.0) -> "TabulatedSignal":
        """Sample ``fn(t)``, which returns y or a tuple (y, ẏ, ÿ), every ``h`` seconds.
        Missing derivatives are taken by central differences of y."""
        ts = t0 + h * np.arange(int(math.ceil((t_final - t0) / h)) + 2)
        first = fn(ts[0])
        full = isinstance(first, tuple) and len(first) == 3
        if full:
            vals = np.array([np.stack([np.atleast_1d(np.asarray(c, float)) for c in fn(t)], axis=-1) for t in ts])
            return cls(t0, h, vals)
        return cls.from_samples(ts, np.array([np.atleast_1d(np.asarray(fn(t), float)) for t in ts]))

    @classmethod
    def from_samples(cls, t: Sequence[float], y: np.ndarray, h: float | None = None) -> "TabulatedSignal":
        """A signal through samples (t_k, y_k) with derivatives from a C² cubic spline,
        resampled on a uniform grid of step ``h`` (default: the smallest sample spacing)."""
        from scipy.interpolate import CubicSpline

        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        if np.any(np.diff(t) <= 0):
            raise ValueError("sample times must be strictly increasing")
        spline = CubicSpline(t, y, axis=0)
        h = float(np.min(np.diff(t))) if h is None else h
        grid = t[0] + h * np.arange(int(round((t[-1] - t[0]) / h)) + 1)
        vals = np.stack([spline(grid), spline(grid, 1), spline(grid, 2)], axis=-1)
        return cls(float(t[0]), h, vals)


@dataclass(frozen=True)
class QuinticSignal(Signal):
    """Rest to rest from ``start`` to ``goal`` over ``duration`` seconds from ``t0`` by the
    quintic σ(τ) = 10τ³ - 15τ⁴ + 6τ⁵ (zero velocity and acceleration at both ends), then held."""

    start: tuple[float, ...]
    goal: tuple[float, ...]
    duration: float
    t0: float = 0.0
    kind = SIGNAL_QUINTIC

    def __post_init__(self):
        if len(self.start) != len(self.goal):
            raise ValueError(f"start and goal must have the same length, got {len(self.start)} and {len(self.goal)}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be > 0, got {self.duration}")

    @property
    def n(self) -> int:  # type: ignore[override]
        return len(self.start)

    def pack(self) -> np.ndarray:
        return np.concatenate([QUINTIC_HEADER.pack(channels=self.n, t0=self.t0, duration=self.duration),
                               np.asarray(self.start, dtype=float), np.asarray(self.goal, dtype=float)])


@dataclass(frozen=True)
class ZeroSignal(Signal):
    """A signal that is 0 on every channel."""

    channels: int
    kind = SIGNAL_ZERO

    @property
    def n(self) -> int:  # type: ignore[override]
        return self.channels

    def scaled(self, factor: float) -> "ZeroSignal":
        return self

    def pack(self) -> np.ndarray:
        return np.zeros(1)
