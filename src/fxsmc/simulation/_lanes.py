r"""A structure-of-arrays fast path of the batch engine: 8 runs side by side ("lanes"), for the
two-link arm of eq. (68) under FCFSMC (30-35, 67) or Fixed TSMC (70), fixed step (RK4 or
semi-implicit Euler), exact sensor, no per-run disturbance scale and no kept trajectories.

Every quantity of a run is a row of 8 lanes and every step is a loop over the lanes with no
calls that stop LLVM from vectorising it (AVX2/AVX-512 across runs). Two things differ from the
generic loop (:mod:`._loop`) and nothing else:

* sin and cos are :func:`sincos`, fdlibm's kernels with a Cody-Waite reduction, written so that
  the lane loop vectorises (libm's are calls LLVM cannot vectorise; Numba's SVML path needs an
  llvmlite this package does not require). They are within one unit in the last place of libm's
  (tests/test_batch.py), so a run's trajectory differs from the generic loop's by rounding only.
* the reference q_d(t) and the disturbance τ_d(t) are evaluated once per step for all 8 lanes.

The arm is plants.two_link_kernel's two_link_accel and two_link_scalars, and the law is
controllers.fcfsmc's per-joint kernels (surface_terms, robust_gain, boundary_layer_torque), the
bodies the generic loop inlines, called with sincos's values; at p = 0.5, q = 1.5 (Table 1) they
get the exponents as literals, so the exponent tests of ``functions._pow`` fold away at compile
time and the square-root paths remain (no exponent tested per lane, no second body of the
formulas). No fastmath (no reassociation, no contraction). An n-joint robot has its own lane
engine, :mod:`._robot_lanes`. ``simulate_batch`` uses this path where it applies (``batch._lanes_do_not_apply``);
``fast=False`` forces the generic one. Agreement with the generic loop: docs/verify.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import _cached
from .._layout import Layout
from .._kinds import (INTEGRATOR_EULER, STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK, STATUS_REFERENCE_NONFINITE,
                      STATUS_SINGULAR, STATUS_TORQUE_NONFINITE)
from ..controllers.fcfsmc import boundary_layer_torque, robust_gain, surface_terms
from ..functions import _sig
from ..plants.two_link_kernel import two_link_accel, two_link_scalars
from ..metrics import (ABS_E, CHAT_COUNT, CHAT_PREV, CHAT_SUM, COUNT, CTRL_COUNT, ENERGY_INT, ENERGY_SUM, JUMP,
                       JUMP_T, LAST_T, N_BLOCKS, PREV, SAT, SETTLE, TMAX, TMIN, TV)
from ..signals import signal_eval
from ._lane_stages import LANES, lane_euler, lane_step
from .tableaus import RK4_A, RK4_B, RK4_B_DENOMINATOR, RK4_C

#: the arm parameters in the order _forward takes them
ARM = ("l1", "l2", "m1", "m2", "I1", "I2", "g")
#: the law's scalars as the lanes read them (:func:`law_vector` packs them; ``LW.p`` is a constant)
LANE_LAW = Layout("fcfsm", "p", "q", "delta", "r", "l1", "l2", "l3", "gamma", "s0", "M0_scalar", "k", "b0", "b1", "b2",
                  "half", "chord")
LW = LANE_LAW.index


def _lane(fn):
    # division by zero gives inf/nan instead of raising: a raise is a branch in every lane loop
    return _cached(njit(_nrt=False, inline="always", error_model="numpy")(fn))


# fdlibm __kernel_sin / __kernel_cos on |r| <= pi/4, and pi/2 in three parts for the reduction
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624879595063154e-21


@_lane
def sincos(x):
    """(sin x, cos x) to within an ulp of libm for |x| up to about 1e5 (three-part reduction)."""
    k = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - k * _PIO2_1) - k * _PIO2_2
    r = r - k * _PIO2_2T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    quadrant = k - 4.0 * math.floor(k * 0.25)  # float arithmetic keeps the selects vectorisable
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    a = c if odd else s
    b = s if odd else c
    return (-a if quadrant >= 2.0 else a), (-b if (quadrant == 1.0) | (quadrant == 2.0) else b)


@_lane
def _forward(l1, l2, m1, m2, I1, I2, grav, q1, q2, w1, w2, f1, f2):
    """(ok, q̈1, q̈2) of eq. (68) for one lane: plants.two_link_kernel.two_link_accel at :func:`sincos`."""
    s2, c2 = sincos(q2)
    return two_link_accel(l1, l2, m1, m2, I1, I2, grav, sincos(q1)[1], s2, c2, sincos(q1 + q2)[1], w1, w2, f1, f2)


@_lane
def _law(half, fcfsm, nom, lp, G, q1, q2, w1, w2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2):
    """τ of eqs. (30)-(35), (67) (or 70) for one lane, in the order of controllers.fcfsmc, from its
    per-joint kernels. ``half``: p = 0.5, q = 1.5 given as literals, so that the exponent tests of
    functions._pow fold away at compile time (the square-root paths remain); ``fcfsm``: the surface
    (25), else (27); ``nom``, ``lp``, ``G``: tuples of the nominal arm, the law's scalars
    (:func:`law_vector`) and the gains (K0, K1, K2 of joint 1 and 2, interleaved)."""
    p = 0.5 if half else lp[LW.p]
    qq = 1.5 if half else lp[LW.q]
    delta, sl1, sl2, sl3 = lp[LW.delta], lp[LW.l1], lp[LW.l2], lp[LW.l3]
    s1, v1 = surface_terms(q1 - qd1, w1 - dqd1, fcfsm, p, qq, delta, sl1, sl2, sl3, G[2], G[4])  # (25)/(27)
    s2, v2 = surface_terms(q2 - qd2, w2 - dqd2, fcfsm, p, qq, delta, sl1, sl2, sl3, G[3], G[5])
    return _torque(nom, lp, G, q1, q2, w1, w2, ddqd1, ddqd2, s1, v1, s2, v2)


@_lane
def _torque(nom, lp, G, q1, q2, w1, w2, ddqd1, ddqd2, s1, v1, s2_, v2):
    """τ0, τ1, τ2 of eqs. (31)-(35), (67) from s and (K1 F^p + K2 H^q) ė, with the nominal
    model's M0, C0 q̇, G0 (eq. 11; plants.two_link_kernel.two_link_scalars)."""
    s2, c2 = sincos(q2)
    M00, M01, M11, cq1, cq2, g01, g02 = two_link_scalars(nom[0], nom[1], nom[2], nom[3], nom[4], nom[5], nom[6],
                                                         sincos(q1)[1], s2, c2, sincos(q1 + q2)[1], w1, w2)
    M10 = M01
    r = lp[LW.r]
    gamma, s0, m0s = lp[LW.gamma], lp[LW.s0], lp[LW.M0_scalar]
    kk, b0, b1, b2 = lp[LW.k], lp[LW.b0], lp[LW.b1], lp[LW.b2]
    if m0s > 0.0:  # eq. (41)
        M00, M01, M10, M11 = m0s, 0.0, 0.0, m0s
    t01 = cq1 + g01
    t02 = cq2 + g02
    t11 = -G[0] * _sig(s1, r)
    t12 = -G[1] * _sig(s2_, r)
    acc = 0.0  # controllers._common.matvec_add, n = 2
    acc += M00 * ddqd1
    acc += M01 * ddqd2
    t01 += 1.0 * acc
    acc = 0.0
    acc += M10 * ddqd1
    acc += M11 * ddqd2
    t02 += 1.0 * acc
    acc = 0.0
    acc += M00 * v1
    acc += M01 * v2
    t11 += -1.0 * acc
    acc = 0.0
    acc += M10 * v1
    acc += M11 * v2
    t12 += -1.0 * acc
    nq = 0.0  # controllers._common.norm, norm_sum
    nq += q1 * q1
    nq += q2 * q2
    ndq = 0.0
    ndq += w1 * w1
    ndq += w2 * w2
    ns = 0.0
    x = t01 + t11
    ns += x * x
    x = t02 + t12
    ns += x * x
    u = robust_gain(kk, b0, b1, b2, gamma, math.sqrt(nq), math.sqrt(ndq), math.sqrt(ns))  # eq. (34)
    nsig = 0.0
    nsig += s1 * s1
    nsig += s2_ * s2_
    denom = math.sqrt(nsig) + s0  # eq. (67)
    return (t01 + t11 + boundary_layer_torque(s1, denom, u), t02 + t12 + boundary_layer_torque(s2_, denom, u))


