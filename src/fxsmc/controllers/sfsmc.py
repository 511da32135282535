r"""SFSMC of Zhang et al., eq. (71), on the SFSM surface (29) with the corrected s2 of eq. (28).

.. math::
    \eta = K_1 M_0 B(e)\dot e + K_2 M_0 D^{\beta-1}(e)\dot e - C_0\dot q - G_0 - M_0\ddot q_d, \\
    \tau_0 = -K_3\,\mathrm{Sig}^{v_1}(s_2) - K_4\,\mathrm{Sig}^{v_2}(s_2), \\
    \tau_1 = -\mathrm{sgn}(s_2)\frac{b_0 + b_1\|\dot q\|^2 + \gamma\|\tau_0 - \eta\|}{1-\gamma},
    \qquad \tau = -\eta + \tau_0 + \tau_1,

with B = diag(s2'(e_i)), D^(β-1) = diag(|e_i|^(β-1)) and the surface
s2 = ė + K1 s2(e) + K2 sig^β(e) (β in the role of q of eq. 29, docs/paper-notes.md, item 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field


import math

from .._jit import kernel
from .._kinds import STATUS_OK
from .._layout import Layout, Rows
from .._validation import check_choice, check_greater, check_nonnegative, check_open_interval
from ..functions import _abs_pow, _sfsm, _sfsm_slope, _sgn, _sig, sfsm_coefficients
from ..paper import S0, SFSMC_SECTION4, TABLE1
from ..plants import Plant
from ..plugins import IN, OUT
from ._common import apply_m0_reading, matvec_add, norm
from .base import Controller, Range, SearchRange, above_one, check_bounds, check_M0, default_model, positive

SWITCH_SIGN, SWITCH_BOUNDARY_LAYER = 0.0, 1.0
SLOPE_PRINTED, SLOPE_EXACT = 0.0, 1.0

PARAMETERS = Layout("delta2", "beta", "v1", "v2", "b0", "b1", "gamma", "switching", "s0", "eta_slope", "M0_scalar")
GAINS = Rows("K1", "K2", "K3", "K4")
P = PARAMETERS.index
G = GAINS.index


@kernel
def sfsmc_law(par, gains, state, t, x, M0, out, W):
    """Eq. (71)."""
    n = x.shape[1]
    apply_m0_reading(M0, par[P.M0_scalar])
    w = W[0]
    d2, beta, v1, v2 = par[P.delta2], par[P.beta], par[P.v1], par[P.v2]
    slope_factor = beta if par[P.eta_slope] == SLOPE_EXACT else 1.0
    s, tau = out[OUT.s], out[OUT.tau]
    minus_eta, tau0, tau1 = out[OUT.part0], out[OUT.part1], out[OUT.part2]
    for i in range(n):
        e = x[IN.q, i] - x[IN.q_d, i]
        de = x[IN.dq, i] - x[IN.dq_d, i]
        k1, k2, k3, k4 = gains[G.K1, i], gains[G.K2, i], gains[G.K3, i], gains[G.K4, i]
        s[i] = de + k1 * _sfsm(e, d2) + k2 * _sig(e, beta)  # eq. (29)
        w[i] = (k1 * _sfsm_slope(e, d2) + k2 * slope_factor * _abs_pow(e, beta - 1.0)) * de
        minus_eta[i] = x[IN.cq0, i] + x[IN.g0, i]
        tau0[i] = -k3 * _sig(s[i], v1) - k4 * _sig(s[i], v2)
    matvec_add(M0, w, minus_eta, -1.0)
    matvec_add(M0, x[IN.ddq_d], minus_eta, 1.0)
    gamma = par[P.gamma]
    acc = 0.0
    for i in range(n):
        acc += (tau0[i] + minus_eta[i]) ** 2
    dq_norm = norm(x[IN.dq])
    u = (par[P.b0] + par[P.b1] * dq_norm * dq_norm + gamma * acc**0.5) / (1.0 - gamma)
    if par[P.switching] == SWITCH_SIGN:
        for i in range(n):
            tau1[i] = -_sgn(s[i]) * u
    else:  # Remark 12: boundary layer as in eq. (67)
        denom = norm(s) + par[P.s0]
        for i in range(n):
            tau1[i] = -s[i] / denom * u if denom > 0.0 else 0.0
    for i in range(n):
        tau[i] = minus_eta[i] + tau0[i] + tau1[i]
    return STATUS_OK


def sfsmc_c(c, t) -> tuple[str, str]:
    """SFSMC, eq. (71), on the SFSM surface (29) with the corrected s2 of eq. (28)."""
    from ..export import laws_c as C  # the shared C helpers (export imports the laws, not the reverse)

    A, B = sfsm_coefficients(c.delta2)
    scalars = dict(delta2=c.delta2, A=A, B=B, ln_delta2=math.log(c.delta2), beta=c.beta, v1=c.v1, v2=c.v2,
                   b0=c.b0, b1=c.b1, gamma=c.gamma, slope_factor=c.beta if c.eta_slope == "exact" else 1.0,
                   **C.m0_constant(c))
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
    arrays = {k: C.diag(c, k) for k in ("K1", "K2", "K3", "K4")}
    consts = C.consts(t, scalars, arrays)
    body = f"""{C.SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], s[N], w[N], minus_eta[N], tau0[N];
    real u, acc = R(0.0), dq_norm{", denom" if c.switching != "sign" else ""};
    int i{", j" if "M0_scalar" in scalars else ""};
{C.nominal(c)}    for (i = 0; i < N; ++i) {{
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


@dataclass(frozen=True)
class SFSMC(Controller):
    """SFSMC, eq. (71). Defaults: Section 4.2 (K3 = K4 = 5, v1 = 2.5, v2 = 0.5, δ2 = 0.3,
    β = 1.9; K1, K2, b0, b1, m1, m2 from Table 1).

    ``switching="sign"`` is eq. (71) as printed; ``"boundary-layer"`` replaces sgn(s2) by
    s2/(‖s2‖ + s0) as in the experiment (Remark 12). ``eta_slope="printed"`` uses
    D^(β-1)(e) as printed; ``"exact"`` uses the true slope β|e|^(β-1) of sig^β (docs/paper-notes.md, item 10).

    Parameters
    ----------
    delta2 : boundary of the SFSM function, 0 < delta2 < e^-1 (eq. 28).
    beta : exponent of the surface (29), beta > 1 (the role of q).
    v1, v2 : reaching exponents, v1 > 1, 0 < v2 < 1 (eq. 71).
    K1, K2 : surface gains (29); K3, K4 : reaching gains (71); positive scalars or diagonals.
    b0, b1 : uncertainty bounds (eq. 71), >= 0.
    m1, m2 : eigenvalue bounds of M^-1(q), 0 < m1 < m2 (eq. 36).
    switching : "sign" (eq. 71) or "boundary-layer" (Remark 12); s0 : its boundary layer, >= 0.
    eta_slope : "printed" or "exact" (see above).
    M0 : "nominal" or "scalar" (eq. 41).
    model : the nominal model (eq. 11).
    """

    delta2: float = SFSMC_SECTION4["delta2"]
    beta: float = SFSMC_SECTION4["beta"]
    v1: float = SFSMC_SECTION4["v1"]
    v2: float = SFSMC_SECTION4["v2"]
    K1: float | tuple = TABLE1["K1"]
    K2: float | tuple = TABLE1["K2"]
    K3: float | tuple = SFSMC_SECTION4["K3"]
    K4: float | tuple = SFSMC_SECTION4["K4"]
    b0: float = TABLE1["b0"]
    b1: float = TABLE1["b1"]
    m1: float = TABLE1["m1"]
    m2: float = TABLE1["m2"]
    switching: str = "sign"
    s0: float = S0
    eta_slope: str = "printed"
    M0: str = "nominal"
    model: Plant = field(default_factory=default_model)

    name = "sfsmc"
    kernel = sfsmc_law
    c_law = sfsmc_c
    parameters = PARAMETERS
    gain_rows = GAINS
    #: what __post_init__ checks
    ranges = {"delta2": Range(0.0, math.exp(-1.0), True, True, "eq. 28"), "beta": above_one("eq. 71"),
              "v1": above_one("eq. 71"), "v2": Range(0.0, 1.0, True, True, "eq. 71"),
              **{name: positive("eq. 71") for name in ("K1", "K2", "K3", "K4")},
              "s0": Range(0.0, float("inf"), False, True, "Remark 12")}
    search = {"delta2": SearchRange(0.01, 0.35), "beta": SearchRange(1.05, 3.0), "v1": SearchRange(1.05, 3.0),
              "v2": SearchRange(0.1, 0.95), **{name: SearchRange(0.1, 30.0, True) for name in ("K1", "K2", "K3", "K4")},
              "s0": SearchRange(1e-3, 2.0, True)}

    def __post_init__(self):
        check_open_interval("delta2", self.delta2, 0.0, math.exp(-1.0), "eq. 28")
        check_greater("beta", self.beta, 1.0, "eq. 71")
        check_greater("v1", self.v1, 1.0, "eq. 71")
        check_open_interval("v2", self.v2, 0.0, 1.0, "eq. 71")
        for name in ("b0", "b1"):
            check_nonnegative(name, getattr(self, name), "eq. 71")
        check_nonnegative("s0", self.s0, "Remark 12")
        check_bounds(self.m1, self.m2)
        check_M0(self.M0)
        check_choice("switching", self.switching, ("sign", "boundary-layer"), "eq. 71, Remark 12")
        check_choice("eta_slope", self.eta_slope, ("printed", "exact"), "eq. 71, docs/paper-notes.md, item 10")
        for name in ("K1", "K2", "K3", "K4"):
            self._gain(name, "eq. 71")

    @property
    def gamma(self) -> float:
        return check_bounds(self.m1, self.m2)

    @property
    def is_continuous(self) -> bool:
        return self.switching == "boundary-layer" and self.s0 > 0

    def parameter_values(self) -> dict[str, float]:
        return dict(delta2=self.delta2, beta=self.beta, v1=self.v1, v2=self.v2, b0=self.b0, b1=self.b1,
                    gamma=self.gamma, switching=SWITCH_SIGN if self.switching == "sign" else SWITCH_BOUNDARY_LAYER,
                    s0=self.s0, eta_slope=SLOPE_PRINTED if self.eta_slope == "printed" else SLOPE_EXACT,
                    M0_scalar=self._m0_scalar())

    def gain_values(self) -> dict:
        return {name: self._gain(name, "eq. 71") for name in GAINS.names}


__all__ = ["SFSMC"]
