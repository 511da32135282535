r"""The batch engine's SIMD lanes for an n-joint robot: 8 runs side by side under FCFSMC (30-35,
67) or Fixed TSMC (70), fixed step (RK4 or semi-implicit Euler, generated from their tableaus),
exact sensor, ideal actuator, no per-run disturbance scale and no kept trajectories.

The plant's ABA and the nominal model's M0, C0 q̇, G0 (eq. 11) are the robot's straight-line
graphs printed over the lanes (:mod:`fxsmc.plants.straight_lanes`), reached through function
pointers of one signature, so this engine compiles once for every robot (and any n) and a new
robot compiles only its two lane kernels. The law is the generic law's per-joint pieces
(:func:`~fxsmc.controllers.fcfsmc.surface_terms`, :func:`~fxsmc.controllers.fcfsmc.robust_gain`,
:func:`~fxsmc.controllers.fcfsmc.boundary_layer_torque`) in a loop over the lanes; at p = 0.5,
q = 1.5 they are given the exponents as literals, so the exponent tests fold away at compile
time and no pow remains (one body of the formulas, two compiled forms). The metrics are
:func:`fxsmc.metrics.metrics_update` and :func:`~fxsmc.metrics.control_update` per lane.

What differs from the generic loop (:mod:`._loop`), and nothing else:

* q̈ comes from ABA (the straight-line ``forward_graph``) where the generic loop solves
  M q̈ = f - C q̇ - G by Cholesky: the same dynamics by another algorithm, equal to rounding
  (about 1e-13 relative, tests/test_lanes_robot.py);
* sin and cos are :func:`._lanes.sincos` (within an ulp of libm);
* the reference and the disturbance are evaluated once per step for the 8 lanes.

A table of lane rows holds quantity k of lane l at ``T[k * LANES + l]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import _cached
from .._kinds import (INTEGRATOR_EULER, SIGNAL_ZERO, STATUS_OK,
                      STATUS_REFERENCE_NONFINITE, STATUS_SINGULAR, STATUS_TORQUE_NONFINITE)
from ..controllers.fcfsmc import boundary_layer_torque, robust_gain, surface_terms
from ..functions import _sig
from ..metrics import control_update, metrics_update
from ..plants.straight_lanes import FT, TT
from ..signals import signal_eval
from ._lanes import LANES, LW, lane_state_status
from ._lane_stages import lane_euler, lane_step
from .tableaus import RK4_A, RK4_B, RK4_B_DENOMINATOR, RK4_C, RK4_STAGES

#: rows of the law's lane table, per joint: s, (K1 F^p + K2 H^q) ė, τ0, τ1
LAW_S, LAW_V, LAW_T0, LAW_T1 = 0, 1, 2, 3
LAW_BLOCKS = 4


def _inline(fn):
    # division by zero gives inf/nan instead of raising: a raise is a branch in every lane loop
    return _cached(njit(_nrt=False, inline="always", error_model="numpy")(fn))


@_inline
def _robot_inputs(ctx, t):
    """The stage's input besides the state: the held torque plus τ_d(t) into the rows f of ABA's
    table (once per node of the tableau)."""
    kf, Zf, ft, held, dist_kind, dist_par, dist = ctx
    L = LANES
    n = dist.shape[1]
    f = ft[FT.f]
    if dist_kind != SIGNAL_ZERO:
        signal_eval(dist_kind, dist_par, t, dist[0], dist[1], dist[2])
        for i in range(n):
            d = dist[0, i]
            for l in range(L):
                Zf[(f + i) * L + l] = held[i * L + l] + d
    else:
        for i in range(n):
            for l in range(L):
                Zf[(f + i) * L + l] = held[i * L + l]
    return 0.0


@_inline
def _robot_begin(ctx, inp, src, so, first):
    """ABA over the 8 lanes at the stage state, which is ABA's own rows q, q̇ (the generated step
    writes the next stage state there); at the first stage the state is copied in from ``src``."""
    kf, Zf, ft = ctx[0], ctx[1], ctx[2]
    L = LANES
    if first:
        q = ft[FT.q]
        for a in range(2 * ctx[6].shape[1]):
            for l in range(L):
                Zf[(q + a) * L + l] = src[(so + a) * L + l]
    kf(Zf)


@_inline
def _robot_slopes(ctx, inp, src, so, groups, i, l):
    """(q̇_i, q̈_i) of lane l: the stage state's velocity and ABA's acceleration (a pivot that is not
    positive has cleared the lane's ok row)."""
    Zf, ft = ctx[1], ctx[2]
    return Zf[(ft[FT.dq] + i) * LANES + l], Zf[(ft[FT.ddq] + i) * LANES + l]


# the state is n groups of 2 rows (q_i, q̇_i); the steps are generated from the tableaus
# (._lane_stages), in the fused form, over the kernels above
_step_rk4 = lane_step("_step_rk4", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, 2, _robot_inputs, _robot_begin,
                      _robot_slopes)
_step_euler = lane_euler("_step_euler", 2, _robot_inputs, _robot_begin, _robot_slopes)


@_inline
def _law(half, fcfsm, lp, G, X, Zt, tt, ref, LAW, CMD, m0s, acc):
    """τ of eqs. (30)-(35), (67) (or 70) of every lane into CMD, in the order of
    controllers.fcfsmc.fixed_time_smc_law. ``half``: p = 0.5, q = 1.5 as literals (see the module
    docstring); ``fcfsm``: the surface (25), else (27); ``acc`` scratch of 4 LANES."""
    L = LANES
    n = G.shape[1]
    p = 0.5 if half else lp[LW.p]
    qq = 1.5 if half else lp[LW.q]
    delta, r, l1, l2, l3 = lp[LW.delta], lp[LW.r], lp[LW.l1], lp[LW.l2], lp[LW.l3]
    tM, tcq, tg = tt[TT.M], tt[TT.cq], tt[TT.g]
    S, V, T0, T1 = LAW_S * n, LAW_V * n, LAW_T0 * n, LAW_T1 * n
    for i in range(n):
        qd, dqd = ref[0, i], ref[1, i]
        k0, k1, k2 = G[0, i], G[1, i], G[2, i]
        for l in range(L):
            s, v = surface_terms(X[i * L + l] - qd, X[(n + i) * L + l] - dqd, fcfsm, p, qq, delta, l1, l2, l3, k1, k2)
            LAW[(S + i) * L + l] = s
            LAW[(V + i) * L + l] = v
            LAW[(T0 + i) * L + l] = Zt[(tcq + i) * L + l] + Zt[(tg + i) * L + l]
        for l in range(L):  # its own loop: sig^r is a pow call (r = 1.2 of Table 1), which LLVM does not vectorise
            LAW[(T1 + i) * L + l] = -k0 * _sig(LAW[(S + i) * L + l], r)
    # eqs. (31), (32): τ0 += M0 q̈_d, τ1 -= M0 v (controllers._common.matvec_add, M0 of apply_m0_reading);
    # the lanes innermost (a vector of 8), each lane's sum over j in the generic order
    for i in range(n):
        for l in range(L):
            acc[l] = 0.0
            acc[L + l] = 0.0
        for j in range(n):
            ddqd = ref[2, j]
            for l in range(L):
                mij = (m0s if i == j else 0.0) if m0s > 0.0 else Zt[(tM + i * n + j) * L + l]
                acc[l] += mij * ddqd
                acc[L + l] += mij * LAW[(V + j) * L + l]
        for l in range(L):
            LAW[(T0 + i) * L + l] += 1.0 * acc[l]
            LAW[(T1 + i) * L + l] += -1.0 * acc[L + l]
    # ||q||, ||q̇||, ||τ0 + τ1||, ||s|| (controllers._common.norm, norm_sum), summed over i in order
    for l in range(4 * L):
        acc[l] = 0.0
    for i in range(n):
        for l in range(L):
            qi, dqi = X[i * L + l], X[(n + i) * L + l]
            x = LAW[(T0 + i) * L + l] + LAW[(T1 + i) * L + l]
            si = LAW[(S + i) * L + l]
            acc[l] += qi * qi
            acc[L + l] += dqi * dqi
            acc[2 * L + l] += x * x
            acc[3 * L + l] += si * si
    gamma, s0, kk, b0, b1, b2 = lp[LW.gamma], lp[LW.s0], lp[LW.k], lp[LW.b0], lp[LW.b1], lp[LW.b2]
    for l in range(L):
        u = robust_gain(kk, b0, b1, b2, gamma, math.sqrt(acc[l]), math.sqrt(acc[L + l]), math.sqrt(acc[2 * L + l]))
        acc[l] = u
        acc[L + l] = math.sqrt(acc[3 * L + l]) + s0  # the denominator of eq. (67)
    for i in range(n):
        for l in range(L):
            t2 = boundary_layer_torque(LAW[(S + i) * L + l], acc[L + l], acc[l])
            CMD[i * L + l] = LAW[(T0 + i) * L + l] + LAW[(T1 + i) * L + l] + t2


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _finish(A, accs, codes, done, run_of, alive, l, code, k):
    r = run_of[l]
    for j in range(accs.shape[1]):
        accs[r, j] = A[l, j]
    codes[r] = code
    done[r] = k
    alive[l] = False


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _block(kf, kt, ft, tt, first, runs_total, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max,
           cfg, x0, accs, codes, done, Zf, Zt, X, K, HELD, CMD, LAW, ref, dist, e, tau, cmd, acc, A, run_of, alive):
    """Runs first .. first + LANES - 1 (the last lanes repeat the last run past the end); every
    buffer after ``done`` is this block's own (:func:`run_robot_lanes` allocates them)."""
    L = LANES
    n = x0.shape[2]
    t0, dt, ctrl_every, thr, limit = cfg.t0, cfg.dt, cfg.ctrl_every, cfg.threshold, cfg.divergence_limit
    n_samples = int(math.floor((cfg.t_final - cfg.t0) / cfg.dt + 1e-9)) + 1
    n_steps = n_samples - 1
    euler = cfg.integrator == INTEGRATOR_EULER
    tq, tdq, fok = tt[TT.q], tt[TT.dq], ft[FT.ok]
    for l in range(L):
        r = min(first + l, runs_total - 1)
        run_of[l] = r
        alive[l] = first + l < runs_total
        for j in range(pars.shape[1]):
            Zf[j * L + l] = pars[r, j]
            Zt[j * L + l] = nom[j]
        for i in range(n):
            X[i * L + l] = x0[r, 0, i]
            X[(n + i) * L + l] = x0[r, 1, i]
        Zf[fok * L + l] = 1.0
        for j in range(accs.shape[1]):
            A[l, j] = accs[r, j]
    fcfsm = lp[LW.fcfsm] > 0.0
    half = lp[LW.half] > 0.0
    m0s = lp[LW.M0_scalar]
    to_control = 0
    for k in range(n_samples):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            signal_eval(ref_kind, ref_par, t, ref[0], ref[1], ref[2])
            for i in range(n):
                if not (math.isfinite(ref[0, i]) and math.isfinite(ref[1, i]) and math.isfinite(ref[2, i])):
                    for l in range(L):
                        if alive[l]:
                            _finish(A, accs, codes, done, run_of, alive, l, STATUS_REFERENCE_NONFINITE, k)
                    return
            for i in range(n):
                for l in range(L):
                    Zt[(tq + i) * L + l] = X[i * L + l]
                    Zt[(tdq + i) * L + l] = X[(n + i) * L + l]
            kt(Zt)
            # the exponent case and the surface as compile-time choices: four loops, no test per lane
            if half:
                if fcfsm:
                    _law(True, True, lp, G, X, Zt, tt, ref, LAW, CMD, m0s, acc)
                else:
                    _law(True, False, lp, G, X, Zt, tt, ref, LAW, CMD, m0s, acc)
            elif fcfsm:
                _law(False, True, lp, G, X, Zt, tt, ref, LAW, CMD, m0s, acc)
            else:
                _law(False, False, lp, G, X, Zt, tt, ref, LAW, CMD, m0s, acc)
            for l in range(L):
                if not alive[l]:
                    continue
                finite = True
                for i in range(n):
                    finite = finite and math.isfinite(CMD[i * L + l])
                if not finite:
                    _finish(A, accs, codes, done, run_of, alive, l, STATUS_TORQUE_NONFINITE, k)
            for i in range(n):
                tm = tau_max[i]
                for l in range(L):
                    HELD[i * L + l] = min(max(CMD[i * L + l], -tm), tm)
            for l in range(L):
                for i in range(n):
                    e[i] = X[i * L + l] - ref[0, i]
                    cmd[i] = CMD[i * L + l]
                    tau[i] = HELD[i * L + l]
                control_update(A[l], cmd, tau, tau_max, e, thr)
        dt_next = dt if k < n_steps else 0.0
        for l in range(L):
            for i in range(n):
                e[i] = X[i * L + l] - ref[0, i]
                tau[i] = HELD[i * L + l]
            metrics_update(A[l], t, e, tau, dt_next, thr)
        to_control -= 1
        if k == n_steps:
            for l in range(L):
                if alive[l]:
                    _finish(A, accs, codes, done, run_of, alive, l, STATUS_OK, k + 1)
            return
        if euler:
            _step_euler((kf, Zf, ft, HELD, dist_kind, dist_par, dist), X, 0, Zf, ft[FT.q], K, 0, n, t, dt)
        else:
            _step_rk4((kf, Zf, ft, HELD, dist_kind, dist_par, dist), X, 0, Zf, ft[FT.q], K, 0, n, t, dt)
        for l in range(L):
            if alive[l]:
                if Zf[fok * L + l] == 0.0:
                    _finish(A, accs, codes, done, run_of, alive, l, STATUS_SINGULAR, k + 1)
                else:
                    code = lane_state_status(X, 0, 2 * n, l, limit)
                    if code != STATUS_OK:
                        _finish(A, accs, codes, done, run_of, alive, l, code, k + 1)
            if not alive[l]:  # keep a finished lane finite and cheap: park it at its start, at rest
                r = run_of[l]
                for i in range(n):
                    X[i * L + l] = x0[r, 0, i]
                    X[(n + i) * L + l] = 0.0
                Zf[fok * L + l] = 1.0


@_cached
@njit(parallel=True, nogil=True, error_model="numpy")
def run_robot_lanes(kf, kt, ft, tt, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs,
                    codes, done):
    """Every run of a batch, LANES at a time, blocks in parallel: ``kf``, ``kt`` the robot's lane
    kernels (straight_lanes.LaneKernels), ``ft``, ``tt`` their tables' rows, ``pars`` (runs, p)
    the true plants, ``nom`` the nominal model, ``lp`` the law's scalars (._lanes.law_vector),
    ``G`` (3, n) K0, K1, K2."""
    L = LANES
    runs, n = x0.shape[0], x0.shape[2]
    blocks = (runs + L - 1) // L
    width = accs.shape[1]
    for b in prange(blocks):
        _block(kf, kt, ft, tt, b * L, runs, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg,
               x0, accs, codes, done, np.zeros(ft[FT.size] * L), np.zeros(tt[TT.size] * L), np.zeros(2 * n * L),
               np.zeros(RK4_STAGES * 2 * n * L), np.zeros(n * L), np.zeros(n * L),
               np.zeros(LAW_BLOCKS * n * L), np.zeros((3, n)), np.zeros((3, n)), np.zeros(n), np.zeros(n), np.zeros(n),
               np.zeros(4 * L), np.zeros((L, width)), np.zeros(L, dtype=np.int64), np.ones(L, dtype=np.bool_))
