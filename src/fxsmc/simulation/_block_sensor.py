"""The sensor block of a control instant (Section 5; noise beyond the paper): encoder noise →
quantisation → velocity (measured with its noise, or by differencing the measured positions,
optionally low-pass filtered), into the rows q, q̇ of the law's input; and its C.

The settings are :class:`~.sensors.Sensor`'s, packed into the run's :class:`~._system.Config`;
the sensor's memory (last reading, filtered velocity) is in ``ws.held``.
"""

from __future__ import annotations

import math

from .._jit import inline_kernel
from .._kinds import STATUS_OK, VELOCITY_TRUE
from ..plugins import IN
from ._block_noise import noise_draw
from ._noise import CHANNEL_DQ, CHANNEL_Q
from ..plants.straight_lanes import TT
from ._lane_math import lane_kernel
from ._lane_tables import LANES
from ._system import HELD

HD = HELD.index


@inline_kernel
def read(cfg, key, k, j, q, dq, ws):
    """Encoder (position noise, then quantisation) and velocity (measured with its noise, or by
    differencing the measured positions), into the rows q, q̇ of the law's input; k is the
    sample, j the control instant, ``key`` the run's noise stream."""
    n = q.shape[0]
    qm, dqm, held = ws.x_law[IN.q], ws.x_law[IN.dq], ws.held
    quantum = cfg.quantum
    sigma_q, sigma_dq = cfg.noise_q, cfg.noise_dq
    for i in range(n):
        qi = q[i] + sigma_q * noise_draw(key, j, CHANNEL_Q, i, n) if sigma_q > 0.0 else q[i]
        qm[i] = quantum * math.floor(qi / quantum + 0.5) if quantum > 0.0 else qi
    if cfg.velocity == VELOCITY_TRUE:
        for i in range(n):
            dqm[i] = dq[i] + sigma_dq * noise_draw(key, j, CHANNEL_DQ, i, n) if sigma_dq > 0.0 else dq[i]
        return
    period = cfg.dt * cfg.ctrl_every
    alpha = cfg.velocity_alpha
    for i in range(n):
        if k == 0:  # no earlier reading: start the difference quotient at the true velocity
            held[HD.dq_filtered, i] = dq[i]
        else:
            raw = (qm[i] - held[HD.q_prev, i]) / period
            held[HD.dq_filtered, i] = alpha * held[HD.dq_filtered, i] + (1.0 - alpha) * raw
        held[HD.q_prev, i] = qm[i]
        dqm[i] = held[HD.dq_filtered, i]


@inline_kernel
def measure(sys_, cfg, k, j, t, q, dq, ws):
    """The block: :func:`read` on the run's noise stream."""
    read(cfg, sys_.noise_key, k, j, q, dq, ws)
    return STATUS_OK


@inline_kernel
def measure_continuous(sys_, cfg, k, j, t, q, dq, ws):
    """The block in continuous time (DOPRI5: no sampled sensor): the law reads the exact state."""
    n = q.shape[0]
    for i in range(n):
        ws.x_law[IN.q, i] = q[i]
        ws.x_law[IN.dq, i] = dq[i]
    return STATUS_OK


def measure_c(c) -> str:
    """C ``measure``: :func:`read` for the scenario's sensor (``c.sensor``, None: the exact state).
    The filter's pole is taken at the control period, the difference quotient over ctrl_every dt,
    as in the simulator."""
    sensor, t = c.sensor, c.t
    difference_period = c.dt * c.ctrl_every
    body = ["static void measure(long k, long j, const double q[N], const double dq[N], double qm[N], double dqm[N],",
            "                    double q_prev[N], double dq_filt[N])", "{", "    int i;"]
    quantum = 0.0 if sensor is None else sensor.quantum
    difference = sensor is not None and sensor.velocity == "difference"
    noise_q = 0.0 if sensor is None else sensor.noise_q
    noise_dq = 0.0 if sensor is None else sensor.noise_dq
    for i in ("(void)k;", "(void)q_prev;", "(void)dq_filt;") if not difference else ():
        body.append("    " + i)
    if not (noise_q or noise_dq):
        body.append("    (void)j;")
    body.append("    for (i = 0; i < N; ++i) {")
    qi = f"(q[i] + {t.lit(noise_q)} * noise(j, {CHANNEL_Q}, i))" if noise_q else "q[i]"
    if quantum > 0.0:
        body.append(f"        qm[i] = {t.lit(quantum)} * floor({qi} / {t.lit(quantum)} + 0.5);  /* encoder grid */")
    else:
        body.append(f"        qm[i] = {qi};")
    if difference:
        alpha = sensor.filter_alpha(c.period)
        body += ["        if (k == 0)  /* no earlier reading: the true velocity */",
                 "            dq_filt[i] = dq[i];",
                 "        else",
                 f"            dq_filt[i] = {t.lit(alpha)} * dq_filt[i] + (1.0 - {t.lit(alpha)}) * ((qm[i] - q_prev[i]) / {t.lit(difference_period)});",
                 "        q_prev[i] = qm[i];",
                 "        dqm[i] = dq_filt[i];"]
    else:
        body.append(f"        dqm[i] = dq[i] + {t.lit(noise_dq)} * noise(j, {CHANNEL_DQ}, i);" if noise_dq else
                    "        dqm[i] = dq[i];")
    body += ["    }", "}"]
    return "/* what the controller sees */\n" + "\n".join(body)


def measure_call_c(c) -> list[str]:
    return ["measure(k, j, q, dq, qm, dqm, q_prev, dq_filt);"]


# the block's lane forms (.blocks.LaneForm): the exact sensor only (the lanes have no noise
# streams, no quantiser and no difference quotient)

@lane_kernel
def measure_lanes_arm(ctx, k, j, t):
    """The block on the two-link lanes: the law reads the state rows themselves (exact sensor)."""
    return STATUS_OK


@lane_kernel
def measure_lanes_robot(ctx, k, j, t):
    """The block on the robot lanes: the state into the rows q, q̇ of the model terms' table (the
    law's input), exactly."""
    X, Zt = ctx.X, ctx.Zt
    L = LANES
    n = X.shape[0] // (2 * L)
    tq, tdq = ctx.tt[TT.q], ctx.tt[TT.dq]
    for i in range(n):
        for l in range(L):
            Zt[(tq + i) * L + l] = X[i * L + l]
            Zt[(tdq + i) * L + l] = X[(n + i) * L + l]
    return STATUS_OK


def measure_lanes_refuses(controller, prep) -> str:
    """Why the lane forms cannot run the scenario's sensor ("" if they can)."""
    cfg = prep.cfg
    exact = cfg.quantum == 0.0 and cfg.velocity == VELOCITY_TRUE and cfg.noise_q == 0.0 and cfg.noise_dq == 0.0
    return "" if exact else "the sensor is not exact"
