r"""NFTSMC of Yang and Yang, eq. (72).

.. math::
    s_3 = e + \mathrm{Sig}^{\Gamma_1}(e) + \mathrm{Sig}^{\Gamma_2}(\dot e), \quad
    \zeta = \|M_0^{-1}\|(b_0 + b_1\|q\| + b_2\|\dot q\|^2), \quad
    F_2 = -M_0^{-1}(C_0\dot q + G_0) - \ddot q_d, \\
    \tau = -M_0\left[M_2 s_3 + (\zeta + M_1)\frac{s_3}{\|s_3\|} + F_2
        + \Gamma_2^{-1}(I + \Gamma_1 D^{\Gamma_1 - I}(e))\,\mathrm{Sig}^{2I - \Gamma_2}(\dot e)\right].

"C(q, q̇)" inside F2 is read as the nominal Coriolis vector C0 q̇ (docs/paper-notes.md, item
11); the surface gains are 1 as printed. ‖M0^-1‖ is the spectral norm (item 6).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._jit import kernel
from .._kinds import STATUS_LAW_FAILED, STATUS_OK
from .._layout import Layout, Rows
from .._linalg import min_eigenvalue_sym, solve_spd
from .._validation import ParameterError, check_greater, check_nonnegative
from ..functions import _abs_pow, _sig
from ..paper import NFTSMC_SECTION4, TABLE1
from ..plants import Plant
from ..plugins import IN, LAW_SCRATCH_VECTORS, OUT
from ._common import apply_m0_reading, matvec_add, norm
from .base import Controller, Range, SearchRange, above_one, check_M0, default_model, positive

PARAMETERS = Layout("b0", "b1", "b2", "M1", "M2", "s0", "M0_scalar")
GAINS = Rows("Gamma1", "Gamma2")
P = PARAMETERS.index
G = GAINS.index


@kernel
def nftsmc_law(par, gains, state, t, x, M0, out, W):
    """Eq. (72). Fails (STATUS_LAW_FAILED) when M0 is not positive definite."""
    n = x.shape[1]
    apply_m0_reading(M0, par[P.M0_scalar])
    h, f2, cont, sw = W[0], W[1], W[2], W[3]
    scratch = W[LAW_SCRATCH_VECTORS : LAW_SCRATCH_VECTORS + n]
    q, dq = x[IN.q], x[IN.dq]
    for i in range(n):
        h[i] = x[IN.cq0, i] + x[IN.g0, i]
    if not solve_spd(M0, h, f2, scratch):
        return STATUS_LAW_FAILED
    lam_min = min_eigenvalue_sym(M0, scratch)  # ‖M0^-1‖ = 1 / λmin(M0)
    if not lam_min > 0.0:
        return STATUS_LAW_FAILED
    dq_norm = norm(dq)
    zeta = (par[P.b0] + par[P.b1] * norm(q) + par[P.b2] * dq_norm * dq_norm) / lam_min
    s = out[OUT.s]
    for i in range(n):
        e = q[i] - x[IN.q_d, i]
        de = dq[i] - x[IN.dq_d, i]
        s[i] = e + _sig(e, gains[G.Gamma1, i]) + _sig(de, gains[G.Gamma2, i])
        f2[i] = -f2[i] - x[IN.ddq_d, i]
    denom = norm(s) + par[P.s0]
    for i in range(n):
        e = q[i] - x[IN.q_d, i]
        de = dq[i] - x[IN.dq_d, i]
        g1, g2 = gains[G.Gamma1, i], gains[G.Gamma2, i]
        cont[i] = par[P.M2] * s[i] + (1.0 + g1 * _abs_pow(e, g1 - 1.0)) * _sig(de, 2.0 - g2) / g2
        sw[i] = (zeta + par[P.M1]) * s[i] / denom if denom > 0.0 else 0.0
    for k in (OUT.part0, OUT.part1, OUT.part2):
        for i in range(n):
            out[k, i] = 0.0
    matvec_add(M0, f2, out[OUT.part0], -1.0)
    matvec_add(M0, cont, out[OUT.part1], -1.0)
    matvec_add(M0, sw, out[OUT.part2], -1.0)
    for i in range(n):
        out[OUT.tau, i] = out[OUT.part0, i] + out[OUT.part1, i] + out[OUT.part2, i]
    return STATUS_OK


def nftsmc_c(c, t) -> tuple[str, str]:
    """NFTSMC, eq. (72): C q̇ read as C0 q̇, ||M0^-1|| as 1/lambda_min(M0), surface gains 1;
    M0^-1 and lambda_min in closed form at n = 2, by Cholesky and Jacobi otherwise (as Python)."""
    from ..export import laws_c as C  # the shared C helpers (export imports the laws, not the reverse)

    g1, g2 = C.diag(c, "Gamma1"), C.diag(c, "Gamma2")
    scalars = dict(b0=c.b0, b1=c.b1, b2=c.b2, M1=c.M1, M2=c.M2, s0=c.s0, **C.m0_constant(c))
    consts = C.consts(t, scalars, {"Gamma1": g1, "Gamma2": g2})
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
    body = ("" if c.model.n == 2 else C.linalg(t)) + f"""{C.SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], h[N], f2[N], s[N], cont[N], sw[N], p0[N], p1[N], p2[N];
    {locals_}
    int i{", j" if "M0_scalar" in scalars else ""};
{C.nominal(c)}    for (i = 0; i < N; ++i)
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


