"""The actuator block of a control instant (beyond the paper, :class:`~.actuator.Actuator`): the
saturated command of instant j - delay (zero before the first arrives) plus the torque noise, as
the held actuator input ws.held[tau_in] (what the plant, or the torque loop of the stage block,
receives until the next instant); and its C."""

from __future__ import annotations

from .._jit import inline_kernel
from .._kinds import STATUS_OK
from ._block_noise import noise_draw
from ._noise import CHANNEL_TAU
from ._lane_math import lane_kernel
from ._lane_tables import AT, LANES
from ._system import HELD

HD = HELD.index


@inline_kernel
def delay_and_noise(cfg, key, j, ws):
    """The actuator's input at control instant j: the saturated command of instant j - delay
    (zero before the first arrives) plus the torque noise, into held[tau_in]."""
    n = ws.held.shape[1]
    held = ws.held
    d = cfg.delay
    sigma = cfg.torque_noise
    if d == 0:
        for i in range(n):
            held[HD.tau_in, i] = held[HD.tau, i]
    else:
        line = ws.delay_line
        slot = j % (d + 1)
        for i in range(n):
            line[slot, i] = held[HD.tau, i]
        arrived = (j - d) % (d + 1)
        for i in range(n):
            held[HD.tau_in, i] = line[arrived, i] if j >= d else 0.0
    if sigma > 0.0:
        for i in range(n):
            held[HD.tau_in, i] += sigma * noise_draw(key, j, CHANNEL_TAU, i, n)


@inline_kernel
def actuate(sys_, cfg, k, j, t, q, dq, ws):
    """The block: :func:`delay_and_noise` on the run's noise stream."""
    delay_and_noise(cfg, sys_.noise_key, j, ws)
    return STATUS_OK


@inline_kernel
def actuate_continuous(sys_, cfg, k, j, t, q, dq, ws):
    """The block in continuous time (DOPRI5: delay and noise act per control period and are
    refused there): the saturated command passes through."""
    n = ws.held.shape[1]
    for i in range(n):
        ws.held[HD.tau_in, i] = ws.held[HD.tau, i]
    return STATUS_OK


def actuate_call_c(c) -> list[str]:
    """The delay line (``line``, DELAY + 1 torques) and the torque noise, into ``tau_in``."""
    noise = c.torque_noise
    lines = [f"/* the actuator: the command of instant j - DELAY (0 before it arrives){' plus the torque noise' if noise else ''} */",
             "for (i = 0; i < N; ++i) {",
             "    line[j % (DELAY + 1)][i] = tau[i];",
             "    tau_in[i] = j >= DELAY ? line[(j - DELAY) % (DELAY + 1)][i] : 0.0;"]
    if noise:
        lines.append(f"    tau_in[i] += {c.t.lit(noise)} * noise(j, {CHANNEL_TAU}, i);")
    return lines + ["}"]


# the block's lane forms (.blocks.LaneForm): the ideal actuator only (no delay line, no noise
# stream in the lanes)

@lane_kernel
def actuate_lanes_arm(ctx, k, j, t):
    """The block on the two-link lanes, ideal: the plant receives the held command (rows tau_in)."""
    Z = ctx.Z
    L = LANES
    for i in range(2):
        for l in range(L):
            Z[(AT.tau_in + i) * L + l] = Z[(AT.tau + i) * L + l]
    return STATUS_OK


@lane_kernel
def actuate_lanes_robot(ctx, k, j, t):
    """The block on the robot lanes, ideal: the plant receives the held command (TAU_IN)."""
    HELD, TAU_IN = ctx.HELD, ctx.TAU_IN
    for a in range(HELD.shape[0]):
        TAU_IN[a] = HELD[a]
    return STATUS_OK


def actuate_lanes_refuses(controller, prep) -> str:
    """Why the lane forms cannot run the scenario's actuator ("" if they can)."""
    return "" if prep.actuator.is_ideal else "an actuator block (delay, bandwidth, torque noise) is on"
