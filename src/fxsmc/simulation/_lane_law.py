"""The law block's lane forms (:class:`.blocks.LaneForm`): τ of eqs. (30)-(35), (67) (or 70) on
8 lanes, for the two-link engine (:mod:`._lanes`) and the robot engine (:mod:`._robot_lanes`),
from the law's own per-joint kernels (controllers.fcfsmc: surface_terms, robust_gain,
boundary_layer_torque), the bodies the generic loop inlines. At p = 0.5, q = 1.5 (Table 1) they get
the exponents as literals, so the exponent tests of ``functions._pow`` fold away at compile time
and the square-root paths remain (no exponent tested per lane, no second body of the formulas).
The sums the law forms over the joints (M0 q̈_d, M0 v, the norms; controllers._common.matvec_add,
norm, norm_sum) are written out over the lanes, each lane's sum over j in the generic order; the
robot lanes with the full nominal model take M0 q̈_d - M0 v + C0 q̇ + G0 from one RNEA at q̈_d - v
instead (docs/equations.md, round 5), and sig^r of eq. (32) from the vectorisable
:func:`._lane_math.lane_sig` (the two-link lanes keep libm's pow: their numbers are the paper's
reproduction)."""

from __future__ import annotations

import math

from .._kinds import STATUS_OK
from ..controllers.fcfsmc import boundary_layer_torque, robust_gain, surface_terms
from ..functions import _sig
from ..plants.straight_lanes import TT
from ..plants.two_link_kernel import two_link_scalars
from ._lane_math import lane_kernel, lane_sig, sincos
from ._lane_tables import AT, LANES


@lane_kernel
def _law(half, fcfsm, nom, lp, G, q1, q2, w1, w2, qd1, qd2, dqd1, dqd2, ddqd1, ddqd2):
    """τ of eqs. (30)-(35), (67) (or 70) for one lane, in the order of controllers.fcfsmc, from its
    per-joint kernels. ``half``: p = 0.5, q = 1.5 given as literals, so that the exponent tests of
    functions._pow fold away at compile time (the square-root paths remain); ``fcfsm``: the surface
    (25), else (27); ``nom``, ``lp``, ``G``: tuples of the nominal arm, the law's scalars
    (:class:`._lane_tables.LaneLaw`) and the gains (:class:`._lane_tables.ArmGains`)."""
    p = 0.5 if half else lp.p
    qq = 1.5 if half else lp.q
    delta, sl1, sl2, sl3 = lp.delta, lp.l1, lp.l2, lp.l3
    s1, v1 = surface_terms(q1 - qd1, w1 - dqd1, fcfsm, p, qq, delta, sl1, sl2, sl3, G.K1_1, G.K2_1)  # (25)/(27)
    s2, v2 = surface_terms(q2 - qd2, w2 - dqd2, fcfsm, p, qq, delta, sl1, sl2, sl3, G.K1_2, G.K2_2)
    return _torque(nom, lp, G, q1, q2, w1, w2, ddqd1, ddqd2, s1, v1, s2, v2)


@lane_kernel
def _torque(nom, lp, G, q1, q2, w1, w2, ddqd1, ddqd2, s1, v1, s2_, v2):
    """τ0, τ1, τ2 of eqs. (31)-(35), (67) from s and (K1 F^p + K2 H^q) ė, with the nominal
    model's M0, C0 q̇, G0 (eq. 11; plants.two_link_kernel.two_link_scalars)."""
    s2, c2 = sincos(q2)
    M00, M01, M11, cq1, cq2, g01, g02 = two_link_scalars(nom.l1, nom.l2, nom.m1, nom.m2, nom.I1, nom.I2, nom.g,
                                                         sincos(q1)[1], s2, c2, sincos(q1 + q2)[1], w1, w2)
    M10 = M01
    r = lp.r
    gamma, s0, m0s = lp.gamma, lp.s0, lp.M0_scalar
    kk, b0, b1, b2 = lp.k, lp.b0, lp.b1, lp.b2
    if m0s > 0.0:  # eq. (41)
        M00, M01, M10, M11 = m0s, 0.0, 0.0, m0s
    t01 = cq1 + g01
    t02 = cq2 + g02
    t11 = -G.K0_1 * _sig(s1, r)
    t12 = -G.K0_2 * _sig(s2_, r)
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


