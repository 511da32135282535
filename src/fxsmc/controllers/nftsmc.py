r"""NFTSMC of Yang and Yang, eq. (72).

.. math::
    s_3 = e + \mathrm{Sig}^{\Gamma_1}(e) + \mathrm{Sig}^{\Gamma_2}(\dot e), \quad
    \zeta = \|M_0^{-1}\|(b_0 + b_1\|q\| + b_2\|\dot q\|^2), \quad
    F_2 = -M_0^{-1}(C_0\dot q + G_0) - \ddot q_d, \\
    \tau = -M_0\left[M_2 s_3 + (\zeta + M_1)\frac{s_3}{\|s_3\|} + F_2
        + \Gamma_2^{-1}(I + \Gamma_1 D^{\Gamma_1 - I}(e))\,\mathrm{Sig}^{2I - \Gamma_2}(\dot e)\right].

"C(q, q̇)" inside F2 is read as the nominal Coriolis vector C0 q̇ (NOTES.md item 11); the
surface gains are 1 as printed. ‖M0^-1‖ is the spectral norm (NOTES.md item 6).
"""

from __future__ import annotations

from dataclasses import dataclass, field


from .._jit import kernel

from .._linalg import min_eigenvalue_sym, solve_spd
from .._validation import check_greater, check_nonnegative
from ..functions import _abs_pow, _sig
from ..plants import Plant
from ._common import HEADER, matvec_add, nominal_terms, norm
from .base import NFTSMC_KIND, Controller, check_M0, default_model

(B0, B1, B2, BIG_M1, BIG_M2, S0, GAINS) = range(HEADER, HEADER + 7)


@kernel
def nftsmc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W):
    """Eq. (72)."""
    n = q.shape[0]
    nominal_terms(par, model_kind, model_par, q, dq, W)
    M0, cq0, g0 = W[0:n], W[n], W[n + 1]
    h, f2, cont, sw = W[n + 2], W[n + 3], W[n + 4], W[n + 5]
    scratch = W[n + 6 : 2 * n + 6]
    for i in range(n):
        h[i] = cq0[i] + g0[i]
    solve_spd(M0, h, f2, scratch)
    q_norm = norm(q)
    dq_norm = norm(dq)
    zeta = (par[B0] + par[B1] * q_norm + par[B2] * dq_norm * dq_norm) / min_eigenvalue_sym(M0, scratch)
    for i in range(n):
        e = q[i] - qd[i]
        de = dq[i] - dqd[i]
        g1, g2 = par[GAINS + i], par[GAINS + n + i]
        s[i] = e + _sig(e, g1) + _sig(de, g2)
        f2[i] = -f2[i] - ddqd[i]
    s_norm = norm(s)
    denom = s_norm + par[S0]
    for i in range(n):
        e = q[i] - qd[i]
        de = dq[i] - dqd[i]
        g1, g2 = par[GAINS + i], par[GAINS + n + i]
        cont[i] = par[BIG_M2] * s[i] + (1.0 + g1 * _abs_pow(e, g1 - 1.0)) * _sig(de, 2.0 - g2) / g2
        sw[i] = (zeta + par[BIG_M1]) * s[i] / denom if denom > 0.0 else 0.0
    for k in range(3):
        for i in range(n):
            parts[k, i] = 0.0
    matvec_add(M0, f2, parts[0], -1.0)
    matvec_add(M0, cont, parts[1], -1.0)
    matvec_add(M0, sw, parts[2], -1.0)
    for i in range(n):
        tau[i] = parts[0, i] + parts[1, i] + parts[2, i]


@dataclass(frozen=True)
class NFTSMC(Controller):
    """NFTSMC, eq. (72). Defaults: Section 4.2 (Γ1 = diag(2, 2), Γ2 = diag(5/3, 5/3),
    M1 = M2 = 2; b0, b1, b2 of Table 1). ``s0 = 0`` (default) is the printed s3/‖s3‖;
    ``s0 > 0`` adds a boundary layer s3/(‖s3‖ + s0)."""

    Gamma1: float | tuple = 2.0
    Gamma2: float | tuple = 5.0 / 3.0
    M1: float = 2.0
    M2: float = 2.0
    b0: float = 12.0
    b1: float = 2.2
    b2: float = 2.8
    s0: float = 0.0
    M0: str = "nominal"
    m1: float = 0.09
    m2: float = 0.2
    model: Plant = field(default_factory=default_model)

    kind = NFTSMC_KIND
    name = "nftsmc"

    def __post_init__(self):
        g1 = self._gain("Gamma1", "eq. 72")
        g2 = self._gain("Gamma2", "eq. 72")
        for i, (a, b) in enumerate(zip(g1, g2)):
            if not 1.0 < b < 2.0:
                raise ValueError(f"Gamma2 must satisfy 1 < Gamma2 < 2 (eq. 72, Yang and Yang), got {b:g} on joint {i + 1}")
            if not a > b:
                raise ValueError(f"Gamma1 must satisfy Gamma1 > Gamma2 (eq. 72, Yang and Yang), got {a:g} <= {b:g} on joint {i + 1}")
        check_greater("M1", self.M1, 0.0, "eq. 72")
        check_greater("M2", self.M2, 0.0, "eq. 72")
        for name in ("b0", "b1", "b2"):
            check_nonnegative(name, getattr(self, name), "eq. 72")
        check_nonnegative("s0", self.s0, "eq. 72")
        check_M0(self.M0)

    @property
    def is_continuous(self) -> bool:
        return self.s0 > 0

    def _pack_law(self) -> list[float]:
        return [self.b0, self.b1, self.b2, self.M1, self.M2, self.s0,
                *self._gain("Gamma1", "eq. 72"), *self._gain("Gamma2", "eq. 72")]


__all__ = ["NFTSMC"]
