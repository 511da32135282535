"""Each law's torque in C, transcribed from :mod:`fxsmc.controllers` (the same operations in the
same order, so that double results agree with the compiled Python kernels to rounding).

An emitter takes a controller and the target and returns the law's constants and the body of
``law_torque(q, dq, qd, dqd, ddqd, tau)``, which writes the unsaturated command. Gains and
options are read from the controllers' public fields only.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..controllers import FCFSMC, NFTSMC, SFSMC, FixedTSMC, PDGravity
from ..functions import sfsm_coefficients, sp_coefficients
from ._target import Target

SIGNATURE = ("static void law_torque(const real q[N], const real dq[N], const real qd[N], const real dqd[N],\n"
             "                       const real ddqd[N], real tau[N])")


def _diag(c, name: str) -> np.ndarray:
    """A gain given as a scalar or a diagonal, as n per-joint values."""
    return np.broadcast_to(np.asarray(getattr(c, name), dtype=float), (c.model.n,))


def _consts(t: Target, scalars: dict, arrays: dict) -> str:
    lines = [f"static const real c_{k} = {t.lit(v)};" for k, v in scalars.items()]
    lines += [f"static const real c_{k}[N] = {t.array(v)};" for k, v in arrays.items()]
    return "\n".join(lines)


def _nominal(c) -> str:
    """M0(q), C0 q̇, G0(q) from the nominal model; M0 replaced by 2/(m1 + m2) I with the
    "scalar" reading of eq. (41)."""
    text = "    nom_terms(q, dq, M0, cq0, g0);\n"
    if getattr(c, "M0", "nominal") == "scalar":
        text += ("    for (i = 0; i < N; ++i)  /* eq. (41): M0 = 2/(m1 + m2) I */\n"
                 "        for (j = 0; j < N; ++j)\n"
                 "            M0[i][j] = i == j ? c_M0_scalar : R(0.0);\n")
    return text


def _gamma(c) -> float:
    """γ = (m2 - m1)/(m2 + m1) of eq. (35)."""
    return (c.m2 - c.m1) / (c.m2 + c.m1)


def _m0_constant(c) -> dict:
    return {"M0_scalar": 2.0 / (c.m1 + c.m2)} if getattr(c, "M0", "nominal") == "scalar" else {}


def fixed_time_smc(c, t: Target) -> tuple[str, str]:
    """FCFSMC, eqs. (30)-(35) with the boundary layer (67) on the FCFSM surface (25); or Fixed
    TSMC, eq. (70), on the Fixed TSM surface (27) (no b1 term unless ``include_b1``)."""
    fixed = isinstance(c, FixedTSMC)
    scalars = dict(p=c.p, q=c.q, r=c.r, k=c.k, b0=c.b0, b2=c.b2, gamma=_gamma(c), s0=c.s0, **_m0_constant(c))
    if fixed:
        scalars.update(delta1=c.delta1, chord=c.delta1 ** (c.p - 1.0), b1=c.b1 if c.include_b1 else 0.0)
        surface = ("        const real sp = fx_fixed_tsm(e, c_p, c_delta1, c_chord);  /* eq. (26) */\n"
                   "        const real fp = fx_fixed_tsm_slope(e, c_p, c_delta1, c_chord);\n")
        eq = "eq. (27)"
    else:
        l1, l2, l3 = sp_coefficients(c.p, c.delta)
        scalars.update(delta=c.delta, l1=l1, l2=l2, l3=l3, b1=c.b1)
        surface = ("        const real sp = fx_s_p(e, c_p, c_delta, c_l1, c_l2, c_l3);  /* eq. (15) */\n"
                   "        const real fp = fx_f_p(e, c_p, c_delta, c_l1, c_l2, c_l3);  /* eq. (17) */\n")
        eq = "eq. (25)"
    consts = _consts(t, scalars, {"K0": _diag(c, "K0"), "K1": _diag(c, "K1"), "K2": _diag(c, "K2")})
    body = f"""{SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], s[N], v[N], tau0[N], tau1[N], ts[N];
    real u, denom, dq_norm;
    int i{", j" if "M0_scalar" in scalars else ""};
{_nominal(c)}    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
{surface}        s[i] = de + c_K1[i] * sp + c_K2[i] * fx_sig(e, c_q);  /* {eq} */
        v[i] = (c_K1[i] * fp + c_K2[i] * fx_h_q(e, c_q)) * de;
        tau0[i] = cq0[i] + g0[i];
        tau1[i] = -c_K0[i] * fx_sig(s[i], c_r);
    }}
    fx_matvec_add(M0, ddqd, tau0, R(1.0));  /* eq. (31) */
    fx_matvec_add(M0, v, tau1, R(-1.0));    /* eq. (32) */
    for (i = 0; i < N; ++i)
        ts[i] = tau0[i] + tau1[i];
    dq_norm = fx_norm(dq);
    /* eq. (34) with gamma of eq. (35) */
    u = (c_k + c_b0 + c_b1 * fx_norm(q) + c_b2 * dq_norm * dq_norm + c_gamma * fx_norm(ts)) / (R(1.0) - c_gamma);
    denom = fx_norm(s) + c_s0;  /* eq. (67); s0 = 0 is the unsmoothed eq. (33), 0 at s = 0 */
    for (i = 0; i < N; ++i) {{
        const real tau2 = denom > R(0.0) ? -s[i] / denom * u : R(0.0);
        tau[i] = tau0[i] + tau1[i] + tau2;
    }}
}}
"""
    return consts, body


def sfsmc(c: SFSMC, t: Target) -> tuple[str, str]:
    """SFSMC, eq. (71), on the SFSM surface (29) with the corrected s2 of eq. (28)."""
    A, B = sfsm_coefficients(c.delta2)
    scalars = dict(delta2=c.delta2, A=A, B=B, ln_delta2=math.log(c.delta2), beta=c.beta, v1=c.v1, v2=c.v2,
                   b0=c.b0, b1=c.b1, gamma=_gamma(c), slope_factor=c.beta if c.eta_slope == "exact" else 1.0,
                   **_m0_constant(c))
    if c.switching == "sign":
        switching = ("    for (i = 0; i < N; ++i)  /* sgn(s2) as printed */\n"
                     "        tau[i] = minus_eta[i] + tau0[i] + -fx_sgn(s[i]) * u;\n")
    else:
        scalars["s0"] = c.s0
        switching = ("    denom = fx_norm(s) + c_s0;  /* Remark 12: the boundary layer of eq. (67) */\n"
                     "    for (i = 0; i < N; ++i) {\n"
                     "        const real tau1 = denom > R(0.0) ? -s[i] / denom * u : R(0.0);\n"
                     "        tau[i] = minus_eta[i] + tau0[i] + tau1;\n"
                     "    }\n")
    arrays = {k: _diag(c, k) for k in ("K1", "K2", "K3", "K4")}
    consts = _consts(t, scalars, arrays)
    body = f"""{SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], s[N], w[N], minus_eta[N], tau0[N];
    real u, acc = R(0.0), dq_norm{", denom" if c.switching != "sign" else ""};
    int i{", j" if "M0_scalar" in scalars else ""};
{_nominal(c)}    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
        s[i] = de + c_K1[i] * fx_sfsm(e, c_delta2, c_A, c_B) + c_K2[i] * fx_sig(e, c_beta);  /* eq. (29) */
        w[i] = (c_K1[i] * fx_sfsm_slope(e, c_delta2, c_A, c_B, c_ln_delta2)
                + c_K2[i] * c_slope_factor * fx_abs_pow(e, c_beta - R(1.0))) * de;
        minus_eta[i] = cq0[i] + g0[i];
        tau0[i] = -c_K3[i] * fx_sig(s[i], c_v1) - c_K4[i] * fx_sig(s[i], c_v2);
    }}
    fx_matvec_add(M0, w, minus_eta, R(-1.0));
    fx_matvec_add(M0, ddqd, minus_eta, R(1.0));
    for (i = 0; i < N; ++i)
        acc += (tau0[i] + minus_eta[i]) * (tau0[i] + minus_eta[i]);
    dq_norm = fx_norm(dq);
    u = (c_b0 + c_b1 * dq_norm * dq_norm + c_gamma * fx_pow(acc, R(0.5))) / (R(1.0) - c_gamma);
{switching}}}
"""
    return consts, body


def _linalg(t: Target) -> str:
    """The Cholesky solve and the Jacobi eigenvalue of :mod:`fxsmc._linalg` for n != 2, the same
    operations in the same order. Jacobi stops when the off-diagonal sum of squares is below
    1e-30 (as in Python) in double; in float, which cannot reach it, below 1e-14 times the
    diagonal's sum of squares (float's rounding squared), so that it stops after converging
    rather than after its 50 sweeps."""
    stop = "off < R(1e-30)" if t.precision == "double" else "off < R(1e-14) * diag2"
    diag2 = "" if t.precision == "double" else """
        real diag2 = R(0.0);
        for (i = 0; i < N; ++i)
            diag2 += W[i][i] * W[i][i];"""
    return f"""/* A x = b for symmetric positive definite A, by Cholesky A = L L^T; 0 if A is not positive definite */
