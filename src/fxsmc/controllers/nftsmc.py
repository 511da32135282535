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
from .base import Controller, check_M0, default_model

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
    parameters = PARAMETERS
    gain_rows = GAINS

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
