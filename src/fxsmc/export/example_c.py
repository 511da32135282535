"""``example_loop.c``: the exported law closing the loop on the scenario's true plant, in C.

The same loop as the fixed-step simulator (:mod:`fxsmc.simulation._loop`), transcribed: sample
k at t_k = k dt, at every control instant the sensor reads the state, the reference is
evaluated and the law (``P_control``, saturation included) computes τ, held until the next
instant; the true plant (the two-link arm of eq. 68 in closed form, or a robot from URDF: M
by CRBA, C q̇ + G and friction by RNEA, q̈ by Cholesky) is integrated by RK4 (or semi-implicit
Euler) at the scenario's dt with the disturbance at every stage; the settling time of each joint is that of
:mod:`fxsmc.metrics`: the first sample time after which |e_i| < threshold for good, with e the
error against the reference of the last control instant. The plant runs in double with either
precision of the law: it stands for the physical arm, not for the controller's arithmetic.
"""

from __future__ import annotations

import math

from ..signals import QuinticSignal, SeriesSignal, ZeroSignal
from ._target import ExportError, Target
from .model_c import constants, forward_function
from .robot_c import has_friction, is_robot, plant_model


def _plant(plant, t: Target, robot_code: str) -> tuple[str, str]:
    """The true plant's C (``plant_forward``) and its description."""
    if is_robot(plant):
        extras = [f"payload {plant.payload_mass:g} kg" if plant.payload_mass > 0 else "",
                  f"mass scale {plant.mass_scale:g}" if plant.mass_scale != 1.0 else "",
                  "joint friction" if has_friction(plant) else ""]
        extras = ", ".join(e for e in extras if e)
        what = (f"The true {plant.name} (URDF{', ' + extras if extras else ''}; M by CRBA, C dq + G by RNEA,\n"
                "   ddq by a Cholesky solve)")
        return plant_model(plant, t, robot_code), what
    return constants(plant, "plant", t, real="double") + "\n" + forward_function("plant"), "The true two-link arm of eq. (68)"


def _quintic(name: str, signal: QuinticSignal, t: Target) -> str:
    """C for the quintic rest-to-rest reference: y = start + (goal - start) sigma(tau),
    sigma = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - t0)/T clipped to [0, 1], as the simulator."""
    return f"""static void {name}(double t, double y[N], double dy[N], double ddy[N])
{{
    static const double start[N] = {t.array(signal.start)}, goal[N] = {t.array(signal.goal)};
    const double T = {t.lit(signal.duration)}, x = (t - {t.lit(signal.t0)}) / T;
    const double tau = x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
    const int inside = 0.0 < x && x < 1.0;
    const double sigma = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
    const double dsigma = inside ? 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / T : 0.0;
    const double ddsigma = inside ? 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T) : 0.0;
    int i;
    for (i = 0; i < N; ++i) {{
        const double delta = goal[i] - start[i];
        y[i] = start[i] + delta * sigma;
        dy[i] = delta * dsigma;
        ddy[i] = delta * ddsigma;
    }}
}}"""


def _series(name: str, signal, t: Target, derivatives: bool) -> str:
    """C for a series signal (eq. 69, Section 5, Section 4.2, set points): y = c + Σ a e^(λt)
    + Σ b sin(ωt + φ), with exact derivatives; terms in the simulator's order of summation."""
    if isinstance(signal, QuinticSignal) and derivatives:
        return _quintic(name, signal, t)
    if isinstance(signal, ZeroSignal):
        terms, offset = (), (0.0,) * signal.n
    elif isinstance(signal, SeriesSignal):
        terms, offset = signal.terms, signal.offset
    else:
        raise ExportError(f"the {name} is a {type(signal).__name__}; export-c writes series signals only "
                          "and the quintic (the scenario file's 'paper', 'experiment', 'constant', 'sine', 'quintic' and 'none')")
    ordered = sorted(terms, key=lambda term: (0 if term.shape == "exp" else 1, term.rate))
    args = "double t, double y[N], double dy[N], double ddy[N]" if derivatives else "double t, double y[N]"
    lines = [f"static void {name}({args})", "{"]
    if not ordered:
        lines.append("    (void)t;")
    for i, c in enumerate(offset):
        lines.append(f"    y[{i}] = {t.lit(c)};")
        if derivatives:
            lines.append(f"    dy[{i}] = 0.0;\n    ddy[{i}] = 0.0;")
    for term in ordered:
        i, a, w = term.channel, t.lit(term.amplitude), t.lit(term.rate)
        if term.shape == "exp":
            lines.append(f"    {{ const double v = {a} * exp({w} * t);")
            lines.append(f"      y[{i}] += v;" + (f" dy[{i}] += {w} * v; ddy[{i}] += {w} * {w} * v;" if derivatives else "") + " }")
        else:
            lines.append(f"    {{ const double arg = {w} * t + {t.lit(term.phase)}, sn = sin(arg);")
            lines.append(f"      y[{i}] += {a} * sn;" + (f" dy[{i}] += {a} * {w} * cos(arg); ddy[{i}] -= {a} * {w} * {w} * sn;"
                                                         if derivatives else "") + " }")
    lines.append("}")
    return "\n".join(lines)


