r"""SFSMC of Zhang et al., eq. (71), on the SFSM surface (29) with the corrected s2 of eq. (28).

.. math::
    \eta = K_1 M_0 B(e)\dot e + K_2 M_0 D^{\beta-1}(e)\dot e - C_0\dot q - G_0 - M_0\ddot q_d, \\
    \tau_0 = -K_3\,\mathrm{Sig}^{v_1}(s_2) - K_4\,\mathrm{Sig}^{v_2}(s_2), \\
    \tau_1 = -\mathrm{sgn}(s_2)\frac{b_0 + b_1\|\dot q\|^2 + \gamma\|\tau_0 - \eta\|}{1-\gamma},
    \qquad \tau = -\eta + \tau_0 + \tau_1,

with B = diag(s2'(e_i)), D^(β-1) = diag(|e_i|^(β-1)) and the surface
s2 = ė + K1 s2(e) + K2 sig^β(e) (β in the role of q of eq. 29, NOTES.md item 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field


from .._jit import kernel

from .._validation import check_choice, check_greater, check_nonnegative, check_open_interval
from ..functions import _abs_pow, _sfsm, _sfsm_slope, _sgn, _sig
from ..plants import Plant
from ._common import HEADER, matvec_add, nominal_terms, norm
from .base import SFSMC_KIND, Controller, check_bounds, check_M0, default_model

SWITCH_SIGN, SWITCH_BOUNDARY_LAYER = 0.0, 1.0
SLOPE_PRINTED, SLOPE_EXACT = 0.0, 1.0

(DELTA2, BETA, V1, V2, B0, B1, GAMMA, SWITCH, S0, SLOPE, GAINS) = range(HEADER, HEADER + 11)


@kernel
def sfsmc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W):
    """Eq. (71)."""
    n = q.shape[0]
    nominal_terms(par, model_kind, model_par, q, dq, W)
    M0, cq0, g0 = W[0:n], W[n], W[n + 1]
    w = W[n + 2]
    d2, beta, v1, v2 = par[DELTA2], par[BETA], par[V1], par[V2]
    slope_factor = beta if par[SLOPE] == SLOPE_EXACT else 1.0
    minus_eta, tau0, tau1 = parts[0], parts[1], parts[2]
    for i in range(n):
        e = q[i] - qd[i]
        de = dq[i] - dqd[i]
        k1, k2, k3, k4 = par[GAINS + i], par[GAINS + n + i], par[GAINS + 2 * n + i], par[GAINS + 3 * n + i]
        s[i] = de + k1 * _sfsm(e, d2) + k2 * _sig(e, beta)  # eq. (29)
        w[i] = (k1 * _sfsm_slope(e, d2) + k2 * slope_factor * _abs_pow(e, beta - 1.0)) * de
        minus_eta[i] = cq0[i] + g0[i]
        tau0[i] = -k3 * _sig(s[i], v1) - k4 * _sig(s[i], v2)
    matvec_add(M0, w, minus_eta, -1.0)
    matvec_add(M0, ddqd, minus_eta, 1.0)
    gamma = par[GAMMA]
    acc = 0.0
    for i in range(n):
        acc += (tau0[i] + minus_eta[i]) ** 2
    dq_norm = norm(dq)
    u = (par[B0] + par[B1] * dq_norm * dq_norm + gamma * acc**0.5) / (1.0 - gamma)
    if par[SWITCH] == SWITCH_SIGN:
        for i in range(n):
            tau1[i] = -_sgn(s[i]) * u
    else:  # Remark 12: boundary layer as in eq. (67)
        denom = norm(s) + par[S0]
        for i in range(n):
            tau1[i] = -s[i] / denom * u if denom > 0.0 else 0.0
    for i in range(n):
        tau[i] = minus_eta[i] + tau0[i] + tau1[i]


@dataclass(frozen=True)
class SFSMC(Controller):
    """SFSMC, eq. (71). Defaults: Section 4.2 (K3 = K4 = 5, v1 = 2.5, v2 = 0.5, δ2 = 0.3,
    β = 1.9; K1, K2, b0, b1, m1, m2 from Table 1).

    ``switching="sign"`` is eq. (71) as printed; ``"boundary-layer"`` replaces sgn(s2) by
    s2/(‖s2‖ + s0) as in the experiment (Remark 12). ``eta_slope="printed"`` uses
    D^(β-1)(e) as printed; ``"exact"`` uses the true slope β|e|^(β-1) of sig^β (NOTES.md item 10).
    """

    delta2: float = 0.3
    beta: float = 1.9
    v1: float = 2.5
    v2: float = 0.5
    K1: float | tuple = 2.0
    K2: float | tuple = 2.0
    K3: float | tuple = 5.0
    K4: float | tuple = 5.0
    b0: float = 12.0
    b1: float = 2.2
    m1: float = 0.09
    m2: float = 0.2
    switching: str = "sign"
    s0: float = 5e-3
    eta_slope: str = "printed"
    M0: str = "nominal"
    model: Plant = field(default_factory=default_model)

    kind = SFSMC_KIND
    name = "sfsmc"

    def __post_init__(self):
        import math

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
        check_choice("eta_slope", self.eta_slope, ("printed", "exact"), "eq. 71, NOTES.md item 10")
        for name in ("K1", "K2", "K3", "K4"):
            self._gain(name, "eq. 71")

    @property
    def gamma(self) -> float:
        return check_bounds(self.m1, self.m2)

    @property
    def is_continuous(self) -> bool:
        return self.switching == "boundary-layer" and self.s0 > 0

    def _pack_law(self) -> list[float]:
        switch = SWITCH_SIGN if self.switching == "sign" else SWITCH_BOUNDARY_LAYER
        slope = SLOPE_PRINTED if self.eta_slope == "printed" else SLOPE_EXACT
        gains = [g for name in ("K1", "K2", "K3", "K4") for g in self._gain(name, "eq. 71")]
        return [self.delta2, self.beta, self.v1, self.v2, self.b0, self.b1, self.gamma, switch, self.s0, slope, *gains]


__all__ = ["SFSMC"]