#: rows of the law's lane table, per joint: s, (K1 F^p + K2 H^q) ė, τ0, τ1 (with the full nominal
#: model τ0 + τ1 less -K0 sig^r(s) in the rows τ0, τ1 = -K0 sig^r(s): see :func:`_robot_torque`)
LAW_S, LAW_V, LAW_T0, LAW_T1 = 0, 1, 2, 3
LAW_BLOCKS = 4


@lane_kernel
def _robot_surfaces(half, fcfsm, lp, G, X, ref, LAW):
    """s and (K1 F^p + K2 H^q) ė (eqs. 25/27 and the term of 32) of every joint and lane into the
    rows S, V of LAW. ``half``: p = 0.5, q = 1.5 as literals (see the module docstring);
    ``fcfsm``: the surface (25), else (27)."""
    L = LANES
    n = G.shape[1]
    p = 0.5 if half else lp.p
    qq = 1.5 if half else lp.q
    delta, l1, l2, l3 = lp.delta, lp.l1, lp.l2, lp.l3
    S, V = LAW_S * n, LAW_V * n
    for i in range(n):
        qd, dqd = ref[0, i], ref[1, i]
        k1, k2 = G[1, i], G[2, i]
        for l in range(L):
            s, v = surface_terms(X[i * L + l] - qd, X[(n + i) * L + l] - dqd, fcfsm, p, qq, delta, l1, l2, l3, k1, k2)
            LAW[(S + i) * L + l] = s
            LAW[(V + i) * L + l] = v


@lane_kernel
def _robot_torque(lp, G, X, Zt, tt, kt, ref, LAW, CMD, m0s, acc):
    """τ of eqs. (30)-(35), (67) (or 70) of every lane into CMD from the rows S, V of LAW, in the
    order of controllers.fcfsmc.fixed_time_smc_law; ``acc`` scratch of 4 LANES.

    The nominal model's terms (eq. 11) by the law's lane kernel ``kt`` on Zt (rows q, q̇
    measured): with the full model it is one RNEA (straight_line.inverse_graph) at the
    acceleration q̈_d - v, whose τ = M0 (q̈_d - v) + C0 q̇ + G0 (+ τ_f) is τ0 + τ1 of eqs. (31),
    (32) less the reaching term, without forming M0 (CRBA) or the products M0 q̈_d, M0 v; the law
    needs τ0 and τ1 only as their sum (eq. 34's norm and the command of eq. 30). With eq. (41)'s
    scalar M0 it is the terms kernel (C0 q̇ + τ_f, G0) and the products with m0s I in the generic
    order, as the generic loop forms them."""
    L = LANES
    n = G.shape[1]
    r = lp.r
    S, V, T0, T1 = LAW_S * n, LAW_V * n, LAW_T0 * n, LAW_T1 * n
    # sig^r(s) of eq. (32) (r = 1.2 of Table 1) by lane_sig, which has no call: one loop over the
    # rows of every joint as views (a non-negative index, no wrap-around select), whose run-time
    # length lets LLVM vectorise it with run-time alias checks (a loop of 8 lanes is too short for
    # them); then -K0 times it per joint
    sig, s_rows = LAW[T1 * L:(T1 + n) * L], LAW[S * L:(S + n) * L]
    for m in range(n * L):
        sig[m] = lane_sig(s_rows[m], r)
    for i in range(n):
        k0 = G[0, i]
        for l in range(L):
            LAW[(T1 + i) * L + l] = -k0 * LAW[(T1 + i) * L + l]
    if m0s > 0.0:  # eq. (41): τ0 = C0 q̇ + G0 + m0s q̈_d, τ1 -= m0s v (controllers._common.matvec_add)
        kt(Zt)
        tcq, tg = tt[TT.cq], tt[TT.g]
        for i in range(n):
            for l in range(L):
                LAW[(T0 + i) * L + l] = Zt[(tcq + i) * L + l] + Zt[(tg + i) * L + l]
        for i in range(n):
            for l in range(L):
                acc[l] = 0.0
                acc[L + l] = 0.0
            for j in range(n):
                ddqd = ref[2, j]
                mij = m0s if i == j else 0.0
                for l in range(L):
                    acc[l] += mij * ddqd
                    acc[L + l] += mij * LAW[(V + j) * L + l]
            for l in range(L):
                LAW[(T0 + i) * L + l] += 1.0 * acc[l]
                LAW[(T1 + i) * L + l] += -1.0 * acc[L + l]
    else:  # the full model: τ0 + τ1 + K0 sig^r(s) = RNEA(q, q̇, q̈_d - v) into the rows τ0
        tddq, ttau = tt[TT.ddq], tt[TT.tau]
        for i in range(n):
            ddqd = ref[2, i]
            for l in range(L):
                Zt[(tddq + i) * L + l] = ddqd - LAW[(V + i) * L + l]
        kt(Zt)
        for i in range(n):
            for l in range(L):
                LAW[(T0 + i) * L + l] = Zt[(ttau + i) * L + l]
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
    gamma, s0, kk, b0, b1, b2 = lp.gamma, lp.s0, lp.k, lp.b0, lp.b1, lp.b2
    for l in range(L):
        u = robust_gain(kk, b0, b1, b2, gamma, math.sqrt(acc[l]), math.sqrt(acc[L + l]), math.sqrt(acc[2 * L + l]))
        acc[l] = u
        acc[L + l] = math.sqrt(acc[3 * L + l]) + s0  # the denominator of eq. (67)
    for i in range(n):
        for l in range(L):
            t2 = boundary_layer_torque(LAW[(S + i) * L + l], acc[L + l], acc[l])
            CMD[i * L + l] = LAW[(T0 + i) * L + l] + LAW[(T1 + i) * L + l] + t2