static int fx_solve_spd(real A[N][N], const real b[N], real x[N])
{{
    real L[N][N];
    int i, j, k;
    for (i = 0; i < N; ++i)
        for (j = 0; j <= i; ++j) {{
            real acc = A[i][j];
            for (k = 0; k < j; ++k)
                acc -= L[i][k] * L[j][k];
            if (i == j) {{
                if (!(acc > R(0.0)))
                    return 0;
                L[i][i] = fx_sqrt(acc);
            }} else
                L[i][j] = acc / L[j][j];
        }}
    for (i = 0; i < N; ++i) {{
        real acc = b[i];
        for (k = 0; k < i; ++k)
            acc -= L[i][k] * x[k];
        x[i] = acc / L[i][i];
    }}
    for (i = N - 1; i >= 0; --i) {{
        real acc = x[i];
        for (k = i + 1; k < N; ++k)
            acc -= L[k][i] * x[k];
        x[i] = acc / L[i][i];
    }}
    return 1;
}}

/* the smallest eigenvalue of a symmetric A by cyclic Jacobi sweeps (at most 50) */
static real fx_min_eigenvalue_sym(real A[N][N])
{{
    real W[N][N], lo;
    int i, j, p, q, k, sweep;
    for (i = 0; i < N; ++i)
        for (j = 0; j < N; ++j)
            W[i][j] = A[i][j];
    for (sweep = 0; sweep < 50; ++sweep) {{
        real off = R(0.0);{diag2}
        for (i = 0; i < N; ++i)
            for (j = i + 1; j < N; ++j)
                off += W[i][j] * W[i][j];
        if ({stop})
            break;
        for (p = 0; p < N; ++p)
            for (q = p + 1; q < N; ++q) {{
                real theta, tn, c, s;
                if (W[p][q] == R(0.0))
                    continue;
                theta = (W[q][q] - W[p][p]) / (R(2.0) * W[p][q]);
                tn = fx_copysign(R(1.0), theta) / (fx_fabs(theta) + fx_sqrt(theta * theta + R(1.0)));
                c = R(1.0) / fx_sqrt(tn * tn + R(1.0));
                s = tn * c;
                for (k = 0; k < N; ++k) {{
                    const real akp = W[k][p], akq = W[k][q];
                    W[k][p] = c * akp - s * akq;
                    W[k][q] = s * akp + c * akq;
                }}
                for (k = 0; k < N; ++k) {{
                    const real apk = W[p][k], aqk = W[q][k];
                    W[p][k] = c * apk - s * aqk;
                    W[q][k] = s * apk + c * aqk;
                }}
            }}
    }}
    lo = W[0][0];
    for (i = 1; i < N; ++i)
        lo = W[i][i] < lo ? W[i][i] : lo;
    return lo;
}}

