r"""FCFSMC, the paper's law (30)-(35) with the boundary layer (67), on the FCFSM surface (25).

.. math::
    \tau = \tau_0 + \tau_1 + \tau_2, \qquad
    \tau_0 = M_0\ddot q_d + C_0\dot q + G_0, \\
    \tau_1 = -K_0\,\mathrm{Sig}^r(s) - M_0 (K_1 F^p(e) + K_2 H^q(e))\dot e, \\
    \tau_2 = -\frac{s}{\|s\| + s_0} u, \quad
    u = \frac{k + b_0 + b_1\|q\| + b_2\|\dot q\|^2 + \gamma\|\tau_0 + \tau_1\|}{1 - \gamma},
    \quad \gamma = \frac{m_2 - m_1}{m_2 + m_1}.

The same kernel runs the Fixed TSMC of eq. (70), which differs only in its surface (27) and in
having no b1 term.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._jit import inline_kernel, kernel
from .._kinds import STATUS_OK
from .._layout import Layout, Rows
from .._validation import check_greater, check_nonnegative, check_open_interval
from ..functions import _f_p_l, _fixed_tsm, _fixed_tsm_slope, _h_q, _s_p_l, _sig, _sp_coefficients, check_p_delta
from ..paper import S0, TABLE1
from ..plants import Plant
from ..plugins import IN, OUT, SPLIT_A, SPLIT_B, SPLIT_YA, SPLIT_YB
from ._common import apply_m0_reading, matvec_add, norm, norm_sum
from .base import Controller, Range, SearchRange, above_one, check_bounds, check_M0, default_model, positive

FCFSM_SURFACE, FIXED_TSM_SURFACE = 1.0, 2.0

PARAMETERS = Layout("surface", "p", "q", "delta", "r", "k", "b0", "b1", "b2", "gamma", "s0", "l1", "l2", "l3", "M0_scalar")
GAINS = Rows("K0", "K1", "K2")
P = PARAMETERS.index
G = GAINS.index


# The law's per-joint scalar pieces, inlined into fixed_time_smc_law (whole or split at its model
# terms) and into the batch engine's SIMD lanes (simulation._lanes, simulation._robot_lanes): one
# body of each equation. Passed literal exponents (the lanes' Table 1 case, p = 0.5, q = 1.5), the
# exponent tests of functions._pow fold away at compile time and the square-root paths remain.
@inline_kernel
def surface_terms(e, de, fcfsm, p, qq, delta, l1, l2, l3, k1, k2):
    """(s_i, (K1 F^p(e) + K2 H^q(e)) ė_i) of one joint: the surface (25) (``fcfsm``; s^p and f^p of
    eqs. (15), (17)) or (27) (s1^p of eq. (26) and its slope), and the term of eq. (32)."""
    if fcfsm:
        sp = _s_p_l(e, p, delta, l1, l2, l3)
        fp = _f_p_l(e, p, delta, l1, l2, l3)
    else:
        sp = _fixed_tsm(e, p, delta)
        fp = _fixed_tsm_slope(e, p, delta)
    return de + k1 * sp + k2 * _sig(e, qq), (k1 * fp + k2 * _h_q(e, qq)) * de


@inline_kernel
def robust_gain(k, b0, b1, b2, gamma, q_norm, dq_norm, tau01_norm):
    """u of eq. (34) from ||q||, ||q̇|| and ||τ0 + τ1|| (γ of eq. 35)."""
    return (k + b0 + b1 * q_norm + b2 * dq_norm * dq_norm + gamma * tau01_norm) / (1.0 - gamma)


@inline_kernel
def boundary_layer_torque(s_i, denom, u):
    """τ2,i = -s_i / (||s|| + s0) u of eq. (67), ``denom`` = ||s|| + s0; 0 where denom = 0 (s = 0
    of the unsmoothed eq. 33)."""
    return -s_i / denom * u if denom > 0.0 else 0.0


@inline_kernel
def _surface_terms(par, gains, x, out, v):
    """s of the surface (25) or (27), v = (K1 F^p(e) + K2 H^q(e)) ė and τ1's reaching term
    -K0 Sig^r(s), joint by joint."""
    n = x.shape[1]
    q, dq = x[IN.q], x[IN.dq]
    p, qq, delta, r = par[P.p], par[P.q], par[P.delta], par[P.r]
    l1, l2, l3 = par[P.l1], par[P.l2], par[P.l3]
    fcfsm = par[P.surface] == FCFSM_SURFACE
    s, tau1 = out[OUT.s], out[OUT.part1]
    for i in range(n):
        e = q[i] - x[IN.q_d, i]
        de = dq[i] - x[IN.dq_d, i]
        s[i], v[i] = surface_terms(e, de, fcfsm, p, qq, delta, l1, l2, l3, gains[G.K1, i], gains[G.K2, i])  # (25)/(27)
        tau1[i] = -gains[G.K0, i] * _sig(s[i], r)


@inline_kernel
def _switching(par, x, out):
    """τ2 of eqs. (33)-(35) with the boundary layer (67), and τ = τ0 + τ1 + τ2."""
    n = x.shape[1]
    q, dq = x[IN.q], x[IN.dq]
    s, tau = out[OUT.s], out[OUT.tau]
    tau0, tau1, tau2 = out[OUT.part0], out[OUT.part1], out[OUT.part2]
    gamma = par[P.gamma]
    dq_norm = norm(dq)
    u = robust_gain(par[P.k], par[P.b0], par[P.b1], par[P.b2], gamma, norm(q), dq_norm, norm_sum(tau0, tau1))  # (34)
    denom = norm(s) + par[P.s0]  # eq. (67); s0 = 0 is the unsmoothed eq. (33)
    for i in range(n):
        tau2[i] = boundary_layer_torque(s[i], denom, u)
        tau[i] = tau0[i] + tau1[i] + tau2[i]


@kernel
def fixed_time_smc_law(par, gains, state, t, x, M0, out, W):
    """Eqs. (30)-(35) and (67) on the FCFSM surface (25), or eq. (70) on the Fixed TSM surface (27)."""
    n = x.shape[1]
    apply_m0_reading(M0, par[P.M0_scalar])
    v = W[0]
    tau0, tau1 = out[OUT.part0], out[OUT.part1]
    _surface_terms(par, gains, x, out, v)
    for i in range(n):
        tau0[i] = x[IN.cq0, i] + x[IN.g0, i]
    matvec_add(M0, x[IN.ddq_d], tau0, 1.0)  # eq. (31)
    matvec_add(M0, v, tau1, -1.0)  # eq. (32)
    _switching(par, x, out)
    return STATUS_OK


@kernel
def fixed_time_smc_begin(par, gains, state, t, x, M0, out, W):
    """:func:`fixed_time_smc_law` split at its model terms (fxsmc.plugins.LawFunctions), nominal
    M0 only: the loop evaluates M0 q̈_d + C0 q̇ + G0 and M0 v of eqs. (31)-(32) from a = q̈_d, b = v
    without forming M0 (a robot's RNEA), summed as matvec_add sums them."""
    n = x.shape[1]
    _surface_terms(par, gains, x, out, W[SPLIT_B])
    for i in range(n):
        W[SPLIT_A, i] = x[IN.ddq_d, i]
    return STATUS_OK


@kernel
def fixed_time_smc_finish(par, gains, state, t, x, M0, out, W):
    """The rest of :func:`fixed_time_smc_law` after :func:`fixed_time_smc_begin` and the model terms."""
    n = x.shape[1]
    tau0, tau1 = out[OUT.part0], out[OUT.part1]
    for i in range(n):
        tau0[i] = W[SPLIT_YA, i]  # eq. (31)
        tau1[i] += -1.0 * W[SPLIT_YB, i]  # eq. (32)
    _switching(par, x, out)
    return STATUS_OK


def fixed_time_smc_c(c, t) -> tuple[str, str]:
    """The C of :func:`fixed_time_smc_law` (the same operations in the same order): FCFSMC, eqs.
    (30)-(35) with the boundary layer (67), or Fixed TSMC, eq. (70), on the surface the class's
    ``c_surface`` writes."""
    from ..export import laws_c as C  # the shared C helpers (export imports the laws, not the reverse)

    scalars = dict(p=c.p, q=c.q, r=c.r, k=c.k, b0=c.b0, b2=c.b2, gamma=c.gamma, s0=c.s0, **C.m0_constant(c))
    surface_scalars, surface, eq = c.c_surface()
    scalars.update(surface_scalars)
    consts = C.consts(t, scalars, {"K0": C.diag(c, "K0"), "K1": C.diag(c, "K1"), "K2": C.diag(c, "K2")})
    body = f"""{C.SIGNATURE}
{{
    real M0[N][N], cq0[N], g0[N], s[N], v[N], tau0[N], tau1[N], ts[N];
    real u, denom, dq_norm;
    int i{", j" if "M0_scalar" in scalars else ""};
{C.nominal(c)}    for (i = 0; i < N; ++i) {{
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


@dataclass(frozen=True)
class FixedTimeSMC(Controller):
    """The gains shared by FCFSMC (30)-(35) and Fixed TSMC (70): Table 1's defaults, s0 of
    Remark 11, and the M0 reading (docs/paper-notes.md, item 7). Not used directly: its two laws
    differ in the surface function and its boundary (``delta`` / ``delta1``).

    Parameters
    ----------
    p, q, r : exponents of the surface (25) and the reaching term (32): 0 < p < 1, q > 1, r > 1.
    k : the margin k > 0 of u (eq. 34).
    K0, K1, K2 : positive gains (scalars times I, or diagonals): reaching (32), surface (25).
    b0, b1, b2 : bounds of the lumped uncertainty (eqs. 37-40), >= 0.
    m1, m2 : bounds of the eigenvalues of M^-1(q), 0 < m1 < m2 (eq. 36); γ of eq. (35) follows.
    s0 : boundary layer of eq. (67), >= 0 (0: the unsmoothed eq. 33).
    M0 : "nominal" (M0(q) of the nominal model) or "scalar" (eq. 41).
    model : the nominal model whose M0, C0, G0 the law compensates with (eq. 11).
    """

    p: float = TABLE1["p"]
    q: float = TABLE1["q"]
    r: float = TABLE1["r"]
    k: float = TABLE1["k"]
    K0: float | tuple = TABLE1["K0"]
    K1: float | tuple = TABLE1["K1"]
    K2: float | tuple = TABLE1["K2"]
    b0: float = TABLE1["b0"]
    b1: float = TABLE1["b1"]
    b2: float = TABLE1["b2"]
    m1: float = TABLE1["m1"]
    m2: float = TABLE1["m2"]
    s0: float = S0
    M0: str = "nominal"
    model: Plant = field(default_factory=default_model)

    kernel = fixed_time_smc_law
    #: the kernel split at its model terms (the loop evaluates them by the model's RNEA)
    split_kernels = (fixed_time_smc_begin, fixed_time_smc_finish)
    c_law = fixed_time_smc_c
    parameters = PARAMETERS
    gain_rows = GAINS
    #: what _validate checks (p's equation is the surface's: eq. 15 or 26)
    ranges = {"p": Range(0.0, 1.0, True, True, "eq. 15"), "q": above_one("eq. 19"), "r": above_one("eq. 32"),
              "k": positive("eq. 34"), "K0": positive("eq. 32"), "K1": positive("eq. 25"), "K2": positive("eq. 25"),
              "s0": Range(0.0, float("inf"), False, True, "eq. 67")}
    #: inside ``ranges``: positive gains on a log scale over two and a half decades around Table 1's
    #: values; s0 from 1e-3 to 2 (a sampled loop needs s0 of the order of T·λ_max(M^-1)·u, docs/tuning.md)
    search = {"p": SearchRange(0.1, 0.95), "q": SearchRange(1.05, 3.0), "r": SearchRange(1.05, 3.0),
              "k": SearchRange(0.05, 10.0, True), "K0": SearchRange(0.1, 30.0, True), "K1": SearchRange(0.1, 30.0, True),
              "K2": SearchRange(0.1, 30.0, True), "s0": SearchRange(1e-3, 2.0, True)}

    def _validate(self, eq_p: str) -> None:
        check_open_interval("p", self.p, 0.0, 1.0, eq_p)
        check_greater("q", self.q, 1.0, "eq. 19")
        check_greater("r", self.r, 1.0, "eq. 32")
        check_greater("k", self.k, 0.0, "eq. 34")
        for name in ("b0", "b1", "b2"):
            check_nonnegative(name, getattr(self, name), "eq. 34")
        check_nonnegative("s0", self.s0, "eq. 67")
        check_bounds(self.m1, self.m2)
        check_M0(self.M0)
        for name, eq in (("K0", "eq. 32"), ("K1", "eq. 25"), ("K2", "eq. 25")):
            self._gain(name, eq)

    def uses_split(self) -> bool:
        # eq. (41)'s scalar reading replaces M0 in the whole kernel; the nominal M0(q) only
        # multiplies q̈_d and v there: the products without the matrix
        return self.M0 == "nominal" and type(self).kernel is fixed_time_smc_law

    @property
    def gamma(self) -> float:
        """γ of eq. (35)."""
        return check_bounds(self.m1, self.m2)

    @property
    def is_continuous(self) -> bool:
        # with s0 > 0, τ is continuous in the state (for Fixed TSMC even though its slope jumps at δ1)
        return self.s0 > 0

    def _values(self, surface: float, delta: float, b1: float, l_coefficients) -> dict[str, float]:
        l1, l2, l3 = l_coefficients
        return dict(surface=surface, p=self.p, q=self.q, delta=delta, r=self.r, k=self.k, b0=self.b0, b1=b1,
                    b2=self.b2, gamma=self.gamma, s0=self.s0, l1=l1, l2=l2, l3=l3, M0_scalar=self._m0_scalar())

    def gain_values(self) -> dict:
        return {name: self._gain(name, "eq. 32" if name == "K0" else "eq. 25") for name in GAINS.names}


@dataclass(frozen=True)
class FCFSMC(FixedTimeSMC):
    """Fast continuous fixed-time SMC, eqs. (30)-(35) with the boundary layer (67).

    Defaults are Table 1 and s0 = 5e-3 of Remark 11. ``s0 = 0`` gives the unsmoothed eq. (33),
    safe at s = 0 (τ2 = 0 there). Gains K0, K1, K2 are scalars (times I) or diagonals.

    ``M0`` chooses the inertia used in τ0 and τ1 (docs/paper-notes.md, item 7): ``"nominal"``
    builds M0(q) from the nominal model, ``"scalar"`` uses eq. (41), M0 = 2/(m1 + m2) I.
    C0 and G0 come from ``model`` either way.

    Parameters
    ----------
    delta : boundary of the cubic zone of s^p, 0 < delta <= 1 (eq. 15); the other parameters are
        those of :class:`FixedTimeSMC`.
    """

    delta: float = TABLE1["delta"]

    name = "fcfsmc"
    ranges = {**FixedTimeSMC.ranges, "delta": Range(0.0, 1.0, True, False, "eq. 15")}
    search = {**FixedTimeSMC.search, "delta": SearchRange(0.01, 1.0, True)}

    def __post_init__(self):
        self._validate("eq. 15")
        check_p_delta(self.p, self.delta)  # 1e-100 <= delta <= 1: l1..l3 of eq. (16) stay finite

    def parameter_values(self) -> dict[str, float]:
        return self._values(FCFSM_SURFACE, self.delta, self.b1, _sp_coefficients(self.p, self.delta))

    def c_surface(self) -> tuple[dict, str, str]:
        """For :func:`fixed_time_smc_c`: the C of s^p (eq. 15) and f^p (eq. 17) in the surface (25)."""
        l1, l2, l3 = _sp_coefficients(self.p, self.delta)
        surface = ("        const real sp = fx_s_p(e, c_p, c_delta, c_l1, c_l2, c_l3);  /* eq. (15) */\n"
                   "        const real fp = fx_f_p(e, c_p, c_delta, c_l1, c_l2, c_l3);  /* eq. (17) */\n")
        return dict(delta=self.delta, l1=l1, l2=l2, l3=l3, b1=self.b1), surface, "eq. (25)"


__all__ = ["FCFSMC", "FixedTimeSMC", "fixed_time_smc_law", "fixed_time_smc_begin", "fixed_time_smc_finish",
           "fixed_time_smc_c", "surface_terms", "robust_gain", "boundary_layer_torque"]
