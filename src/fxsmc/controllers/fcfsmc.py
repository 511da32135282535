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


from .._jit import kernel

from .._validation import check_greater, check_half_open, check_nonnegative, check_open_interval
from ..functions import _f_p_l, _fixed_tsm, _fixed_tsm_slope, _h_q, _s_p_l, _sig, _sp_coefficients
from ..plants import Plant
from ._common import HEADER, matvec_add, nominal_terms, norm, norm_sum
from .base import FCFSMC_KIND, Controller, check_bounds, check_M0, default_model

FCFSM_SURFACE, FIXED_TSM_SURFACE = 1.0, 2.0

# packed layout after the common header
(SURF, P, Q, DELTA, R, K, B0, B1, B2, GAMMA, S0, L1, L2, L3, GAINS) = range(HEADER, HEADER + 15)


@kernel
def fixed_time_smc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W):
    """Eqs. (30)-(35) and (67) on the FCFSM surface (25), or eq. (70) on the Fixed TSM surface (27)."""
    n = q.shape[0]
    nominal_terms(par, model_kind, model_par, q, dq, W)
    M0, cq0, g0 = W[0:n], W[n], W[n + 1]
    v = W[n + 2]
    p, qq, delta, r = par[P], par[Q], par[DELTA], par[R]
    l1, l2, l3 = par[L1], par[L2], par[L3]
    fcfsm = par[SURF] == FCFSM_SURFACE
    tau0, tau1, tau2 = parts[0], parts[1], parts[2]
    for i in range(n):
        e = q[i] - qd[i]
        de = dq[i] - dqd[i]
        k0, k1, k2 = par[GAINS + i], par[GAINS + n + i], par[GAINS + 2 * n + i]
        if fcfsm:
            sp = _s_p_l(e, p, delta, l1, l2, l3)
            fp = _f_p_l(e, p, delta, l1, l2, l3)
        else:
            sp = _fixed_tsm(e, p, delta)
            fp = _fixed_tsm_slope(e, p, delta)
        s[i] = de + k1 * sp + k2 * _sig(e, qq)  # eq. (25) / (27)
        v[i] = (k1 * fp + k2 * _h_q(e, qq)) * de
        tau0[i] = cq0[i] + g0[i]
        tau1[i] = -k0 * _sig(s[i], r)
    matvec_add(M0, ddqd, tau0, 1.0)  # eq. (31)
    matvec_add(M0, v, tau1, -1.0)  # eq. (32)
    gamma = par[GAMMA]
    dq_norm = norm(dq)
    u = (par[K] + par[B0] + par[B1] * norm(q) + par[B2] * dq_norm * dq_norm + gamma * norm_sum(tau0, tau1)) / (1.0 - gamma)
    denom = norm(s) + par[S0]  # eq. (67); s0 = 0 is the unsmoothed eq. (33)
    for i in range(n):
        tau2[i] = -s[i] / denom * u if denom > 0.0 else 0.0
        tau[i] = tau0[i] + tau1[i] + tau2[i]


@dataclass(frozen=True)
class FixedTimeSMC(Controller):
    """The gains shared by FCFSMC (30)-(35) and Fixed TSMC (70): Table 1's defaults, s0 of
    Remark 11, and the M0 reading (NOTES.md item 7). Not used directly: its two laws differ in
    the surface function and its boundary (``delta`` / ``delta1``)."""

    p: float = 0.5
    q: float = 1.5
    r: float = 1.2
    k: float = 1.0
    K0: float | tuple = 2.0
    K1: float | tuple = 2.0
    K2: float | tuple = 2.0
    b0: float = 12.0
    b1: float = 2.2
    b2: float = 2.8
    m1: float = 0.09
    m2: float = 0.2
    s0: float = 5e-3
    M0: str = "nominal"
    model: Plant = field(default_factory=default_model)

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

    @property
    def gamma(self) -> float:
        """γ of eq. (35)."""
        return check_bounds(self.m1, self.m2)

    @property
    def is_continuous(self) -> bool:
        # with s0 > 0, τ is continuous in the state (for Fixed TSMC even though its slope jumps at δ1)
        return self.s0 > 0

    def _pack(self, surface: float, delta: float, b1: float, l_coefficients, eq: str) -> list[float]:
        return [surface, self.p, self.q, delta, self.r, self.k, self.b0, b1, self.b2, self.gamma, self.s0,
                *l_coefficients, *self._gain("K0", eq), *self._gain("K1", eq), *self._gain("K2", eq)]


@dataclass(frozen=True)
class FCFSMC(FixedTimeSMC):
    """Fast continuous fixed-time SMC, eqs. (30)-(35) with the boundary layer (67).

    Defaults are Table 1 and s0 = 5e-3 of Remark 11. ``s0 = 0`` gives the unsmoothed eq. (33),
    safe at s = 0 (τ2 = 0 there). Gains K0, K1, K2 are scalars (times I) or diagonals.

    ``M0`` chooses the inertia used in τ0 and τ1 (NOTES.md item 7): ``"nominal"`` builds
    M0(q) from the nominal model, ``"scalar"`` uses eq. (41), M0 = 2/(m1 + m2) I.
    C0 and G0 come from ``model`` either way.
    """

    delta: float = 0.01

    kind = FCFSMC_KIND
    name = "fcfsmc"

    def __post_init__(self):
        self._validate("eq. 15")
        check_half_open("delta", self.delta, 0.0, 1.0, "eq. 15")

    def _pack_law(self) -> list[float]:
        return self._pack(FCFSM_SURFACE, self.delta, self.b1, _sp_coefficients(self.p, self.delta), "eq. 32")


__all__ = ["FCFSMC", "FixedTimeSMC", "fixed_time_smc_torque"]