"""


def nftsmc(c: NFTSMC, t: Target) -> tuple[str, str]:
    """NFTSMC, eq. (72): C q̇ read as C0 q̇, ||M0^-1|| as 1/lambda_min(M0), surface gains 1;
    M0^-1 and lambda_min in closed form at n = 2, by Cholesky and Jacobi otherwise (as Python)."""
    g1, g2 = _diag(c, "Gamma1"), _diag(c, "Gamma2")
    scalars = dict(b0=c.b0, b1=c.b1, b2=c.b2, M1=c.M1, M2=c.M2, s0=c.s0, **_m0_constant(c))
    consts = _consts(t, scalars, {"Gamma1": g1, "Gamma2": g2})
    if c.model.n == 2:
        inverse = """    /* f2 = M0^-1 (C0 dq + G0), closed form (M0 is positive definite) */
    det = M0[0][0] * M0[1][1] - M0[0][1] * M0[1][0];
    f2[0] = (M0[1][1] * h[0] - M0[0][1] * h[1]) / det;
    f2[1] = (M0[0][0] * h[1] - M0[1][0] * h[0]) / det;
    q_norm = fx_norm(q);
    dq_norm = fx_norm(dq);
    /* zeta = ||M0^-1|| (b0 + b1 ||q|| + b2 ||dq||^2), with ||M0^-1|| = 1 / lambda_min(M0) */
    half_tr = R(0.5) * (M0[0][0] + M0[1][1]);
    {
        const real d = half_tr * half_tr - det;
        zeta = (c_b0 + c_b1 * q_norm + c_b2 * dq_norm * dq_norm) / (half_tr - fx_sqrt(d > R(0.0) ? d : R(0.0)));
    }
