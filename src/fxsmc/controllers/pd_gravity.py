r"""PD + gravity compensation, the comparator of Section 5, eq. (75).

As printed, τ = k_d ė + k_p e + G0(q) with e = q - q_d is positive feedback. The default
``sign="stabilising"`` is τ = -k_p e - k_d ė + G0(q) (docs/paper-notes.md, item 3);
``sign="printed"`` is the text as printed and diverges.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._jit import kernel
from .._kinds import STATUS_OK
from .._layout import Layout, Rows
from .._validation import check_choice
from ..paper import EXPERIMENT
from ..plants import Plant
from ..plugins import IN, OUT
from .base import Controller, default_model

PARAMETERS = Layout("sign")
GAINS = Rows("kp", "kd")
P = PARAMETERS.index
G = GAINS.index


@kernel
def pd_gravity_law(par, gains, state, t, x, M0, out, W):
    """Eq. (75) in its stabilising sign (or as printed)."""
    n = x.shape[1]
    sign = par[P.sign]
    for i in range(n):
        e = x[IN.q, i] - x[IN.q_d, i]
        de = x[IN.dq, i] - x[IN.dq_d, i]
        out[OUT.part0, i] = x[IN.g0, i]
        out[OUT.part1, i] = sign * (gains[G.kp, i] * e + gains[G.kd, i] * de)
        out[OUT.part2, i] = 0.0
        out[OUT.s, i] = 0.0
        out[OUT.tau, i] = out[OUT.part0, i] + out[OUT.part1, i]
    return STATUS_OK


def pd_gravity_c(c, t) -> tuple[str, str]:
    """PD + gravity, eq. (75): tau = G0(q) - kp e - kd de (stabilising) or + (as printed)."""
    from ..export import laws_c as C  # the shared C helpers (export imports the laws, not the reverse)

    sign = -1.0 if c.sign == "stabilising" else 1.0
    consts = C.consts(t, {"sign": sign}, {"kp": C.diag(c, "kp"), "kd": C.diag(c, "kd")})
    body = f"""{C.SIGNATURE}
{{
    real g0[N];
    int i;
    (void)ddqd;
    nom_gravity(q, g0);
    for (i = 0; i < N; ++i) {{
        const real e = q[i] - qd[i];
        const real de = dq[i] - dqd[i];
        tau[i] = g0[i] + c_sign * (c_kp[i] * e + c_kd[i] * de);  /* eq. (75) */
    }}
}}
"""
    return consts, body


@dataclass(frozen=True)
class PDGravity(Controller):
    """PD + gravity, eq. (75). Defaults: Section 5, k_p = diag(200, 200), k_d = diag(100, 80) on
    its two joints; on an arm with another number of joints (a robot), every joint takes Section
    5's first-joint gains, k_p = 200, k_d = 100 (the paper gives no others).

    Parameters
    ----------
    kp, kd : positive proportional and derivative gains (scalars or diagonals).
    sign : "stabilising" (default) or "printed" (see above).
    model : the nominal model whose G0(q) is compensated.
    """

    kp: float | tuple = EXPERIMENT["pd_kp"]
    kd: float | tuple = EXPERIMENT["pd_kd"]
    sign: str = "stabilising"
    model: Plant = field(default_factory=default_model)

    name = "pd-gravity"
    kernel = pd_gravity_law
    c_law = pd_gravity_c
    parameters = PARAMETERS
    gain_rows = GAINS

    def __post_init__(self):
        for name, default in (("kp", EXPERIMENT["pd_kp"]), ("kd", EXPERIMENT["pd_kd"])):
            if getattr(self, name) is default and self.n != len(default):  # not given: per joint
                object.__setattr__(self, name, float(default[0]))
        self._gain("kp", "eq. 75")
        self._gain("kd", "eq. 75")
        check_choice("sign", self.sign, ("stabilising", "printed"), "eq. 75, docs/paper-notes.md item 3")

    @property
    def is_continuous(self) -> bool:
        return True

    def parameter_values(self) -> dict[str, float]:
        return dict(sign=-1.0 if self.sign == "stabilising" else 1.0)

    def gain_values(self) -> dict:
        return {name: self._gain(name, "eq. 75") for name in GAINS.names}


__all__ = ["PDGravity"]
