"""A user's own law in fxsmc's compiled loop: super-twisting sliding mode control (Levant).

    s = ė + λ e,   τ = M0 (q̈_d - λ ė + u) + C0 q̇ + G0,
    u = -k1 |s|^(1/2) sgn(s) + v,   v̇ = -k2 sgn(s)      (v is the law's state)

Nothing in fxsmc is edited: the kernel has fxsmc.plugins' law signature. Run it as a script.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from fxsmc import Controller, TwoLinkArm, paper_reference, simulate
from fxsmc._layout import Layout, Rows
from fxsmc.plugins import IN, OUT, STATUS_OK, law_kernel

PARAMETERS, GAINS = Layout("lam"), Rows("k1", "k2")
P, G = PARAMETERS.index, GAINS.index
T_PREV = 0  # state: [time of the last call, v_1 .. v_n]


@law_kernel
def super_twisting_law(par, gains, state, t, x, M0, out, W):
    n = x.shape[1]
    h = t - state[T_PREV] if state[T_PREV] == state[T_PREV] else 0.0  # NaN before the first call
    state[T_PREV] = t
    a = W[0]  # M0 multiplies this: q̈_d - λ ė + u
    for i in range(n):
        e = x[IN.q, i] - x[IN.q_d, i]
        de = x[IN.dq, i] - x[IN.dq_d, i]
        s = de + par[P.lam] * e
        sgn = (s > 0.0) - (s < 0.0)
        state[1 + i] -= h * gains[G.k2, i] * sgn  # v̇ = -k2 sgn(s), explicit Euler over the period
        u = -gains[G.k1, i] * math.sqrt(abs(s)) * sgn + state[1 + i]
        a[i] = x[IN.ddq_d, i] - par[P.lam] * de + u
        out[OUT.s, i], out[OUT.part0, i], out[OUT.part2, i] = s, x[IN.cq0, i] + x[IN.g0, i], 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M0[i, j] * a[j]
        out[OUT.part1, i] = acc
        out[OUT.tau, i] = out[OUT.part0, i] + acc
    return STATUS_OK


@dataclass(frozen=True)
class SuperTwisting(Controller):
    """Super-twisting SMC: surface slope ``lam`` > 0, gains ``k1``, ``k2`` > 0 (per joint)."""

    lam: float = 5.0
    k1: float | tuple = 8.0
    k2: float | tuple = 20.0
    model: TwoLinkArm = field(default_factory=TwoLinkArm.paper_nominal)

    name = "super-twisting"
    kernel = super_twisting_law
    parameters = PARAMETERS
    gain_rows = GAINS
    is_continuous = True

    @property
    def state_size(self) -> int:
        return 1 + self.n

    def initial_state(self):
        return np.concatenate([[np.nan], np.zeros(self.n)])

    def parameter_values(self):
        return {"lam": self.lam}

    def gain_values(self):
        return {name: self._gain(name, "super-twisting") for name in GAINS.names}


if __name__ == "__main__":
    r = simulate(TwoLinkArm.paper_true(), SuperTwisting(), paper_reference(), q0=[1.0, 1.5], t_final=5.0,
                 dt=1e-4, settling_threshold=1e-3, keep_every=100)
    print("settling time (|e| < 1e-3):", r.metrics.settling_time, "s; final |e|:", np.abs(r.e[-1]))
