r"""The batch engine's SIMD lanes for an n-joint robot: 8 runs side by side under FCFSMC (30-35,
67) or Fixed TSMC (70), fixed step (RK4 or semi-implicit Euler, generated from their tableaus),
exact sensor, ideal actuator, no per-run disturbance scale and no kept trajectories.

The plant's ABA and the nominal model's terms (eq. 11: one RNEA at q̈_d - v for the full model,
C0 q̇ and G0 for eq. (41)'s scalar M0) are the robot's straight-line graphs printed over the lanes
(:mod:`fxsmc.plants.straight_lanes`), reached through function pointers of one signature, so this
engine compiles once for every robot (and any n) and a new robot compiles only its lane kernels
(ABA, ABA's setup, the law's model terms). The engine is built from the loop's declaration: its
control instant is generated from :data:`.blocks.CONTROL_INSTANT` (each block's lane form; the
law's is the generic law's per-joint pieces in loops over the lanes, :mod:`._lane_law`), its
integrator step from the tableau (:mod:`._lane_stages` in its rows form, ABA as its plant, the
stage state in ABA's own rows). The metrics are :func:`fxsmc.metrics.metrics_update` and
:func:`~fxsmc.metrics.control_update` written over the lanes (:func:`_metrics_lanes`,
:func:`_control_lanes`: the same operations per lane and joint, as selects, the accumulator a lane
table).

What differs from the generic loop (:mod:`._loop`), and nothing else:

* q̈ comes from ABA (the straight-line ``forward_graph``) where the generic loop solves
  M q̈ = f - C q̇ - G by Cholesky: the same dynamics by another algorithm, equal to rounding
  (about 1e-13 relative, tests/test_lanes_robot.py);
* sin and cos are :func:`._lane_math.sincos`, and sig^r of the reaching term (eq. 32)
  :func:`._lane_math.lane_sig` (each within an ulp of libm);
* the law's τ0 + τ1 (eqs. 31-32) with the full nominal model is one RNEA at q̈_d - v, where the
  generic loop's split law runs two (M0 q̈_d + C0 q̇ + G0 and M0 v) and the whole law forms M0:
  the same sum, equal to rounding (tests/test_lanes_robot.py);
* the reference and the disturbance are evaluated once per step for the 8 lanes.

A table of lane rows holds quantity k of lane l at ``T[k * LANES + l]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import _cached
from .._kinds import INTEGRATOR_EULER, SIGNAL_ZERO, STATUS_OK, STATUS_SINGULAR
from ..metrics import (ABS_E, CHAT_COUNT, CHAT_PREV, CHAT_SUM, COUNT, CTRL_COUNT, ENERGY_INT, ENERGY_SUM, JUMP,
                       JUMP_T, LAST_T, N_BLOCKS, PREV, SAT, SETTLE, TMAX, TMIN, TV)
from ..plants.straight_lanes import FT, TT
from ..signals import signal_eval
from ._lane_law import LAW_BLOCKS
from ._lane_stages import lane_euler_rows, lane_step_rows
from ._lane_math import lane_kernel
from ._lane_tables import LANES, RobotLanes
from ._lanes import lane_state_status
from .blocks import lane_instant
from .tableaus import RK4_A, RK4_B, RK4_B_DENOMINATOR, RK4_C, RK4_STAGES

@lane_kernel
def _robot_inputs(ctx, t):
    """The stage's input besides the state: the held torque plus τ_d(t) into the rows f of ABA's
    table (once per node of the tableau); over row views, a loop LLVM vectorises."""
    kf, Zf, ft, held, dist_kind, dist_par, dist = ctx
    L = LANES
    n = dist.shape[1]
    f = Zf[ft[FT.f] * L:(ft[FT.f] + n) * L]
    if dist_kind != SIGNAL_ZERO:
        signal_eval(dist_kind, dist_par, t, dist[0], dist[1], dist[2])
        for i in range(n):
            d = dist[0, i]
            for l in range(L):
                f[i * L + l] = held[i * L + l] + d
    else:
        for m in range(n * L):
            f[m] = held[m]
    return 0.0


@lane_kernel
def _robot_begin(ctx, inp, src, so, first):
    """ABA over the 8 lanes at the stage state, which is ABA's own rows q, q̇ (the generated step
    writes the next stage state there); at the first stage the state is copied in from ``src``."""
    kf, Zf, ft = ctx[0], ctx[1], ctx[2]
    L = LANES
    if first:
        rows = 2 * ctx[6].shape[1] * L
        z, x = Zf[ft[FT.q] * L:ft[FT.q] * L + rows], src[so * L:so * L + rows]
        for m in range(rows):
            z[m] = x[m]
    kf(Zf)


@lane_kernel
def _robot_slope_rows(ctx, inp, src, so, groups):
    """The slopes (q̇, q̈) of every lane as row views of ABA's table: the stage state's velocity
    and ABA's acceleration (a pivot that is not positive has cleared the lane's ok row)."""
    Zf, ft = ctx[1], ctx[2]
    L = LANES
    return Zf[ft[FT.dq] * L:(ft[FT.dq] + groups) * L], Zf[ft[FT.ddq] * L:(ft[FT.ddq] + groups) * L]


# the state is n groups of 2 rows (q_i, q̇_i); the steps are generated from the tableaus
# (._lane_stages) in the rows form (loops over the slope rows' views, which LLVM vectorises), over
# the kernels above
_step_rk4 = lane_step_rows("_step_rk4", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, 2, _robot_inputs, _robot_begin,
                           _robot_slope_rows)
_step_euler = lane_euler_rows("_step_euler", 2, _robot_inputs, _robot_begin, _robot_slope_rows)
#: the control instant over the lanes, generated from the declaration (.blocks.CONTROL_INSTANT,
#: each block's lane form)
_instant = lane_instant("robot")


@lane_kernel
def _metrics_lanes(AC, X, HELD, QD, SQ, n, t, dt_next, thr):
    """:func:`fxsmc.metrics.metrics_update` of every lane, its accumulator a lane table AC (entry j
    of lane l at ``AC[j * LANES + l]``): the same operations per lane and joint, as selects in one
    loop over every joint's lanes as row views (e = q - q_d from the row QD of q_d repeated over
    the lanes), which LLVM vectorises; τᵀτ summed per lane over the joints in order (``SQ``)."""
    L = LANES
    N = n * L
    base = N_BLOCKS * N
    first = AC[base + COUNT * L] == 0.0  # every lane of a block has taken the same samples
    q, tau, qd = X[:N], HELD[:N], QD[:N]
    settle, tmin, tmax = AC[SETTLE * N:(SETTLE + 1) * N], AC[TMIN * N:(TMIN + 1) * N], AC[TMAX * N:(TMAX + 1) * N]
    abs_e, tv, prev = AC[ABS_E * N:(ABS_E + 1) * N], AC[TV * N:(TV + 1) * N], AC[PREV * N:(PREV + 1) * N]
    jump, jump_t = AC[JUMP * N:(JUMP + 1) * N], AC[JUMP_T * N:(JUMP_T + 1) * N]
    for m in range(N):
        e = q[m] - qd[m]
        st = settle[m]
        settle[m] = (t if math.isnan(st) else st) if abs(e) < thr else np.nan  # a NaN error is never settled
        ti = tau[m]
        tmin[m] = min(tmin[m], ti)
        tmax[m] = max(tmax[m], ti)
        abs_e[m] += abs(e)
        d = abs(ti - prev[m])
        tv[m] = tv[m] if first else tv[m] + d
        jm = jump[m]
        bigger = (not first) and d > jm
        jump[m] = d if bigger else jm
        jump_t[m] = t if bigger else jump_t[m]
        prev[m] = ti
    for l in range(L):
        SQ[l] = 0.0
    for i in range(n):
        for l in range(L):
            ti = tau[i * L + l]
            SQ[l] += ti * ti
    for l in range(L):
        AC[base + ENERGY_SUM * L + l] += SQ[l]
        AC[base + ENERGY_INT * L + l] += SQ[l] * dt_next
        AC[base + COUNT * L + l] += 1.0
        AC[base + LAST_T * L + l] = t


@lane_kernel
def _control_lanes(AC, X, CMD, HELD, QD, tau_max, n, thr):
    """:func:`fxsmc.metrics.control_update` of every lane on the lane table AC (see
    :func:`_metrics_lanes`), as selects."""
    L = LANES
    N = n * L
    base = N_BLOCKS * N
    first = AC[base + CTRL_COUNT * L] == 0.0
    for i in range(n):
        tm = tau_max[i]
        for l in range(L):
            m = i * L + l
            AC[SAT * N + m] += 1.0 if abs(CMD[m]) >= tm else 0.0
    q, tau, qd = X[:N], HELD[:N], QD[:N]
    cs, cc = AC[CHAT_SUM * N:(CHAT_SUM + 1) * N], AC[CHAT_COUNT * N:(CHAT_COUNT + 1) * N]
    cp = AC[CHAT_PREV * N:(CHAT_PREV + 1) * N]
    for m in range(N):
        settled = abs(q[m] - qd[m]) < thr
        cs[m] = (cs[m] if first else cs[m] + abs(tau[m] - cp[m])) if settled else 0.0
        cc[m] = (cc[m] if first else cc[m] + 1.0) if settled else 0.0
        cp[m] = tau[m]
    for l in range(L):
        AC[base + CTRL_COUNT * L + l] += 1.0


@lane_kernel
def _all_regular(X, Zf, fok, alive, limit):
    """Whether every lane is alive, its pivots positive and its state finite within the limit,
    when the per-lane checks (lane_state_status) would stop none: one count over the whole state
    as a row view, which LLVM vectorises (the per-lane checks exit at the first bad row)."""
    L = LANES
    bad = 0
    for l in range(L):
        bad += 0 if alive[l] and Zf[fok * L + l] != 0.0 else 1
    x = X[:X.shape[0]]
    for m in range(x.shape[0]):
        v = x[m]
        bad += 0 if (v - v == 0.0 and abs(v) <= limit) else 1  # v - v is NaN for inf and NaN
    return bad == 0


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _finish(AC, accs, codes, done, run_of, alive, l, code, k):
    r = run_of[l]
    for j in range(accs.shape[1]):
        accs[r, j] = AC[j * LANES + l]
    codes[r] = code
    done[r] = k
    alive[l] = False


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _block(kf, ks, kt, ft, tt, first, runs_total, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max,
           cfg, x0, accs, codes, done, Zf, Zt, X, K, HELD, TAU_IN, CMD, LAW, ref, dist, QD, SQ, acc, A, run_of, alive,
           stop):
    """Runs first .. first + LANES - 1 (the last lanes repeat the last run past the end); every
    buffer after ``done`` is this block's own (:func:`run_robot_lanes` allocates them)."""
    L = LANES
    n = x0.shape[2]
    t0, dt, ctrl_every, thr, limit = cfg.t0, cfg.dt, cfg.ctrl_every, cfg.threshold, cfg.divergence_limit
    n_samples = int(math.floor((cfg.t_final - cfg.t0) / cfg.dt + 1e-9)) + 1
    n_steps = n_samples - 1
    euler = cfg.integrator == INTEGRATOR_EULER
    fok = ft[FT.ok]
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
            A[j * L + l] = accs[r, j]
    ks(Zf)  # ABA's model-only values of the 8 lanes' plants (straight_lanes.model_only), once per block
    ctx = RobotLanes(X, Zt, tt, kt, ref, ref_kind, ref_par, lp, G, lp.M0_scalar, lp.half > 0.0, lp.fcfsm > 0.0, LAW, acc,
                     CMD, HELD, TAU_IN, tau_max, stop)
    to_control = 0
    instant = n_steps - n_steps  # 0 as an int64: a literal 0 would type the instant for Literal[int](0) too
    for k in range(n_samples):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            status = _instant(ctx, k, instant, t)
            instant += 1
            if status != STATUS_OK:
                for l in range(L):
                    if alive[l]:
                        _finish(A, accs, codes, done, run_of, alive, l, status, k)
                return
            for l in range(L):  # a lane a block stopped ends before the metrics see the instant
                if alive[l] and stop[l] != 0.0:
                    _finish(A, accs, codes, done, run_of, alive, l, int(stop[l]), k)
                stop[l] = 0.0
            for i in range(n):  # the error's q_d until the next instant, over the lanes
                for l in range(L):
                    QD[i * L + l] = ref[0, i]
            _control_lanes(A, X, CMD, HELD, QD, tau_max, n, thr)
        _metrics_lanes(A, X, HELD, QD, SQ, n, t, dt if k < n_steps else 0.0, thr)
        to_control -= 1
        if k == n_steps:
            for l in range(L):
                if alive[l]:
                    _finish(A, accs, codes, done, run_of, alive, l, STATUS_OK, k + 1)
            return
        if euler:
            _step_euler((kf, Zf, ft, TAU_IN, dist_kind, dist_par, dist), X, 0, Zf, ft[FT.q], K, 0, n, t, dt)
        else:
            _step_rk4((kf, Zf, ft, TAU_IN, dist_kind, dist_par, dist), X, 0, Zf, ft[FT.q], K, 0, n, t, dt)
        if _all_regular(X, Zf, fok, alive, limit):
            continue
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
def run_robot_lanes(kf, ks, kt, ft, tt, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs,
                    codes, done):
    """Every run of a batch, LANES at a time, blocks in parallel: ``kf``, ``ks``, ``kt`` the robot's
    lane kernels (straight_lanes.LaneKernels: ABA, its setup, and the law's model terms,
    ``law_kernel``), ``ft``, ``tt`` their tables' rows, ``pars`` (runs, p) the true plants, ``nom`` the nominal model, ``lp`` the law's scalars (._lane_tables.law_scalars),
    ``G`` (3, n) K0, K1, K2."""
    L = LANES
    runs, n = x0.shape[0], x0.shape[2]
    blocks = (runs + L - 1) // L
    width = accs.shape[1]
    for b in prange(blocks):
        _block(kf, ks, kt, ft, tt, b * L, runs, pars, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg,
               x0, accs, codes, done, np.zeros(ft[FT.size] * L), np.zeros(tt[TT.size] * L), np.zeros(2 * n * L),
               np.zeros(RK4_STAGES * 2 * n * L), np.zeros(n * L), np.zeros(n * L), np.zeros(n * L),
               np.zeros(LAW_BLOCKS * n * L), np.zeros((3, n)), np.zeros((3, n)), np.zeros(n * L), np.zeros(L),
               np.zeros(4 * L), np.zeros(width * L), np.zeros(L, dtype=np.int64), np.ones(L, dtype=np.bool_),
               np.zeros(L))