def _measure(sensor, period: float, ctrl_every: int, dt: float, t: Target) -> str:
    """Encoder quantisation and velocity by (filtered) differencing, or the exact state. The
    filter's pole is taken at the control period, the difference quotient over ctrl_every dt,
    as in the simulator."""
    difference_period = dt * ctrl_every
    body = ["static void measure(long k, const double q[N], const double dq[N], double qm[N], double dqm[N],",
            "                    double q_prev[N], double dq_filt[N])", "{", "    int i;"]
    quantum = 0.0 if sensor is None else sensor.quantum
    difference = sensor is not None and sensor.velocity == "difference"
    for i in ("(void)k;", "(void)q_prev;", "(void)dq_filt;") if not difference else ():
        body.append("    " + i)
    body.append("    for (i = 0; i < N; ++i) {")
    if quantum > 0.0:
        body.append(f"        qm[i] = {t.lit(quantum)} * floor(q[i] / {t.lit(quantum)} + 0.5);  /* encoder grid */")
    else:
        body.append("        qm[i] = q[i];")
    if difference:
        alpha = sensor.filter_alpha(period)
        body += ["        if (k == 0)  /* no earlier reading: the true velocity */",
                 "            dq_filt[i] = dq[i];",
                 "        else",
                 f"            dq_filt[i] = {t.lit(alpha)} * dq_filt[i] + (1.0 - {t.lit(alpha)}) * ((qm[i] - q_prev[i]) / {t.lit(difference_period)});",
                 "        q_prev[i] = qm[i];",
                 "        dqm[i] = dq_filt[i];"]
    else:
        body.append("        dqm[i] = dq[i];")
    body += ["    }", "}"]
    return "\n".join(body)


def example_loop(t_law: Target, scenario, description: str, robot_code: str = "straight") -> str:
    """The complete program, for a built :class:`~fxsmc.scenario.Scenario`."""
    t = Target("double", t_law.prefix)
    P, M = t_law.prefix, t_law.macro
    sim = scenario.simulation
    dt = float(sim.get("dt", 1e-5))
    t_final = float(sim.get("t_final", 5.0))
    integrator = sim.get("integrator", "rk4")
    period = dt if sim.get("control_period") is None else float(sim["control_period"])
    ctrl_every = int(round(period / dt))
    if ctrl_every < 1 or abs(ctrl_every * dt - period) > 1e-9 * max(period, dt):
        raise ExportError(f"[simulation] control_period must be a positive multiple of dt = {dt:g} s, got {period:g} s")
    n_samples = int(math.floor(t_final / dt + 1e-9)) + 1
    threshold = float(sim.get("settling_threshold", 1e-4))
    limit = float(sim.get("divergence_limit", 1e6))
    n = scenario.plant.n
    q0 = [float(v) for v in sim["q0"]]
    dq0 = [float(v) for v in sim.get("dq0", [0.0] * n)]
    if len(q0) != n or len(dq0) != n:
        raise ExportError(f"[simulation] q0 and dq0 must have {n} entries, one per joint")
    note = ("semi-implicit Euler" if integrator == "euler" else
            "RK4" + (" (the scenario's adaptive dopri5 is replaced by RK4 at dt)" if integrator == "dopri5" else ""))
    step = (_EULER if integrator == "euler" else _RK4)
    has_dist = not isinstance(scenario.disturbance, ZeroSignal)
    accel_f = ("    double f[N];\n    int i;\n    disturbance(t, f);\n    for (i = 0; i < N; ++i)\n        f[i] += tau[i];\n"
               "    return plant_forward(q, dq, f, ddq);" if has_dist else "    (void)t;\n    return plant_forward(q, dq, tau, ddq);")
    plant_c, plant_what = _plant(scenario.plant, t, robot_code)
    return f"""/* example_loop.c: {description}, closed on the scenario's true plant.
   Generated by `fxsmc export-c`. Build and run:
       cc -std=c99 -O2 example_loop.c {P}_law.c -lm -o example_loop && ./example_loop
   {plant_what} is integrated by {note} at dt = {dt:g} s in double; the law
   runs every {ctrl_every} step(s) (control period {period:g} s) and its torque is held in between.
   Prints the settling time of each joint (the first sample time after which |e_i| < {threshold:g}
   for good) and the final state. */
#include <math.h>
#include <stdio.h>

#include "{P}_law.h"

#define N {M}_N
#define N_SAMPLES {n_samples}L
#define CTRL_EVERY {ctrl_every}
static const double DT = {t.lit(dt)};
static const double THRESHOLD = {t.lit(threshold)};
static const double LIMIT = {t.lit(limit)};

#define R(x) x

/* the true plant */
{plant_c}
/* the reference q_d(t) with its derivatives */
{_series("reference", scenario.reference, t, True)}

/* the disturbance tau_d(t) */
{_series("disturbance", scenario.disturbance, t, False) if has_dist else "/* none */"}

/* what the controller sees */
{_measure(scenario.sensor, period, ctrl_every, dt, t)}

/* ddq of the true plant under tau + tau_d(t); 0 if M(q) is singular */
static int accel(double t, const double q[N], const double dq[N], const double tau[N], double ddq[N])
{{
{accel_f}
}}
{step}
int main(void)
{{
    double q[N] = {t.array(q0)}, dq[N] = {t.array(dq0)};
    double qd[N] = {{0}}, dqd[N] = {{0}}, ddqd[N] = {{0}}, tau[N] = {{0}};
    double qm[N], dqm[N], q_prev[N] = {{0}}, dq_filt[N] = {{0}}, settle[N] = {{0}};
    {M}_REAL rq[N], rdq[N], rqd[N], rdqd[N], rddqd[N], rtau[N];
    int settled[N] = {{0}}, to_control = 0, i;
    long k;
    const char *failure = 0;
    for (k = 0; k < N_SAMPLES; ++k) {{
        const double t = (double)k * DT;
        if (to_control == 0) {{
            int code;
            to_control = CTRL_EVERY;
            measure(k, q, dq, qm, dqm, q_prev, dq_filt);
            reference(t, qd, dqd, ddqd);
            for (i = 0; i < N; ++i) {{
                rq[i] = ({M}_REAL)qm[i];
                rdq[i] = ({M}_REAL)dqm[i];
                rqd[i] = ({M}_REAL)qd[i];
                rdqd[i] = ({M}_REAL)dqd[i];
                rddqd[i] = ({M}_REAL)ddqd[i];
            }}
            code = {P}_control(({M}_REAL)t, rq, rdq, rqd, rdqd, rddqd, rtau);
            for (i = 0; i < N; ++i)
                tau[i] = rtau[i];
            if (code != {M}_OK) {{
                failure = "the law rejected its input";
                break;
            }}
        }}
        for (i = 0; i < N; ++i) {{
            const double e = q[i] - qd[i];
            if (fabs(e) >= THRESHOLD)
                settled[i] = 0;
            else if (!settled[i]) {{
                settled[i] = 1;
                settle[i] = t;
            }}
        }}
        to_control -= 1;
        if (k == N_SAMPLES - 1)
            break;
        if (!step(t, q, dq, tau)) {{
            failure = "the mass matrix lost positive definiteness";
            break;
        }}
        for (i = 0; i < N; ++i)
            if (!isfinite(q[i]) || !isfinite(dq[i]) || fabs(q[i]) > LIMIT || fabs(dq[i]) > LIMIT)
                failure = "the state diverged";
        if (failure)
            break;
    }}
    if (failure) {{
        printf("stopped at t = %.9g s: %s\\n", (double)k * DT, failure);
        return 1;
    }}
    for (i = 0; i < N; ++i) {{
        if (settled[i])
            printf("settling time, joint %d: %.9f s\\n", i + 1, settle[i]);
        else
            printf("settling time, joint %d: never\\n", i + 1);
    }}
    printf("final q:");
    for (i = 0; i < N; ++i)
        printf(" %.17g", q[i]);
    printf("\\nfinal dq:");
    for (i = 0; i < N; ++i)
        printf(" %.17g", dq[i]);
    printf("\\n");
    return 0;
}}
"""