# rows of a block's lane table Z (row j of lane l at Z[j * LANES + l]: one array, compile-time
# row offsets, so LLVM sees that rows do not overlap and needs no runtime alias checks)
_P = 0  # 7 arm parameters
_X = 7  # q1, q2, q̇1, q̇2
_HELD = 11  # applied torque (2)
_CMD = 15  # commanded torque (2)
_S = 17  # stage state (4)
_K = 21  # stage slopes, 4 stages x (q̇1, q̇2, q̈1, q̈2)
_OK = 37  # 1.0 while M(q) stayed positive definite
_A = 38  # the metrics accumulator (fxsmc.metrics layout)


@_lane
def _law_lanes(half, fcfsm, Z, nomt, lpt, Gt, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2):
    """:func:`_law` on every lane into the command rows."""
    L = LANES
    for l in range(L):
        c1, c2 = _law(half, fcfsm, nomt, lpt, Gt, Z[(_X + 0) * L + l], Z[(_X + 1) * L + l], Z[(_X + 2) * L + l],
                      Z[(_X + 3) * L + l], qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)
        Z[(_CMD + 0) * L + l] = c1
        Z[(_CMD + 1) * L + l] = c2


@_lane
def _arm_inputs(ctx, t):
    """The stage's input besides the state: τ_d(t) of both joints (zero without a disturbance)."""
    dist_kind, dist_par, dist = ctx
    if dist_kind != 0:
        signal_eval(dist_kind, dist_par, t, dist[0], dist[1], dist[2])
    return dist[0, 0], dist[0, 1]


