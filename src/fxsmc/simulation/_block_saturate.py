"""The saturation block of a control instant (Section 5's torque limit): the law's command,
checked finite, clamped to |τ_i| <= τ_max,i and held (zero-order hold) as ws.held[tau]; in C it
is part of the exported law (``P_control`` saturates, fxsmc.export.law_file)."""

from __future__ import annotations

import math

from .._jit import inline_kernel
from .._kinds import STATUS_OK, STATUS_TORQUE_NONFINITE
from ..plugins import OUT
from ._lane_math import lane_kernel
from ._lane_tables import AT, LANES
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


#: a lane's stop code for a command that is not finite (the lane tables hold floats)
_STOP_TORQUE = float(STATUS_TORQUE_NONFINITE)


@lane_kernel
def saturate_lanes_arm(ctx, k, j, t):
    """The block on the two-link lanes: the rows tau = clip(cmd, -τ_max, τ_max); a lane whose
    command is not finite gets its stop code."""
    Z = ctx.Z
    L = LANES
    tm1, tm2 = ctx.tau_max[0], ctx.tau_max[1]
    for l in range(L):
        c1, c2 = Z[(AT.cmd + 0) * L + l], Z[(AT.cmd + 1) * L + l]
        Z[(AT.tau + 0) * L + l] = min(max(c1, -tm1), tm1)
        Z[(AT.tau + 1) * L + l] = min(max(c2, -tm2), tm2)
        Z[AT.stop * L + l] = Z[AT.stop * L + l] if (math.isfinite(c1) and math.isfinite(c2)) else _STOP_TORQUE
    return STATUS_OK


@lane_kernel
def saturate_lanes_robot(ctx, k, j, t):
    """The block on the robot lanes: HELD = clip(CMD, -τ_max, τ_max); a lane whose command is not
    finite gets its stop code."""
    CMD, HELD, stop, tau_max = ctx.CMD, ctx.HELD, ctx.stop, ctx.tau_max
    L = LANES
    n = tau_max.shape[0]
    for l in range(L):
        finite = True
        for i in range(n):
            finite = finite and math.isfinite(CMD[i * L + l])
        stop[l] = stop[l] if finite else _STOP_TORQUE
    for i in range(n):
        tm = tau_max[i]
        for l in range(L):
            HELD[i * L + l] = min(max(CMD[i * L + l], -tm), tm)
    return STATUS_OK
