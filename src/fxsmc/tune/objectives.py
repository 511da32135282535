"""Objectives and constraints of one trial, aggregated over the robustness set of starts.

Per run, from :class:`~fxsmc.BatchResult`, then over the runs (starts):

=================  ======================================================  ===========
objective          per run                                                  over starts
=================  ======================================================  ===========
settling_time      max_i T_i, the time after which every joint stays settled  worst (max)
chattering         max_i of the mean |Δτ_i| per control period after          mean
                   convergence (N m per period)
total_variation    Σ_i Σ_k |τ_i,k+1 - τ_i,k| (eq. 73)                         mean
peak_torque        max_i max_t |τ_i|                                          worst (max)
energy             ∫ τᵀτ dt (eq. 74)                                          mean
mae                mean absolute tracking error over joints and steps         mean
=================  ======================================================  ===========

Worst case for the two that a user states as a guarantee ("converges within", "never exceeds");
mean for the rest, which are costs. The aggregates use only the runs that settled; where none
did, the objective is :data:`UNKNOWN` (the trial is infeasible anyway, see :func:`constraints`).

A run has settled when it ended "ok" and every joint stayed within the settling threshold over
at least the last :data:`HOLD` of the horizon: a joint that enters the band in the last samples
has not shown that it stays there.

A trial is feasible when all three constraints are <= 0 (Optuna's convention):

- ``torque``: max over runs and joints of |τ_i| / limit_i - 1 (the user-defined range);
- ``saturated``: the largest fraction of control periods at the scenario's saturation limit;
- ``unsettled``: the fraction of runs that diverged, failed, or left a joint unsettled.
"""

from __future__ import annotations

import numpy as np

OBJECTIVES = ("settling_time", "chattering", "total_variation", "peak_torque", "energy", "mae")
CONSTRAINTS = ("torque", "saturated", "unsettled")
WORST = ("settling_time", "peak_torque")
#: the fraction of the horizon a settled run must have spent in the band at the end
HOLD = 0.1
#: the value of an objective that no settled run measured (large and finite: samplers need numbers)
UNKNOWN = 1e12


def per_run(batch) -> dict[str, np.ndarray]:
    """Each objective's value per run (NaN where undefined)."""
    with np.errstate(invalid="ignore"):
        return {
            "settling_time": np.max(batch.settling_time, axis=1),
            "chattering": np.max(batch.chattering, axis=1),
            "total_variation": np.asarray(batch.total_variation, dtype=float),
            "peak_torque": batch.peak_torque,
            "energy": np.asarray(batch.energy_integral, dtype=float),
            "mae": np.asarray(batch.mae, dtype=float),
        }


def deadline(t0: float, t_final: float) -> float:
    """The time by which a run must have settled: t_final - HOLD (t_final - t0)."""
    return t_final - HOLD * (t_final - t0)


def settled(batch, by: float) -> np.ndarray:
    """Runs that ended "ok" with every joint settled by the time ``by``."""
    with np.errstate(invalid="ignore"):
        late = np.max(batch.settling_time, axis=1) > by
    return batch.settled & ~late


def aggregate(batch, by: float, names=OBJECTIVES) -> dict[str, float]:
    """The objectives over the runs that settled (worst or mean, see the module's table)."""
    runs = per_run(batch)
    ok = settled(batch, by)
    out = {}
    for name in names:
        values = runs[name][ok]
        values = values[np.isfinite(values)]
        if values.size == 0:
            out[name] = UNKNOWN
        else:
            out[name] = float(values.max() if name in WORST else values.mean())
    return out


def constraints(batch, torque_limit: np.ndarray, by: float) -> dict[str, float]:
    """The three constraint values (feasible where all are <= 0)."""
    peak = np.maximum(np.abs(batch.torque_min), np.abs(batch.torque_max))  # (runs, n)
    with np.errstate(invalid="ignore"):
        ratio = np.nan_to_num(peak / torque_limit[None, :], nan=UNKNOWN, posinf=UNKNOWN)
    saturated = np.nan_to_num(batch.saturated_fraction, nan=1.0)
    return {
        "torque": float(ratio.max() - 1.0),
        "saturated": float(saturated.max()),
        "unsettled": float(1.0 - settled(batch, by).mean()),
    }


def infeasible_constraints() -> dict[str, float]:
    """The constraints of a trial whose gains the law rejects (no run at all)."""
    return dict.fromkeys(CONSTRAINTS, 1.0)


def feasible(cons: dict[str, float]) -> bool:
    return all(v <= 0.0 for v in cons.values())