@_lane
def _arm_begin(ctx, inp, Z, src, first):
    """Nothing over all lanes at once: the arm's slopes are per lane."""


@_lane
def _arm_slopes(ctx, inp, Z, src, groups, i, l):
    """(q̇1, q̇2, q̈1, q̈2) of lane l at the state in rows src of Z, under the held torque plus
    τ_d (``inp``); a mass matrix that is not positive definite clears the lane's ok row."""
    L = LANES
    qa, qb = Z[(src + 0) * L + l], Z[(src + 1) * L + l]
    wa, wb = Z[(src + 2) * L + l], Z[(src + 3) * L + l]
    good, a1, a2 = _forward(Z[(_P + 0) * L + l], Z[(_P + 1) * L + l], Z[(_P + 2) * L + l], Z[(_P + 3) * L + l],
                            Z[(_P + 4) * L + l], Z[(_P + 5) * L + l], Z[(_P + 6) * L + l], qa, qb, wa, wb,
                            Z[(_HELD + 0) * L + l] + inp[0], Z[(_HELD + 1) * L + l] + inp[1])
    Z[_OK * L + l] = Z[_OK * L + l] if good else 0.0
    return wa, wb, a1, a2


# the arm's state is one group of 4 rows (q1, q2, q̇1, q̇2); the steps are generated from the
# tableaus (._lane_stages), in the fused form, over the kernels above
_step_rk4 = lane_step("_step_rk4", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, 4, _arm_inputs, _arm_begin, _arm_slopes,
                      one_group=True)