"""
        locals_ = "real det, half_tr, zeta, q_norm, dq_norm, denom;"
    else:
        # Python's law fails (no torque) when M0 is not positive definite; here the caller gets a
        # non-finite torque and the P_E_NONFINITE_TORQUE code with the safe G0(q)
        inverse = """    /* f2 = M0^-1 (C0 dq + G0) by Cholesky; NaN if M0 is not positive definite */
    if (!fx_solve_spd(M0, h, f2)) {
        for (i = 0; i < N; ++i)
            tau[i] = NAN;
        return;
    }
    lam_min = fx_min_eigenvalue_sym(M0);  /* ||M0^-1|| = 1 / lambda_min(M0) */
    if (!(lam_min > R(0.0))) {
        for (i = 0; i < N; ++i)
            tau[i] = NAN;
        return;
    }
    q_norm = fx_norm(q);
    dq_norm = fx_norm(dq);
    zeta = (c_b0 + c_b1 * q_norm + c_b2 * dq_norm * dq_norm) / lam_min;
"""
        locals_ = "real lam_min, zeta, q_norm, dq_norm, denom;"
    body = ("" if c.model.n == 2 else _linalg(t)) + f"""{SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], h[N], f2[N], s[N], cont[N], sw[N], p0[N], p1[N], p2[N];
    {locals_}
    int i{", j" if "M0_scalar" in scalars else ""};
{_nominal(c)}    for (i = 0; i < N; ++i)
        h[i] = cq0[i] + g0[i];
{inverse}    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
        s[i] = e + fx_sig(e, c_Gamma1[i]) + fx_sig(de, c_Gamma2[i]);  /* s3 of eq. (72) */
        f2[i] = -f2[i] - ddqd[i];                                       /* F2 of eq. (72) */
    }}
    denom = fx_norm(s) + c_s0;
    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
        const real a1 = c_Gamma1[i], a2 = c_Gamma2[i];
        cont[i] = c_M2 * s[i] + (R(1.0) + a1 * fx_abs_pow(e, a1 - R(1.0))) * fx_sig(de, R(2.0) - a2) / a2;
        sw[i] = denom > R(0.0) ? (zeta + c_M1) * s[i] / denom : R(0.0);
        p0[i] = p1[i] = p2[i] = R(0.0);
    }}
    fx_matvec_add(M0, f2, p0, R(-1.0));
    fx_matvec_add(M0, cont, p1, R(-1.0));
    fx_matvec_add(M0, sw, p2, R(-1.0));
    for (i = 0; i < N; ++i)
        tau[i] = p0[i] + p1[i] + p2[i];
}}
"""
    return consts, body


def pd_gravity(c: PDGravity, t: Target) -> tuple[str, str]:
    """PD + gravity, eq. (75): tau = G0(q) - kp e - kd de (stabilising) or + (as printed)."""
    sign = -1.0 if c.sign == "stabilising" else 1.0
    consts = _consts(t, {"sign": sign}, {"kp": _diag(c, "kp"), "kd": _diag(c, "kd")})
    body = f"""{SIGNATURE}
{{
    real g0[N];
    int i;
    (void)ddqd;
    nom_gravity(q, g0);
    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
        tau[i] = g0[i] + c_sign * (c_kp[i] * e + c_kd[i] * de);  /* eq. (75) */
    }}
}}
"""
    return consts, body


#: controller class -> emitter; a law not listed here has no export
EMITTERS: dict[type, Callable] = {FCFSMC: fixed_time_smc, FixedTSMC: fixed_time_smc, SFSMC: sfsmc,
                                  NFTSMC: nftsmc, PDGravity: pd_gravity}
