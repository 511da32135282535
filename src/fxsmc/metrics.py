r"""Performance metrics of Table 3, accumulated sample by sample.

One compiled accumulator serves the fixed-step loop (every integration step is a sample, as in
the paper's Simulink runs) and the adaptive integrator (samples on a uniform grid of its dense
output), and :func:`metrics_from_samples` applies it to arrays.

* settling time: the first sample time after which |e_i| < threshold for good (Table 3 uses 1e-4)
* torque range per joint; the largest per-sample change |τ_i,k - τ_i,k-1| and when it happens
* total variation, eq. (73): Σ_k |τ_k+1 - τ_k|, summed over joints (also given per joint)
* MAE: mean of |e_i| over samples and joints (also per joint)
* energy, eq. (74): ``energy_integral`` = ∫ τᵀτ dt, and ``energy_sum`` = Σ_k τ_kᵀτ_k without
  the factor dt, the reading that fits Table 3's magnitudes (paper-notes item 13)
* beyond the paper: the fraction of control periods at the torque limit, and the chattering,
  the mean |Δτ_i| per control period after convergence (null if joint i never settles)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from ._jit import inline_kernel, kernel
from ._layout import Layout

# accumulator layout: per-joint blocks of n (block b, joint i at b*n + i), then the scalars
ACCUMULATOR_BLOCKS = Layout("settle", "tmin", "tmax", "tv", "abs_e", "jump", "jump_t", "sat", "prev",
                            "chatter_sum", "chatter_count", "chatter_prev")
ACCUMULATOR_SCALARS = Layout("energy_sum", "energy_int", "count", "ctrl_count", "last_t")
B, S = ACCUMULATOR_BLOCKS.index, ACCUMULATOR_SCALARS.index
(SETTLE, TMIN, TMAX, TV, ABS_E, JUMP, JUMP_T, SAT, PREV, CHAT_SUM, CHAT_COUNT, CHAT_PREV) = B
N_BLOCKS = ACCUMULATOR_BLOCKS.size
(ENERGY_SUM, ENERGY_INT, COUNT, CTRL_COUNT, LAST_T) = S
N_SCALARS = ACCUMULATOR_SCALARS.size


def new_accumulator(n: int) -> np.ndarray:
    acc = np.zeros(N_BLOCKS * n + N_SCALARS)
    acc[SETTLE * n : (SETTLE + 1) * n] = np.nan
    acc[TMIN * n : (TMIN + 1) * n] = np.inf
    acc[TMAX * n : (TMAX + 1) * n] = -np.inf
    acc[JUMP_T * n : (JUMP_T + 1) * n] = np.nan
    return acc


@inline_kernel
def metrics_update(acc, t, e, tau, dt_next, threshold):
    """Add one sample (t, e, τ); ``dt_next`` is the time τ is held until the next sample."""
    n = e.shape[0]
    base = N_BLOCKS * n
    first = acc[base + COUNT] == 0.0
    sq = 0.0
    for i in range(n):
        if not abs(e[i]) < threshold:  # a NaN error is never settled
            acc[SETTLE * n + i] = np.nan
        elif math.isnan(acc[SETTLE * n + i]):
            acc[SETTLE * n + i] = t
        ti = tau[i]
        acc[TMIN * n + i] = min(acc[TMIN * n + i], ti)
        acc[TMAX * n + i] = max(acc[TMAX * n + i], ti)
        acc[ABS_E * n + i] += abs(e[i])
        if not first:
            jump = abs(ti - acc[PREV * n + i])
            acc[TV * n + i] += jump
            if jump > acc[JUMP * n + i]:
                acc[JUMP * n + i] = jump
                acc[JUMP_T * n + i] = t
        acc[PREV * n + i] = ti
        sq += ti * ti
    acc[base + ENERGY_SUM] += sq
    acc[base + ENERGY_INT] += sq * dt_next
    acc[base + COUNT] += 1.0
    acc[base + LAST_T] = t


@inline_kernel
def control_update(acc, tau_cmd, tau, tau_max, e, threshold):
    """Add one control instant: the joints whose command reached the torque limit, and the
    chattering, the change |Δτ_i| of the applied torque from the previous control instant,
    summed since the last instant at which |e_i| was not below the threshold (so its mean is
    the chattering per control period after convergence)."""
    n = tau_cmd.shape[0]
    base = N_BLOCKS * n
    first = acc[base + CTRL_COUNT] == 0.0
    for i in range(n):
        if abs(tau_cmd[i]) >= tau_max[i]:
            acc[SAT * n + i] += 1.0
        if not abs(e[i]) < threshold:
            acc[CHAT_SUM * n + i] = 0.0
            acc[CHAT_COUNT * n + i] = 0.0
        elif not first:
            acc[CHAT_SUM * n + i] += abs(tau[i] - acc[CHAT_PREV * n + i])
            acc[CHAT_COUNT * n + i] += 1.0
        acc[CHAT_PREV * n + i] = tau[i]
    acc[base + CTRL_COUNT] += 1.0


def _opt(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


@dataclass(frozen=True)
class Metrics:
    """The numbers of Table 3 for one run. Lists are per joint."""

    settling_time: list
    torque_min: list
    torque_max: list
    max_torque_jump: list
    max_torque_jump_time: list
    total_variation: float
    total_variation_per_joint: list
    mae: float
    mae_per_joint: list
    energy_sum: float
    energy_integral: float
    saturated_fraction: list
    samples: int
    settling_threshold: float
    chattering: list | None = None

    @classmethod
    def from_accumulator(cls, acc: np.ndarray, n: int, threshold: float) -> "Metrics":
        def block(b):
            return acc[b * n : (b + 1) * n]

        base = N_BLOCKS * n
        count = int(acc[base + COUNT])
        ctrl = acc[base + CTRL_COUNT]
        abs_e = block(ABS_E) / max(count, 1)
        return cls(
            settling_time=[_opt(v) for v in block(SETTLE)],
            torque_min=block(TMIN).tolist(),
            torque_max=block(TMAX).tolist(),
            max_torque_jump=block(JUMP).tolist(),
            max_torque_jump_time=[_opt(v) for v in block(JUMP_T)],
            total_variation=float(block(TV).sum()),
            total_variation_per_joint=block(TV).tolist(),
            mae=float(abs_e.mean()),
            mae_per_joint=abs_e.tolist(),
            energy_sum=float(acc[base + ENERGY_SUM]),
            energy_integral=float(acc[base + ENERGY_INT]),
            saturated_fraction=(block(SAT) / ctrl).tolist() if ctrl > 0 else [0.0] * n,
            samples=count,
            settling_threshold=threshold,
            chattering=[float(a / c) if c > 0 else None for a, c in zip(block(CHAT_SUM), block(CHAT_COUNT))],
        )

    def to_dict(self) -> dict:
        """The metrics as JSON-ready values: a non-finite number (an energy that overflowed, the
        torque range of a run whose state blew up) becomes None, and its name is listed under
        ``"nonfinite"``, since JSON has no NaN or inf."""
        data = asdict(self)
        bad = [key for key, value in data.items() if not _all_finite(value)]
        out = {key: _finite_or_none(value) for key, value in data.items()}
        out["nonfinite"] = bad
        return out

    @property
    def finite(self) -> bool:
        """Whether every metric is a finite number (settling times that never came are None,
        which is not a failure)."""
        return all(_all_finite(value) for value in asdict(self).values())


def _all_finite(value) -> bool:
    if isinstance(value, list):
        return all(_all_finite(v) for v in value)
    return value is None or math.isfinite(value)


def _finite_or_none(value):
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value if value is None or math.isfinite(value) else None


def metrics_from_samples(t, e, tau, threshold: float = 1e-4) -> Metrics:
    """Metrics of sampled arrays t (N,), e (N, n), τ (N, n), with τ_k held over [t_k, t_k+1)."""
    t = np.ascontiguousarray(t, dtype=float)
    e = np.ascontiguousarray(np.atleast_2d(e), dtype=float)
    tau = np.ascontiguousarray(np.atleast_2d(tau), dtype=float)
    n = e.shape[1]
    acc = new_accumulator(n)
    _accumulate(acc, t, e, tau, threshold)
    return Metrics.from_accumulator(acc, n, threshold)


@kernel
def _accumulate(acc, t, e, tau, threshold):
    for k in range(t.shape[0]):
        dt_next = t[k + 1] - t[k] if k + 1 < t.shape[0] else 0.0
        metrics_update(acc, t[k], e[k], tau[k], dt_next, threshold)