_RK4 = """
/* one RK4 step of dt with tau held; 0 if M(q) became singular */
static int step(double t, double q[N], double dq[N], const double tau[N])
{
    double kq[3][N], kv[4][N], qs[N], vs[N];
    int i;
    if (!accel(t, q, dq, tau, kv[0]))
        return 0;
    for (i = 0; i < N; ++i) {
        kq[0][i] = dq[i];
        qs[i] = q[i] + 0.5 * DT * kq[0][i];
        vs[i] = dq[i] + 0.5 * DT * kv[0][i];
    }
    if (!accel(t + 0.5 * DT, qs, vs, tau, kv[1]))
        return 0;
    for (i = 0; i < N; ++i) {
        kq[1][i] = vs[i];
        qs[i] = q[i] + 0.5 * DT * kq[1][i];
        vs[i] = dq[i] + 0.5 * DT * kv[1][i];
    }
    if (!accel(t + 0.5 * DT, qs, vs, tau, kv[2]))
        return 0;
    for (i = 0; i < N; ++i) {
        kq[2][i] = vs[i];
        qs[i] = q[i] + DT * kq[2][i];
        vs[i] = dq[i] + DT * kv[2][i];
    }
    if (!accel(t + DT, qs, vs, tau, kv[3]))
        return 0;
    for (i = 0; i < N; ++i) {
        q[i] += DT / 6.0 * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + vs[i]);
        dq[i] += DT / 6.0 * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
    }
    return 1;
}
"""

_EULER = """
/* one semi-implicit Euler step of dt with tau held: velocity first, then position */
static int step(double t, double q[N], double dq[N], const double tau[N])
{
    double ddq[N];
    int i;
    if (!accel(t, q, dq, tau, ddq))
        return 0;
    for (i = 0; i < N; ++i) {
        dq[i] += DT * ddq[i];
        q[i] += DT * dq[i];
    }
    return 1;
}
"""