_step_euler = lane_euler("_step_euler", 4, _arm_inputs, _arm_begin, _arm_slopes, one_group=True)


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _block(arm, first, runs_total, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes,
           done, Z, ref, dist, run_of, alive):
    """Runs first .. first + LANES - 1 (the last lanes repeat the last run past the end); the
    buffers after ``done`` are this block's own (:func:`run_lanes` allocates them: no reference
    counting in the loop, whose inlined kernels pass arrays and tuples of them around)."""
    L = LANES
    n = 2
    size = N_BLOCKS * n
    t0, dt, ctrl_every, thr, limit = cfg.t0, cfg.dt, cfg.ctrl_every, cfg.threshold, cfg.divergence_limit
    n_samples = int(math.floor((cfg.t_final - cfg.t0) / cfg.dt + 1e-9)) + 1
    n_steps = n_samples - 1
    euler = cfg.integrator == INTEGRATOR_EULER
    width = accs.shape[1]
    for l in range(L):
        r = min(first + l, runs_total - 1)
        run_of[l] = r
        alive[l] = first + l < runs_total
        for j in range(7):
            Z[(_P + j) * L + l] = arm[r, j]
        Z[(_X + 0) * L + l] = x0[r, 0, 0]
        Z[(_X + 1) * L + l] = x0[r, 0, 1]
        Z[(_X + 2) * L + l] = x0[r, 1, 0]
        Z[(_X + 3) * L + l] = x0[r, 1, 1]
        Z[_OK * L + l] = 1.0
        for j in range(width):
            Z[(_A + j) * L + l] = accs[r, j]
    tm1, tm2 = tau_max[0], tau_max[1]
    nomt = (nom[0], nom[1], nom[2], nom[3], nom[4], nom[5], nom[6])
    lpt = (lp[LW.fcfsm], lp[LW.p], lp[LW.q], lp[LW.delta], lp[LW.r], lp[LW.l1], lp[LW.l2], lp[LW.l3], lp[LW.gamma],
           lp[LW.s0], lp[LW.M0_scalar], lp[LW.k], lp[LW.b0], lp[LW.b1], lp[LW.b2], lp[LW.half], lp[LW.chord])
    half = lp[LW.half] > 0.0
    fcfsm = lp[LW.fcfsm] > 0.0
    Gt = (G[0, 0], G[0, 1], G[1, 0], G[1, 1], G[2, 0], G[2, 1])
    to_control = 0
    for k in range(n_samples):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            signal_eval(ref_kind, ref_par, t, ref[0], ref[1], ref[2])
            if not (math.isfinite(ref[0, 0]) and math.isfinite(ref[0, 1]) and math.isfinite(ref[1, 0])
                    and math.isfinite(ref[1, 1]) and math.isfinite(ref[2, 0]) and math.isfinite(ref[2, 1])):
                for l in range(L):
                    if alive[l]:
                        _finish(Z, accs, codes, done, run_of, alive, l, STATUS_REFERENCE_NONFINITE, k)
                return
            qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = ref[0, 0], ref[0, 1], ref[1, 0], ref[1, 1], ref[2, 0], ref[2, 1]
            first_ctrl = Z[(_A + size + CTRL_COUNT) * L] == 0.0
            # the law's data as tuples (registers): loads from arrays inside the lane loop would
            # need alias checks against the stores into Z
            # the exponent case as a compile-time choice: two loops, no exponent test per lane (LLVM
            # does not unswitch the loop itself); the surface stays a select per lane: four loops (the
            # surface a compile-time choice too) made the first batch's compile 2.3 times as long
            # (fxsmc reproduce fixed-time with an empty cache: 181 s against 79 s) for no measured gain
            if half:
                _law_lanes(True, fcfsm, Z, nomt, lpt, Gt, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)
            else:
                _law_lanes(False, fcfsm, Z, nomt, lpt, Gt, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)
            for l in range(L):
                q1, q2 = Z[(_X + 0) * L + l], Z[(_X + 1) * L + l]
                c1, c2 = Z[(_CMD + 0) * L + l], Z[(_CMD + 1) * L + l]
                h1 = min(max(c1, -tm1), tm1)
                h2 = min(max(c2, -tm2), tm2)
                Z[(_HELD + 0) * L + l] = h1
                Z[(_HELD + 1) * L + l] = h2
                # metrics.control_update
                for i in range(n):
                    e = (q1 - qd1) if i == 0 else (q2 - qd2)
                    tau = h1 if i == 0 else h2
                    c = c1 if i == 0 else c2
                    tmax_i = tm1 if i == 0 else tm2
                    Z[(_A + SAT * n + i) * L + l] += 1.0 if abs(c) >= tmax_i else 0.0
                    settled = abs(e) < thr
                    cs = Z[(_A + CHAT_SUM * n + i) * L + l]
                    cc = Z[(_A + CHAT_COUNT * n + i) * L + l]
                    cp = Z[(_A + CHAT_PREV * n + i) * L + l]
                    Z[(_A + CHAT_SUM * n + i) * L + l] = (cs if first_ctrl else cs + abs(tau - cp)) if settled else 0.0
                    Z[(_A + CHAT_COUNT * n + i) * L + l] = (cc if first_ctrl else cc + 1.0) if settled else 0.0
                    Z[(_A + CHAT_PREV * n + i) * L + l] = tau
                Z[(_A + size + CTRL_COUNT) * L + l] += 1.0
            for l in range(L):
                if alive[l] and not (math.isfinite(Z[(_CMD + 0) * L + l]) and math.isfinite(Z[(_CMD + 1) * L + l])):
                    _finish(Z, accs, codes, done, run_of, alive, l, STATUS_TORQUE_NONFINITE, k)
        # metrics.metrics_update
        first_sample = Z[(_A + size + COUNT) * L] == 0.0
        dt_next = dt if k < n_steps else 0.0
        for l in range(L):
            sq = 0.0
            for i in range(n):
                e = Z[(_X + i) * L + l] - ref[0, i]
                st = Z[(_A + SETTLE * n + i) * L + l]
                Z[(_A + SETTLE * n + i) * L + l] = (t if math.isnan(st) else st) if abs(e) < thr else np.nan
                ti = Z[(_HELD + i) * L + l]
                Z[(_A + TMIN * n + i) * L + l] = min(Z[(_A + TMIN * n + i) * L + l], ti)
                Z[(_A + TMAX * n + i) * L + l] = max(Z[(_A + TMAX * n + i) * L + l], ti)
                Z[(_A + ABS_E * n + i) * L + l] += abs(e)
                jump = abs(ti - Z[(_A + PREV * n + i) * L + l])
                tv = Z[(_A + TV * n + i) * L + l]
                Z[(_A + TV * n + i) * L + l] = tv if first_sample else tv + jump
                jm = Z[(_A + JUMP * n + i) * L + l]
                bigger = (not first_sample) and jump > jm
                Z[(_A + JUMP * n + i) * L + l] = jump if bigger else jm
                Z[(_A + JUMP_T * n + i) * L + l] = t if bigger else Z[(_A + JUMP_T * n + i) * L + l]
                Z[(_A + PREV * n + i) * L + l] = ti
                sq += ti * ti
            Z[(_A + size + ENERGY_SUM) * L + l] += sq
            Z[(_A + size + ENERGY_INT) * L + l] += sq * dt_next
            Z[(_A + size + COUNT) * L + l] += 1.0
            Z[(_A + size + LAST_T) * L + l] = t
        to_control -= 1
        if k == n_steps:
            for l in range(L):
                if alive[l]:
                    _finish(Z, accs, codes, done, run_of, alive, l, STATUS_OK, k + 1)
            return
        # integrate with the held torque (plus the disturbance at each stage)
        if euler:
            _step_euler((dist_kind, dist_par, dist), Z, _X, Z, _S, Z, _K, 1, t, dt)
        else:
            _step_rk4((dist_kind, dist_par, dist), Z, _X, Z, _S, Z, _K, 1, t, dt)
        for l in range(L):
            if alive[l]:
                if Z[_OK * L + l] == 0.0:
                    _finish(Z, accs, codes, done, run_of, alive, l, STATUS_SINGULAR, k + 1)
                else:
                    code = lane_state_status(Z, _X, 4, l, limit)
                    if code != STATUS_OK:
                        _finish(Z, accs, codes, done, run_of, alive, l, code, k + 1)
            if not alive[l]:  # keep a finished lane finite and cheap: park it at rest
                for j in range(4):
                    Z[(_X + j) * L + l] = 0.0
                Z[_OK * L + l] = 1.0


