"""The saturation block of a control instant (Section 5's torque limit): the law's command,
checked finite, clamped to |τ_i| <= τ_max,i and held (zero-order hold) as ws.held[tau]; in C it
is part of the exported law (``P_control`` saturates, fxsmc.export.law_file)."""

from __future__ import annotations

import math

from .._jit import inline_kernel
from .._kinds import STATUS_OK, STATUS_TORQUE_NONFINITE
from ..plugins import OUT
from ._system import HELD

HD = HELD.index


@inline_kernel
def saturate(sys_, cfg, k, j, t, q, dq, ws):
    """The block: ws.held[tau] = clip(ws.y_law[tau], -τ_max, τ_max); a non-finite command stops."""
    n = ws.held.shape[1]
    tau_max = sys_.tau_max
    for i in range(n):
        c = ws.y_law[OUT.tau, i]
        if not math.isfinite(c):
            return STATUS_TORQUE_NONFINITE
        ws.held[HD.tau, i] = min(max(c, -tau_max[i]), tau_max[i])
    return STATUS_OK


def saturate_call_c(c) -> list[str]:
    return []  # P_control has saturated the torque (the law block's call)