@lane_kernel
def arm_law(ctx, k, j, t):
    """The block on the two-link engine: :func:`_law` on every lane into the rows cmd, from the
    state rows (the exact sensor) and the reference (one lane loop here, not a kernel of its own:
    each level of inlined kernels costs compile time, measured in docs/performance.md, round 4);
    the exponent case as a compile-time choice
    (two loops, no exponent test per lane: LLVM does not unswitch the loop itself); the surface
    stays a select per lane (four loops made the first batch's compile 2.3 times as long, fxsmc
    reproduce fixed-time with an empty cache 181 s against 79 s, for no measured gain)."""
    ref, Z, nom, lp, G, fcfsm = ctx.ref, ctx.Z, ctx.nom, ctx.law, ctx.gains, ctx.fcfsm
    qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = ref[0, 0], ref[0, 1], ref[1, 0], ref[1, 1], ref[2, 0], ref[2, 1]
    L = LANES
    if ctx.half:
        for l in range(L):
            c1, c2 = _law(True, fcfsm, nom, lp, G, Z[(AT.x + 0) * L + l], Z[(AT.x + 1) * L + l], Z[(AT.x + 2) * L + l],
                          Z[(AT.x + 3) * L + l], qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)
            Z[(AT.cmd + 0) * L + l] = c1
            Z[(AT.cmd + 1) * L + l] = c2
    else:
        for l in range(L):
            c1, c2 = _law(False, fcfsm, nom, lp, G, Z[(AT.x + 0) * L + l], Z[(AT.x + 1) * L + l], Z[(AT.x + 2) * L + l],
                          Z[(AT.x + 3) * L + l], qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)
            Z[(AT.cmd + 0) * L + l] = c1
            Z[(AT.cmd + 1) * L + l] = c2
    return STATUS_OK


@lane_kernel
def robot_law(ctx, k, j, t):
    """The block on the robot engine: the surfaces over the lanes with the exponent case and the
    surface as compile-time choices (four loops, no test per lane), then the torque, its model
    terms by the law's straight-line lane kernel ``ctx.kt`` on the measured rows of Zt
    (:func:`_robot_torque`: one body for the four cases)."""
    lp, G, X, ref, LAW = ctx.law, ctx.gains, ctx.X, ctx.ref, ctx.LAW
    if ctx.half:
        if ctx.fcfsm:
            _robot_surfaces(True, True, lp, G, X, ref, LAW)
        else:
            _robot_surfaces(True, False, lp, G, X, ref, LAW)
    elif ctx.fcfsm:
        _robot_surfaces(False, True, lp, G, X, ref, LAW)
    else:
        _robot_surfaces(False, False, lp, G, X, ref, LAW)
    _robot_torque(lp, G, X, ctx.Zt, ctx.tt, ctx.kt, ref, LAW, ctx.CMD, ctx.m0s, ctx.acc)
    return STATUS_OK