@dataclass(frozen=True)
class NFTSMC(Controller):
    """NFTSMC, eq. (72). Defaults: Section 4.2 (Γ1 = diag(2, 2), Γ2 = diag(5/3, 5/3),
    M1 = M2 = 2; b0, b1, b2 of Table 1).

    Parameters
    ----------
    Gamma1, Gamma2 : surface exponents, 1 < Gamma2 < 2 and Gamma1 > Gamma2 (scalars or diagonals).
    M1, M2 : switching and linear gains, > 0.
    b0, b1, b2 : uncertainty bounds, >= 0.
    s0 : 0 (default) is the printed s3/‖s3‖; s0 > 0 a boundary layer s3/(‖s3‖ + s0).
    M0 : "nominal" or "scalar" (eq. 41, which uses m1, m2).
    m1, m2 : eigenvalue bounds of M^-1(q) for the "scalar" reading (eq. 36).
    model : the nominal model (eq. 11).
    """

    Gamma1: float | tuple = NFTSMC_SECTION4["Gamma1"]
    Gamma2: float | tuple = NFTSMC_SECTION4["Gamma2"]
    M1: float = NFTSMC_SECTION4["M1"]
    M2: float = NFTSMC_SECTION4["M2"]
    b0: float = TABLE1["b0"]
    b1: float = TABLE1["b1"]
    b2: float = TABLE1["b2"]
    s0: float = 0.0
    M0: str = "nominal"
    m1: float = TABLE1["m1"]
    m2: float = TABLE1["m2"]
    model: Plant = field(default_factory=default_model)

    name = "nftsmc"
    kernel = nftsmc_law
    c_law = nftsmc_c
    parameters = PARAMETERS
    gain_rows = GAINS
    #: what __post_init__ checks
    ranges = {"Gamma1": above_one("eq. 72; also Gamma1 > Gamma2"), "Gamma2": Range(1.0, 2.0, True, True, "eq. 72"),
              "M1": positive("eq. 72"), "M2": positive("eq. 72"), "s0": Range(0.0, float("inf"), False, True, "eq. 72")}
    search = {"Gamma1": SearchRange(1.1, 4.0), "Gamma2": SearchRange(1.05, 1.95), "M1": SearchRange(0.1, 30.0, True),
              "M2": SearchRange(0.1, 30.0, True), "s0": SearchRange(1e-3, 2.0, True)}

    def __post_init__(self):
        g1 = self._gain("Gamma1", "eq. 72")
        g2 = self._gain("Gamma2", "eq. 72")
        for i, (a, b) in enumerate(zip(g1, g2)):
            if not 1.0 < b < 2.0:
                raise ParameterError(f"Gamma2 must satisfy 1 < Gamma2 < 2 (eq. 72, Yang and Yang), got {b:g} on joint {i + 1}")
            if not a > b:
                raise ParameterError(f"Gamma1 must satisfy Gamma1 > Gamma2 (eq. 72, Yang and Yang), got {a:g} <= {b:g} on joint {i + 1}")
        check_greater("M1", self.M1, 0.0, "eq. 72")
        check_greater("M2", self.M2, 0.0, "eq. 72")
        for name in ("b0", "b1", "b2"):
            check_nonnegative(name, getattr(self, name), "eq. 72")
        check_nonnegative("s0", self.s0, "eq. 72")
        check_M0(self.M0)

    @property
    def is_continuous(self) -> bool:
        return self.s0 > 0

    def parameter_values(self) -> dict[str, float]:
        return dict(b0=self.b0, b1=self.b1, b2=self.b2, M1=self.M1, M2=self.M2, s0=self.s0, M0_scalar=self._m0_scalar())

    def gain_values(self) -> dict:
        return {name: self._gain(name, "eq. 72") for name in GAINS.names}


__all__ = ["NFTSMC"]
