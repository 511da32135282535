r"""PD + gravity compensation, the comparator of Section 5, eq. (75).

As printed, τ = k_d ė + k_p e + G0(q) with e = q - q_d is positive feedback. The default
``sign="stabilising"`` is τ = -k_p e - k_d ė + G0(q) (NOTES.md item 3); ``sign="printed"``
is the text as printed and diverges.
"""

from __future__ import annotations

from dataclasses import dataclass, field


from .._jit import kernel

from .._validation import check_choice
from ._common import HEADER, nominal_terms
from .base import PD_GRAVITY_KIND, Controller, default_model
from ..plants import Plant

(SIGN, GAINS) = range(HEADER, HEADER + 2)


@kernel
def pd_gravity_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W):
    """Eq. (75) in its stabilising sign (or as printed)."""
    n = q.shape[0]
    nominal_terms(par, model_kind, model_par, q, dq, W)
    g0 = W[n + 1]
    sign = par[SIGN]
    for i in range(n):
        e = q[i] - qd[i]
        de = dq[i] - dqd[i]
        parts[0, i] = g0[i]
        parts[1, i] = sign * (par[GAINS + i] * e + par[GAINS + n + i] * de)
        parts[2, i] = 0.0
        s[i] = 0.0
        tau[i] = parts[0, i] + parts[1, i]


@dataclass(frozen=True)
class PDGravity(Controller):
    """PD + gravity, eq. (75). Defaults: Section 5, k_p = diag(200, 200), k_d = diag(100, 80)."""

    kp: float | tuple = (200.0, 200.0)
    kd: float | tuple = (100.0, 80.0)
    sign: str = "stabilising"
    model: Plant = field(default_factory=default_model)

    kind = PD_GRAVITY_KIND
    name = "pd-gravity"

    def __post_init__(self):
        self._gain("kp", "eq. 75")
        self._gain("kd", "eq. 75")
        check_choice("sign", self.sign, ("stabilising", "printed"), "eq. 75, NOTES.md item 3")

    @property
    def is_continuous(self) -> bool:
        return True

    def _pack_law(self) -> list[float]:
        sign = -1.0 if self.sign == "stabilising" else 1.0
        return [sign, *self._gain("kp", "eq. 75"), *self._gain("kd", "eq. 75")]


__all__ = ["PDGravity"]
