r"""An exciting trajectory: a finite Fourier series per joint (Swevers, Ganseman et al. 1997).

.. math::
    q_i(t) = q_{0,i} + \sum_{l=1}^{L} \frac{a_{il}}{\omega_f l}\sin(\omega_f l t)
                                    - \frac{b_{il}}{\omega_f l}\cos(\omega_f l t)

(q̇ and q̈ by differentiating the sum), periodic with T_f = 2π/ω_f, so that repeating it averages
the noise and its spectrum is known. q, q̇, q̈ are linear in the coefficients (a, b, q0), so the
limits are linear constraints on a grid over one period: q within the URDF's position limits less
``margin`` (rad), |q̇| within the velocity limits times (1 - ``velocity_margin``), |q̈| within the
stated ``acceleration`` limit, and the trajectory starts at rest (q̇(0) = 0, q̈(0) = 0). The
coefficients minimise log cond(W_b) of the stacked base regressor (inertial and friction) over the
grid (SciPy's SLSQP from a random start scaled into the limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import ParameterError
from .base import base_parameters, random_states
from .regressor import full_regressor, parameter_names


@dataclass(frozen=True)
class ExciteOptions:
    """period (s, T_f), harmonics (L), periods (repetitions written), margin (rad inside the
    position limits), velocity_margin (fraction below the velocity limits), acceleration
    (rad/s², the stated limit), grid (points per period for the optimisation), rate (Hz of
    excite.csv), iterations (of SLSQP), friction_smoothing (ε), seed."""

    period: float = 10.0
    harmonics: int = 5
    periods: int = 2
    margin: float = 0.1
    velocity_margin: float = 0.2
    acceleration: float = 5.0
    grid: int = 100
    rate: float = 500.0
    iterations: int = 40
    friction_smoothing: float = 1e-2
    seed: int = 0

    def __post_init__(self):
        for name in ("period", "acceleration", "rate", "friction_smoothing"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ParameterError(f"excite: {name} must be a number > 0, got {v!r}")
        for name, lo in (("harmonics", 1), ("periods", 1), ("grid", 20), ("iterations", 0)):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= lo):
                raise ParameterError(f"excite: {name} must be an integer >= {lo}, got {v!r}")
        if not (0 <= self.margin) or not (0 <= self.velocity_margin < 1):
            raise ParameterError(f"excite: margin must be >= 0 rad and velocity_margin in [0, 1), got {self.margin!r}, "
                                 f"{self.velocity_margin!r}")


def basis(t: np.ndarray, period: float, L: int):
    """Matrices S_q, S_v, S_a (len(t) × 2L) with q - q0 = S_q [a; b], q̇ = S_v [a; b], q̈ = S_a [a; b]."""
    w = 2 * np.pi / period * np.arange(1, L + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return np.hstack([s / w, -c / w]), np.hstack([c, s]), np.hstack([-s * w, c * w])


@dataclass(frozen=True)
class Excitation:
    coefficients: np.ndarray  # (n, 2L): a then b
    q0: np.ndarray
    options: ExciteOptions
    condition_before: float
    condition_after: float
    limits: dict

    def sample(self, t: np.ndarray):
        Sq, Sv, Sa = basis(t, self.options.period, self.options.harmonics)
        C = self.coefficients
        return self.q0 + Sq @ C.T, Sv @ C.T, Sa @ C.T


def excite(arm, options: ExciteOptions = ExciteOptions()) -> Excitation:
    """Optimise the Fourier coefficients for ``arm`` (a RobotArm)."""
    from scipy.optimize import minimize
    from threadpoolctl import threadpool_limits

    model, n, L = arm.model, arm.n, options.harmonics
    lo, hi = arm.position_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi) + options.margin
    hi = np.where(np.isfinite(hi), hi, np.pi) - options.margin
    if np.any(hi <= lo):
        j = int(np.argmax(hi <= lo))
        raise ParameterError(f"excite: margin {options.margin:g} rad leaves no range on joint {j + 1}")
    vmax = arm.velocity_limits
    vmax = np.where(np.isfinite(vmax) & (vmax > 0), vmax, 2.0) * (1 - options.velocity_margin)
    amax = np.full(n, options.acceleration)
    t = np.linspace(0.0, options.period, options.grid, endpoint=False)
    Sq, Sv, Sa = basis(t, options.period, L)
    names = parameter_names(n)
    structure = base_parameters(full_regressor(model, *random_states(lo, hi, vmax, max(40, 8 * n), options.seed),
                                               options.friction_smoothing), names)

    def unpack(p):
        return p[: 2 * L * n].reshape(n, 2 * L), p[2 * L * n :]

    def cond(p):
        C, q0 = unpack(p)
        W = full_regressor(model, q0 + Sq @ C.T, Sv @ C.T, Sa @ C.T, options.friction_smoothing)[:, structure.independent]
        s = np.linalg.svd(W, compute_uv=False)
        return np.log(s[0] / max(s[-1], 1e-300))

    # linear constraints: per joint i, lo <= q0_i + Sq c_i <= hi, |Sv c_i| <= vmax_i, |Sa c_i| <= amax_i,
    # and at rest at t = 0 (Sv[0] c_i = 0, Sa[0] c_i = 0)
    rows, bounds_lo, bounds_hi = [], [], []
    P = 2 * L * n + n
    for i in range(n):
        for S, lo_i, hi_i, with_q0 in ((Sq, lo[i], hi[i], True), (Sv, -vmax[i], vmax[i], False), (Sa, -amax[i], amax[i], False)):
            block = np.zeros((S.shape[0], P))
            block[:, 2 * L * i : 2 * L * (i + 1)] = S
            if with_q0:
                block[:, 2 * L * n + i] = 1.0
            rows.append(block)
            bounds_lo.append(np.full(S.shape[0], lo_i))
            bounds_hi.append(np.full(S.shape[0], hi_i))
    A = np.vstack(rows)
    blo, bhi = np.concatenate(bounds_lo), np.concatenate(bounds_hi)
    E = np.zeros((2 * n, P))
    for i in range(n):
        E[2 * i, 2 * L * i : 2 * L * (i + 1)] = Sv[0]
        E[2 * i + 1, 2 * L * i : 2 * L * (i + 1)] = Sa[0]
    # start: random coefficients, at rest at t = 0, scaled into the limits around mid-range
    rng = np.random.default_rng(options.seed)
    C0 = rng.normal(size=(n, 2 * L))
    C0 -= (np.linalg.pinv(E[:, : 2 * L * n]) @ (E[:, : 2 * L * n] @ C0.ravel())).reshape(n, 2 * L)
    mid = 0.5 * (lo + hi)
    q_span = np.abs(Sq @ C0.T).max(axis=0)
    v_span = np.abs(Sv @ C0.T).max(axis=0)
    a_span = np.abs(Sa @ C0.T).max(axis=0)
    k = 0.9 * np.min(np.vstack([0.5 * (hi - lo) / q_span, vmax / v_span, amax / a_span]), axis=0)
    p0 = np.r_[(C0 * k[:, None]).ravel(), mid]
    cons = [dict(type="ineq", fun=lambda p: A @ p - blo, jac=lambda p: A),
            dict(type="ineq", fun=lambda p: bhi - A @ p, jac=lambda p: -A),
            dict(type="eq", fun=lambda p: E @ p, jac=lambda p: E)]
    with threadpool_limits(1, "blas"):
        before = float(np.exp(cond(p0)))
        if options.iterations > 0:
            sol = minimize(cond, p0, method="SLSQP", constraints=cons, options=dict(maxiter=options.iterations))
            p = sol.x if np.all(A @ sol.x >= blo - 1e-9) and np.all(A @ sol.x <= bhi + 1e-9) and cond(sol.x) < cond(p0) else p0
        else:
            p = p0
        after = float(np.exp(cond(p)))
    C, q0 = unpack(p)
    return Excitation(coefficients=C, q0=q0, options=options, condition_before=before, condition_after=after,
                      limits=dict(position_lower=lo.tolist(), position_upper=hi.tolist(), velocity=vmax.tolist(),
                                  acceleration=amax.tolist()))


def write_excitation(exc: Excitation, out) -> None:
    """``excite.csv`` (t, q1..qn: a ``[reference] type = "table"`` file) and ``excite.json``."""
    from .._io import atomic_write, output_set, write_json

    o = exc.options
    t = np.arange(0.0, o.period * o.periods, 1.0 / o.rate)
    q, dq, ddq = exc.sample(t)
    n = q.shape[1]
    head = ",".join(["t"] + [f"q{i}" for i in range(1, n + 1)])
    with output_set(out) as tmp:
        atomic_write(tmp / "excite.csv", lambda fh: np.savetxt(fh, np.c_[t, q], delimiter=",", header=head,
                                                                 comments="", fmt="%.10g"))
        write_json(tmp / "excite.json", dict(
            condition_number=dict(before=exc.condition_before, after=exc.condition_after),
            period=o.period, harmonics=o.harmonics, periods=o.periods, rate=o.rate, margin=o.margin,
            velocity_margin=o.velocity_margin, acceleration=o.acceleration, limits=exc.limits,
            q0=exc.q0.tolist(), coefficients=dict(a=exc.coefficients[:, : o.harmonics].tolist(),
                                                   b=exc.coefficients[:, o.harmonics :].tolist()),
            reached=dict(position_min=q.min(axis=0).tolist(), position_max=q.max(axis=0).tolist(),
                         velocity_max=np.abs(dq).max(axis=0).tolist(), acceleration_max=np.abs(ddq).max(axis=0).tolist())))
