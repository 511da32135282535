r"""The compiled closed loop: plant + controller + reference + disturbance + sensor + integrator.

Everything about a run that is not a type is runtime data (packed parameter vectors and kind
codes), so the loop compiles once (and is cached on disk across processes); a sweep over gains,
models or initial states never recompiles.

Time stepping (fixed step)
--------------------------
Sample k is the state at t_k = t0 + k·dt (multiplied, not accumulated, so rounding does not
compound). At each control instant (every ``ctrl_every`` samples) the sensor reads the state,
the law computes τ, and τ is saturated and held (zero-order hold) until the next instant.
The metrics see every sample, as the paper's Simulink runs do. The disturbance is evaluated at
each integrator stage.

The adaptive Dormand-Prince 5(4) loop evaluates the law inside the right-hand side (continuous
time, no hold) and takes its samples from the dense output on a uniform grid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import inline_kernel, kernel

from ..controllers._common import workspace_shape
from ..controllers._dispatch import controller_torque
from ..metrics import metrics_update, saturation_update
from ..plants._dispatch import plant_forward
from ..signals import signal_eval

EULER, RK4, DOPRI5 = 0, 1, 2
OK, NONFINITE, LIMIT, SINGULAR, MAX_STEPS = 0, 1, 2, 3, 4

# layout of the configuration vector
(CFG_T0, CFG_DT, CFG_CTRL_EVERY, CFG_QUANTUM, CFG_VEL_MODE, CFG_VEL_ALPHA, CFG_THRESHOLD, CFG_LIMIT,
 CFG_KEEP, CFG_INTEGRATOR, CFG_RTOL, CFG_ATOL, CFG_T_FINAL, CFG_MAX_STEPS, CFG_SIZE) = range(15)
VEL_TRUE, VEL_DIFFERENCE = 0.0, 1.0

# rows of the held-control array H
(H_TAU, H_CMD, H_P0, H_P1, H_P2, H_S, H_QD, H_DQD, H_DDQD, H_QPREV, H_DQF, H_ROWS) = range(12)


def record_width(n: int) -> int:
    """Columns of a recorded sample: t, then q, q̇, q_d, q̇_d, s, τ, τ_part0..2 (n each)."""
    return 1 + 9 * n


@inline_kernel
def _accel(plant_kind, plant_par, dist_kind, dist_par, t, q, dq, tau, ddq, M, L, v):
    """q̈ = M(q)^-1 (τ + τ_d(t) - C q̇ - G) of the true plant; False if M is not positive definite.

    ``M`` and ``L`` are n x n scratch matrices, ``v`` a (6, n) scratch array."""
    f = v[2]
    if dist_kind != 0:
        signal_eval(dist_kind, dist_par, t, v[3], v[4], v[5])
        for i in range(q.shape[0]):
            f[i] = tau[i] + v[3, i]
    else:
        for i in range(q.shape[0]):
            f[i] = tau[i]
    return plant_forward(plant_kind, plant_par, q, dq, f, ddq, M, v[0], v[1], L)


@inline_kernel
def _control(sys_, t, qm, dqm, H, W):
    """Evaluate the law at time t on measured (qm, q̇m); write command, saturated τ, parts, s."""
    model_kind, model_par = sys_[2], sys_[3]
    ctrl_kind, ctrl_par = sys_[4], sys_[5]
    ref_kind, ref_par = sys_[6], sys_[7]
    tau_max = sys_[10]
    signal_eval(ref_kind, ref_par, t, H[H_QD], H[H_DQD], H[H_DDQD])
    controller_torque(ctrl_kind, ctrl_par, model_kind, model_par, t, qm, dqm, H[H_QD], H[H_DQD], H[H_DDQD],
                      H[H_CMD], H[H_P0:H_P2 + 1], H[H_S], W)
    for i in range(qm.shape[0]):
        c = H[H_CMD, i]
        H[H_TAU, i] = min(max(c, -tau_max[i]), tau_max[i])


@inline_kernel
def _measure(cfg, k, q, dq, H, qm, dqm):
    """Encoder quantisation and velocity by differencing (or the true state when ideal)."""
    n = q.shape[0]
    quantum = cfg[CFG_QUANTUM]
    for i in range(n):
        qm[i] = quantum * math.floor(q[i] / quantum + 0.5) if quantum > 0.0 else q[i]
    if cfg[CFG_VEL_MODE] == VEL_TRUE:
        for i in range(n):
            dqm[i] = dq[i]
        return
    period = cfg[CFG_DT] * cfg[CFG_CTRL_EVERY]
    alpha = cfg[CFG_VEL_ALPHA]
    for i in range(n):
        if k == 0:  # no earlier reading: start the difference quotient at the true velocity
            H[H_DQF, i] = dq[i]
        else:
            raw = (qm[i] - H[H_QPREV, i]) / period
            H[H_DQF, i] = alpha * H[H_DQF, i] + (1.0 - alpha) * raw
        H[H_QPREV, i] = qm[i]
        dqm[i] = H[H_DQF, i]


@kernel
def _record(out, row, t, q, dq, H):
    n = q.shape[0]
    out[row, 0] = t
    for i in range(n):
        out[row, 1 + i] = q[i]
        out[row, 1 + n + i] = dq[i]
        out[row, 1 + 2 * n + i] = H[H_QD, i]
        out[row, 1 + 3 * n + i] = H[H_DQD, i]
        out[row, 1 + 4 * n + i] = H[H_S, i]
        out[row, 1 + 5 * n + i] = H[H_TAU, i]
        out[row, 1 + 6 * n + i] = H[H_P0, i]
        out[row, 1 + 7 * n + i] = H[H_P1, i]
        out[row, 1 + 8 * n + i] = H[H_P2, i]


@inline_kernel
def _check_state(x, limit):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return NONFINITE
        if abs(x[i]) > limit:
            return LIMIT
    return OK


@njit(cache=True)
def run_fixed(sys_, cfg, k_begin, k_end, n_steps, x, H, acc, out):
    """Process samples k_begin <= k < k_end of a fixed-step run (n_steps steps, n_steps + 1 samples).

    ``x`` = [q, q̇] is advanced in place. Returns (status, next k); on a non-OK status the
    state that failed is not recorded and the run stops.
    """
    n = x.shape[0] // 2
    # all allocation happens here; the loop runs in a kernel without reference counting, where
    # taking a row view (kv[0], H[H_TAU]) costs nothing (under NRT each view costs two atomics)
    return _fixed_loop(sys_, cfg, k_begin, k_end, n_steps, x, H, acc, out, np.zeros((n, n)), np.zeros((n, n)),
                       np.zeros((6, n)), np.zeros(workspace_shape(n)), np.zeros((4, n)), np.zeros((4, n)),
                       np.zeros((5, n)))


@kernel
def _fixed_loop(sys_, cfg, k_begin, k_end, n_steps, x, H, acc, out, Ms, Ls, v, W, kq, kv, tmp):
    n = x.shape[0] // 2
    t0, dt = cfg[CFG_T0], cfg[CFG_DT]
    ctrl_every = int(cfg[CFG_CTRL_EVERY])
    keep = int(cfg[CFG_KEEP])
    limit = cfg[CFG_LIMIT]
    method = int(cfg[CFG_INTEGRATOR])
    tau_max = sys_[10]
    pk, pp, dk, dp = sys_[0], sys_[1], sys_[8], sys_[9]
    qm, dqm, e, qs, vs = tmp[0], tmp[1], tmp[2], tmp[3], tmp[4]
    q = x[:n]
    dq = x[n:]
    threshold = cfg[CFG_THRESHOLD]
    # countdowns instead of k % period: an integer division per step is measurable here
    to_control = (-k_begin) % ctrl_every
    to_keep = (-k_begin) % keep
    for k in range(k_begin, k_end):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            _measure(cfg, k, q, dq, H, qm, dqm)
            _control(sys_, t, qm, dqm, H, W)
            saturation_update(acc, H[H_CMD], tau_max)
        for i in range(n):
            e[i] = q[i] - H[H_QD, i]
        metrics_update(acc, t, e, H[H_TAU], dt if k < n_steps else 0.0, threshold)
        to_control -= 1
        if to_keep == 0:
            to_keep = keep
            _record(out, k // keep, t, q, dq, H)
        to_keep -= 1
        if k == n_steps:
            return OK, k + 1
        tau = H[H_TAU]
        if method == EULER:
            # semi-implicit (symplectic) Euler: velocity first, then position with the new velocity
            if not _accel(pk, pp, dk, dp, t, q, dq, tau, kv[0], Ms, Ls, v):
                return SINGULAR, k + 1
            for i in range(n):
                dq[i] += dt * kv[0, i]
                q[i] += dt * dq[i]
        else:
            if not _accel(pk, pp, dk, dp, t, q, dq, tau, kv[0], Ms, Ls, v):
                return SINGULAR, k + 1
            for i in range(n):
                kq[0, i] = dq[i]
                qs[i] = q[i] + 0.5 * dt * kq[0, i]
                vs[i] = dq[i] + 0.5 * dt * kv[0, i]
            if not _accel(pk, pp, dk, dp, t + 0.5 * dt, qs, vs, tau, kv[1], Ms, Ls, v):
                return SINGULAR, k + 1
            for i in range(n):
                kq[1, i] = vs[i]
                qs[i] = q[i] + 0.5 * dt * kq[1, i]
                vs[i] = dq[i] + 0.5 * dt * kv[1, i]
            if not _accel(pk, pp, dk, dp, t + 0.5 * dt, qs, vs, tau, kv[2], Ms, Ls, v):
                return SINGULAR, k + 1
            for i in range(n):
                kq[2, i] = vs[i]
                qs[i] = q[i] + dt * kq[2, i]
                vs[i] = dq[i] + dt * kv[2, i]
            if not _accel(pk, pp, dk, dp, t + dt, qs, vs, tau, kv[3], Ms, Ls, v):
                return SINGULAR, k + 1
            for i in range(n):
                q[i] += dt / 6.0 * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + vs[i])
                dq[i] += dt / 6.0 * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])
        status = _check_state(x, limit)
        if status != OK:
            return status, k + 1
    return OK, k_end


# ----------------------------------------------------------------------------------------------
# Adaptive Dormand-Prince 5(4), FSAL, with Hairer's 4th-order dense output (DOPRI5)
# ----------------------------------------------------------------------------------------------

_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
])
# error weights: 5th-order minus embedded 4th-order solution
_E = np.array([71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0])
# dense output (Hairer, Nørsett and Wanner, DOPRI5 "contd5")
_D = np.array([-12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0, -10690763975.0 / 1880347072.0,
               701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0])


@kernel
def _rhs(sys_, t, x, dx, H, W, Ms, Ls, v):
    """Closed-loop ẋ with the law evaluated at (t, x) (continuous time); False if singular."""
    n = x.shape[0] // 2
    q = x[:n]
    dq = x[n:]
    _control(sys_, t, q, dq, H, W)
    for i in range(n):
        dx[i] = dq[i]
    return _accel(sys_[0], sys_[1], sys_[8], sys_[9], t, q, dq, H[H_TAU], dx[n:], Ms, Ls, v)


@njit(cache=True)
def run_dopri5(sys_, cfg, x, H, acc, out, counters):
    """Adaptive DOPRI5 from t0 to t_final; samples (metrics, records) on the grid t0 + j·dt.

    ``counters`` receives [accepted steps, rejected steps, right-hand-side evaluations, samples].
    Returns (status, samples taken).
    """
    n = x.shape[0] // 2
    # allocate here, run the loop without reference counting (see run_fixed)
    return _dopri5_loop(sys_, cfg, x, H, acc, out, counters, np.zeros((n, n)), np.zeros((n, n)), np.zeros((6, n)),
                        np.zeros(workspace_shape(n)), np.zeros((7, 2 * n)), np.zeros((5, 2 * n)))


@kernel
def _dopri5_loop(sys_, cfg, x, H, acc, out, counters, Ms, Ls, v, W, K, tmp):
    m = x.shape[0]
    n = m // 2
    t0, t_final, grid = cfg[CFG_T0], cfg[CFG_T_FINAL], cfg[CFG_DT]
    rtol, atol = cfg[CFG_RTOL], cfg[CFG_ATOL]
    keep = int(cfg[CFG_KEEP])
    limit = cfg[CFG_LIMIT]
    max_steps = int(cfg[CFG_MAX_STEPS])
    threshold = cfg[CFG_THRESHOLD]
    n_samples = int(math.floor((t_final - t0) / grid + 1e-9)) + 1
    tau_max = sys_[10]
    y_new, ys, r5, yi = tmp[0], tmp[1], tmp[2], tmp[3]
    e = tmp[4, :n]
    t = t0
    if not _rhs(sys_, t, x, K[0], H, W, Ms, Ls, v):
        return SINGULAR, 0
    counters[2] += 1
    # sample 0 at the initial state
    for i in range(n):
        e[i] = x[i] - H[H_QD, i]
    metrics_update(acc, t0, e, H[H_TAU], grid if n_samples > 1 else 0.0, threshold)
    saturation_update(acc, H[H_CMD], tau_max)
    _record(out, 0, t0, x[:n], x[n:], H)
    j = 1
    # initial step: a small fraction of the scale of the solution (Hairer's heuristic, simplified)
    d0 = 0.0
    d1 = 0.0
    for i in range(m):
        sc = atol + rtol * abs(x[i])
        d0 += (x[i] / sc) ** 2
        d1 += (K[0, i] / sc) ** 2
    d0 = math.sqrt(d0 / m)
    d1 = math.sqrt(d1 / m)
    h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h = min(h, t_final - t0)
    steps = 0
    while t < t_final and j < n_samples:
        if steps >= max_steps:
            return MAX_STEPS, j
        steps += 1
        h = min(h, t_final - t)
        for st in range(1, 7):
            for i in range(m):
                acc_ = x[i]
                for l in range(st):
                    acc_ += h * _A[st, l] * K[l, i]
                ys[i] = acc_
            if st == 6:
                for i in range(m):
                    y_new[i] = ys[i]
            if not _rhs(sys_, t + _C[st] * h, ys, K[st], H, W, Ms, Ls, v):
                return SINGULAR, j
            counters[2] += 1
        err = 0.0
        for i in range(m):
            ei = 0.0
            for l in range(7):
                ei += _E[l] * K[l, i]
            sc = atol + rtol * max(abs(x[i]), abs(y_new[i]))
            err += (h * ei / sc) ** 2
        err = math.sqrt(err / m)
        if not math.isfinite(err):
            err = 1e10
        if err <= 1.0:
            counters[0] += 1
            t_new = t + h
            # dense-output coefficients for the step [t, t_new]
            for i in range(m):
                acc_ = 0.0
                for l in range(7):
                    acc_ += _D[l] * K[l, i]
                r5[i] = h * acc_
            while j < n_samples:
                tj = t0 + j * grid
                if tj > t_new + 1e-12 * max(1.0, abs(t_new)):
                    break
                th = (tj - t) / h
                th1 = 1.0 - th
                for i in range(m):
                    ydiff = y_new[i] - x[i]
                    bspl = h * K[0, i] - ydiff
                    yi[i] = x[i] + th * (ydiff + th1 * (bspl + th * ((ydiff - h * K[6, i] - bspl) + th1 * r5[i])))
                _control(sys_, tj, yi[:n], yi[n:], H, W)
                saturation_update(acc, H[H_CMD], tau_max)
                for i in range(n):
                    e[i] = yi[i] - H[H_QD, i]
                metrics_update(acc, tj, e, H[H_TAU], grid if j + 1 < n_samples else 0.0, threshold)
                if j % keep == 0:
                    _record(out, j // keep, tj, yi[:n], yi[n:], H)
                j += 1
            for i in range(m):
                x[i] = y_new[i]
                K[0, i] = K[6, i]  # first same as last
            t = t_new
            status = _check_state(x, limit)
            if status != OK:
                return status, j
            fac = 0.9 * err ** (-0.2) if err > 0.0 else 5.0
            h = h * min(5.0, max(0.2, fac))
        else:
            counters[1] += 1
            h = h * max(0.2, 0.9 * err ** (-0.2))
        if h < 1e-14 * max(1.0, abs(t)):
            return MAX_STEPS, j
    counters[3] = j
    return OK, j