@_lane
def lane_state_status(Z, first, count, l, limit):
    """:func:`._loop._check_state` for lane ``l`` of a lane table: rows first .. first + count - 1
    (q, then q̇) finite and inside the divergence limit."""
    for j in range(count):
        v = Z[(first + j) * LANES + l]
        if not math.isfinite(v):
            return STATUS_NONFINITE
        if abs(v) > limit:
            return STATUS_LIMIT
    return STATUS_OK


@_cached
@njit(_nrt=False, error_model="numpy")
def _finish(Z, accs, codes, done, run_of, alive, l, code, k):
    r = run_of[l]
    for j in range(accs.shape[1]):
        accs[r, j] = Z[(_A + j) * LANES + l]
    codes[r] = code
    done[r] = k
    alive[l] = False


@_cached
@njit(parallel=True, nogil=True, error_model="numpy")
def run_lanes(arm, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes, done):
    """Every run of a batch, LANES at a time, blocks in parallel."""
    runs = x0.shape[0]
    blocks = (runs + LANES - 1) // LANES
    width = accs.shape[1]
    for b in prange(blocks):
        _block(arm, b * LANES, runs, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes,
               done, np.zeros((_A + width) * LANES), np.zeros((3, 2)), np.zeros((3, 2)), np.empty(LANES, dtype=np.int64),
               np.ones(LANES, dtype=np.bool_))


def law_vector(controller) -> np.ndarray:
    """The law's scalars (:data:`LANE_LAW`) from its public values."""
    v = controller.parameter_values()
    half = v["p"] == 0.5 and v["q"] == 1.5
    chord = v["delta"] ** (v["p"] - 1.0)  # delta1^(p-1) of eq. (26), as functions._fixed_tsm computes it
    return LANE_LAW.pack(fcfsm=1.0 if v["surface"] == 1.0 else 0.0, p=v["p"], q=v["q"], delta=v["delta"], r=v["r"],
                         l1=v["l1"], l2=v["l2"], l3=v["l3"], gamma=v["gamma"], s0=v["s0"], M0_scalar=v["M0_scalar"],
                         k=v["k"], b0=v["b0"], b1=v["b1"], b2=v["b2"], half=1.0 if half else 0.0, chord=chord)
