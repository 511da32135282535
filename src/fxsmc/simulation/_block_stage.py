"""The stage right-hand side: what an integrator stage evaluates, with the actuator input held.
Its blocks, in the order of :data:`.blocks.STAGE`: the torque loop (beyond the paper, a first-order
lag dτ_a/dt = 2πf (τ_in − τ_a) whose output is a row of the state), the disturbance τ_d(t)
(Section 4.2, evaluated at the stage's time) and the true plant (eq. 9: q̈ = M⁻¹(τ + τ_d − C q̇ − G));
and its C.

Signature: ``slopes(sys_, t, xs, tau_in, lag, k_out, ws) -> bool`` (False: M(q) not positive
definite), the right-hand side the generated steps (:mod:`._stages`) call per stage.
"""

from __future__ import annotations

import functools

from .._jit import bound_kernel, inline_kernel, inlined
from .._kinds import SIGNAL_ZERO
from ..plants._dispatch import FORWARD_FORMS, plant_forward
from ..signals import signal_eval
from ._block_reference import signal_c
from ._system import STATE

ST = STATE.index


@inline_kernel
def accel(sys_, t, q, dq, tau, ddq, ws):
    """q̈ = M(q)^-1 (τ + τ_d(t) - C q̇ - G) of the true plant; False if M is not positive definite."""
    v = ws.v
    f = v[2]
    n = q.shape[0]
    if sys_.disturbance.kind != SIGNAL_ZERO:
        signal_eval(sys_.disturbance.kind, sys_.disturbance.par, t, v[3], v[4], v[5])
        for i in range(n):
            f[i] = tau[i] + v[3, i]
    else:
        for i in range(n):
            f[i] = tau[i]
    return plant_forward(sys_.plant, q, dq, f, ddq, ws.M, v[0], v[1], ws.L, ws.plant_work)


@inline_kernel
def slopes_ideal(sys_, t, xs, tau_in, lag, k_out, ws):
    """Slopes q̇, q̈ of the state xs (rows q, q̇) under the held actuator input (no torque loop).
    False if M(q) is singular."""
    n = xs.shape[1]
    for i in range(n):
        k_out[ST.q, i] = xs[ST.dq, i]
    return accel(sys_, t, xs[ST.q], xs[ST.dq], tau_in, k_out[ST.dq], ws)


@inline_kernel
def slopes_torque_loop(sys_, t, xs, tau_in, lag, k_out, ws):
    """Slopes q̇, q̈, 2πf (τ_in − τ_a) of the state xs (rows q, q̇, τ_a) with a torque loop, its
    input held like the command. False if M(q) is singular."""
    n = xs.shape[1]
    for i in range(n):
        k_out[ST.q, i] = xs[ST.dq, i]
        k_out[ST.tau_a, i] = lag * (tau_in[i] - xs[ST.tau_a, i])
    return accel(sys_, t, xs[ST.q], xs[ST.dq], xs[ST.tau_a], k_out[ST.dq], ws)


@inline_kernel
def stage_slopes(sys_, t, xs, tau_in, lag, k_out, ws):
    """Slopes of the state xs (rows q, q̇[, τ_a]): :func:`slopes_torque_loop` when xs has the
    torque loop's row, else :func:`slopes_ideal`."""
    if xs.shape[0] > ST.tau_a:
        return slopes_torque_loop(sys_, t, xs, tau_in, lag, k_out, ws)
    return slopes_ideal(sys_, t, xs, tau_in, lag, k_out, ws)


@functools.lru_cache(maxsize=None)
def slopes_of_form(forward: str) -> tuple:
    """(:func:`slopes_ideal`, :func:`slopes_torque_loop`) over the plant's forward dynamics of one
    form (``plants._dispatch.FORWARD_FORMS``, ``forward_form``) only, for a loop compiled per
    form: the same statements as the branch of ``plant_forward`` the plant takes."""
    accel_form = bound_kernel(accel.py_func, f"accel_{forward}", f"{accel.py_func.__doc__} ({forward})",
                              compile_with=inlined, plant_forward=FORWARD_FORMS[forward])
    return tuple(bound_kernel(fn.py_func, f"{fn.py_func.__name__}_{forward}", f"{fn.py_func.__doc__} ({forward})",
                              compile_with=inlined, accel=accel_form) for fn in (slopes_ideal, slopes_torque_loop))


def disturbance_c(c) -> str:
    """C ``disturbance(t, f)`` (none when the scenario has none)."""
    return "/* the disturbance tau_d(t) */\n" + (signal_c("disturbance", c.disturbance, c.t, False) if c.has_disturbance
                                                 else "/* none */")


def plant_accel_c(c) -> str:
    """C ``accel``: :func:`accel` over the exported true plant (``plant_forward``)."""
    body = ("    double f[N];\n    int i;\n    disturbance(t, f);\n    for (i = 0; i < N; ++i)\n        f[i] += tau[i];\n"
            "    return plant_forward(q, dq, f, ddq);" if c.has_disturbance else
            "    (void)t;\n    return plant_forward(q, dq, tau, ddq);")
    return ("/* ddq of the true plant under tau + tau_d(t); 0 if M(q) is singular */\n"
            "static int accel(double t, const double q[N], const double dq[N], const double tau[N], double ddq[N])\n"
            "{\n" + body + "\n}")


def slopes_c(c) -> str:
    """C ``slopes``: :func:`slopes_torque_loop` when the scenario has a torque loop (c.lag = 2πf > 0),
    else :func:`slopes_ideal`."""
    if c.lag:
        return ("static int slopes(double t, const double q[N], const double dq[N], const double ta[N], "
                "const double tau_in[N],\n                  double kq[N], double kv[N], double kt[N])\n{\n    int i;\n"
                "    for (i = 0; i < N; ++i) {\n        kq[i] = dq[i];\n"
                f"        kt[i] = {c.t.lit(c.lag)} * (tau_in[i] - ta[i]);  /* dta/dt = 2 pi f (tau_in - ta) */\n    }}\n"
                "    return accel(t, q, dq, ta, kv);\n}\n")
    return ("static int slopes(double t, const double q[N], const double dq[N], const double tau_in[N], double kq[N],\n"
            "                  double kv[N])\n{\n    int i;\n    for (i = 0; i < N; ++i)\n        kq[i] = dq[i];\n"
            "    return accel(t, q, dq, tau_in, kv);\n}\n")
