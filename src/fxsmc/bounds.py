r"""The settling-time bound of Theorem 2, eqs. (44)-(46).

.. math::
    T_r \le \frac{2}{k (m_1+m_2)^{1/2}}
        + \frac{2}{n^{\frac{1-r}{2}} \lambda_{\min}(K_0) (m_1+m_2)^{\frac{r+1}{2}} (r-1)}, \\
    T_s \le \frac{2^{\frac{1-p}{2}}}{(1-p)\lambda_{\min}(K_1)}
        + \frac{(2/n)^{\frac{1-q}{2}}}{(q-1)\lambda_{\min}(K_2)}, \qquad T_{\max} = T_r + T_s.

The bound is printed exactly as in the paper; it is a property of the proof, and
:mod:`fxsmc` measures the actual settling times against it rather than trusting it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import ParameterError, check_greater, check_open_interval, check_ordered, positive_diagonal
from .paper import TABLE1


@dataclass(frozen=True)
class SettlingTimeBound:
    """T_r (reaching, eq. 45), T_s (sliding, eq. 46) and T_max = T_r + T_s (eq. 44), in seconds."""

    T_r: float
    T_s: float

    @property
    def T_max(self) -> float:
        return self.T_r + self.T_s


def settling_time_bound(n: int = 2, *, k: float = TABLE1["k"], K0=TABLE1["K0"], K1=TABLE1["K1"], K2=TABLE1["K2"],
                        r: float = TABLE1["r"], p: float = TABLE1["p"], q: float = TABLE1["q"], m1: float = TABLE1["m1"],
                        m2: float = TABLE1["m2"]) -> SettlingTimeBound:
    """Theorem 2's bound for an n-joint arm (defaults: Table 1). Gains are scalars or diagonals;
    only their smallest eigenvalue enters.

    n : number of joints. k, K0, r : the reaching law's gains and exponent (eqs. 31, 45).
    K1, K2, p, q : the sliding surface's gains and exponents (eqs. 25, 46). m1, m2 : the bounds
    m1 I <= M0 M^-1 <= m2 I of eq. (36).
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ParameterError(f"n must be a positive integer (eq. 45), got {n!r}")
    check_greater("k", k, 0.0, "eq. 45")
    check_greater("r", r, 1.0, "eq. 45")
    check_open_interval("p", p, 0.0, 1.0, "eq. 46")
    check_greater("q", q, 1.0, "eq. 46")
    check_ordered("m1", m1, "m2", m2, "eq. 36")
    lam0 = positive_diagonal("K0", K0, None, "eq. 45").min()
    lam1 = positive_diagonal("K1", K1, None, "eq. 46").min()
    lam2 = positive_diagonal("K2", K2, None, "eq. 46").min()
    msum = m1 + m2
    T_r = 2.0 / (k * msum**0.5) + 2.0 / (n ** ((1.0 - r) / 2.0) * lam0 * msum ** ((r + 1.0) / 2.0) * (r - 1.0))
    T_s = 2.0 ** ((1.0 - p) / 2.0) / ((1.0 - p) * lam1) + (2.0 / n) ** ((1.0 - q) / 2.0) / ((q - 1.0) * lam2)
    return SettlingTimeBound(float(T_r), float(T_s))
