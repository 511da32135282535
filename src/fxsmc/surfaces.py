r"""The sliding surfaces compared in Section 3.2 (array forms; the controllers compute the same
surfaces inside their compiled kernels).

* FCFSM (25):      s  = ė + K1 S^p(e) + K2 S^q(e)
* Fixed TSM (27):  s1 = ė + K1 s1^p(e) + K2 sig^q(e)
* SFSM (29):       s2 = ė + K1 s2(e) + K2 sig^q(e)
* NFTSM (72):      s3 = e + Sig^Γ1(e) + Sig^Γ2(ė)

On a surface (s = 0) the error obeys ė = -K1 φ(e) - K2 sig^q(e); :func:`sliding_dynamics`
gives that right-hand side, used for Fig. 4.
"""

from __future__ import annotations

import numpy as np

from .functions import _sig_u, fixed_tsm, s_p, s_q, sfsm


def _arr(x):
    return np.asarray(x, dtype=float)


def fcfsm_surface(e, de, K1=2.0, K2=2.0, p: float = 0.5, q: float = 1.5, delta: float = 0.01):
    """Eq. (25); gains are scalars or per-joint arrays (diagonals)."""
    return _arr(de) + _arr(K1) * s_p(e, p, delta) + _arr(K2) * s_q(e, q)


def fixed_tsm_surface(e, de, K1=2.0, K2=2.0, p: float = 0.5, q: float = 1.5, delta1: float = 0.01):
    """Eq. (27) of Su et al."""
    return _arr(de) + _arr(K1) * fixed_tsm(e, p, delta1) + _arr(K2) * s_q(e, q)


def sfsm_surface(e, de, K1=2.0, K2=2.0, q: float = 1.5, delta2: float = 0.3):
    """Eq. (29) of Zhang et al., with the corrected s2 of eq. (28)."""
    return _arr(de) + _arr(K1) * sfsm(e, delta2) + _arr(K2) * s_q(e, q)


def nftsm_surface(e, de, Gamma1=2.0, Gamma2=5.0 / 3.0):
    """Eq. (72) of Yang and Yang, unit surface gains as printed."""
    e = _arr(e)
    # per-joint exponents: the sig ufunc broadcasts them like any other argument
    return e + _sig_u(e, _arr(Gamma1)) + _sig_u(_arr(de), _arr(Gamma2))


SURFACES = ("fcfsm", "fixed-tsm", "sfsm")


def sliding_dynamics(surface: str, e, K1: float = 2.0, K2: float = 2.0, p: float = 0.5, q: float = 1.5,
                     delta: float = 0.01, delta1: float = 0.01, delta2: float = 0.3):
    """ė on the surface s = 0 (eq. 55 for FCFSM, and its analogues for (27) and (29))."""
    if surface == "fcfsm":
        return -(fcfsm_surface(e, 0.0, K1, K2, p, q, delta))
    if surface == "fixed-tsm":
        return -(fixed_tsm_surface(e, 0.0, K1, K2, p, q, delta1))
    if surface == "sfsm":
        return -(sfsm_surface(e, 0.0, K1, K2, q, delta2))
    raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
