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
from ..simulation import tableaus
from ..simulation._noise import CHANNEL_DQ, CHANNEL_Q, CHANNEL_TAU, CHANNELS, stream_key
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
    return constants(plant, "plant", t, real="double") + "\n" + forward_function(t, "plant"), "The true two-link arm of eq. (68)"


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
        alpha = sensor.filter_alpha(period)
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
    return "\n".join(body)


def _noise(key: int) -> str:
    """The simulator's counter-based Gaussian draws (fxsmc.simulation._noise), in C."""
    return f"""static uint64_t mix(uint64_t z)
{{
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}}

/* the standard normal draw of joint i on a channel at control instant j (Box-Muller) */
static double noise(long j, int channel, int i)
{{
    const uint64_t golden = UINT64_C(0x9E3779B97F4A7C15), key = UINT64_C({key});
    const uint64_t base = key + golden * (2u * (uint64_t)(((long long)j * {CHANNELS} + channel) * N + i));
    const double u1 = (double)((mix(base + golden) >> 11) + 1u) * 0x1p-53;
    const double u2 = (double)(mix(base + 2u * golden) >> 11) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}}"""


def _step(integrator: str, lag: float, t: Target) -> str:
    """One step of the plant (and of the torque loop's state ta when ``lag`` = 2πf > 0) with the
    actuator input held, generated from the simulator's tableau (fxsmc.simulation.tableaus)."""
    ta_arg = ", double ta[N]" if lag else ""
    head = [f"static int step(double t, double q[N], double dq[N]{ta_arg}, const double tau_in[N])", "{"]
    slopes = ("static int slopes(double t, const double q[N], const double dq[N], const double ta[N], "
              "const double tau_in[N],\n                  double kq[N], double kv[N], double kt[N])\n{\n    int i;\n"
              "    for (i = 0; i < N; ++i) {\n        kq[i] = dq[i];\n"
              f"        kt[i] = {t.lit(lag)} * (tau_in[i] - ta[i]);  /* dta/dt = 2 pi f (tau_in - ta) */\n    }}\n"
              "    return accel(t, q, dq, ta, kv);\n}\n" if lag else
              "static int slopes(double t, const double q[N], const double dq[N], const double tau_in[N], double kq[N],\n"
              "                  double kv[N])\n{\n    int i;\n    for (i = 0; i < N; ++i)\n        kq[i] = dq[i];\n"
              "    return accel(t, q, dq, tau_in, kv);\n}\n")
    rows = (("q", "kq", "qs"), ("dq", "kv", "vs")) + ((("ta", "kt", "ts"),) if lag else ())

    def call(time, states, s):
        args = ", ".join(states) + ", tau_in, " + ", ".join(f"{k}[{s}]" for _, k, _ in rows)
        return f"    if (!slopes({time}, {args}))\n        return 0;"

    if integrator == "euler":
        body = [f"    double {', '.join(f'{k}[1][N]' for _, k, _ in rows)};", "    int i;",
                call("t", [x for x, _, _ in rows], 0), "    for (i = 0; i < N; ++i) {",
                "        dq[i] += DT * kv[0][i];  /* semi-implicit: velocity first */", "        q[i] += DT * dq[i];"]
        body += ["        ta[i] += DT * kt[0][i];"] if lag else []
        body += ["    }", "    return 1;", "}"]
        what = "one semi-implicit Euler step"
    else:
        C, A, B, den, S = tableaus.RK4_C, tableaus.RK4_A, tableaus.RK4_B, tableaus.RK4_B_DENOMINATOR, tableaus.RK4_STAGES
        body = [f"    double {', '.join(f'{k}[{S}][N]' for _, k, _ in rows)}, {', '.join(f'{s}[N]' for _, _, s in rows)};",
                "    int i;", call("t", [x for x, _, _ in rows], 0)]
        for s in range(1, S):
            body.append("    for (i = 0; i < N; ++i) {")
            for x, k, st in rows:
                terms = "".join(f" + {t.lit(A[s, m])} * DT * {k}[{m}][i]" for m in range(s) if A[s, m] != 0.0)
                body.append(f"        {st}[i] = {x}[i]{terms};")
            body.append("    }")
            body.append(call(f"t + {t.lit(C[s])} * DT", [st for _, _, st in rows], s))
        body.append("    for (i = 0; i < N; ++i) {")
        for x, k, _ in rows:
            terms = " + ".join(f"{t.lit(B[m])} * {k}[{m}][i]" for m in range(S))
            body.append(f"        {x}[i] += DT / {t.lit(den)} * ({terms});")
        body += ["    }", "    return 1;", "}"]
        what = "one RK4 step (the tableau of fxsmc.simulation.tableaus)"
    lag_note = " and the torque loop's state ta" if lag else ""
    return (f"\n{slopes}\n/* {what} of dt for the plant{lag_note}, the actuator input held; 0 if M(q) became "
            "singular */\n" + "\n".join(head + body) + "\n")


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
    actuator, sensor = getattr(scenario, "actuator", None), scenario.sensor
    delay = 0 if actuator is None else actuator.delay
    lag = 0.0 if actuator is None else actuator.lag_rate
    torque_noise = 0.0 if actuator is None else actuator.torque_noise
    noisy = bool(torque_noise or (sensor is not None and (sensor.noise_q or sensor.noise_dq)))
    step = _step(integrator, lag, t)
    hardware = _hardware_note(delay, actuator, torque_noise, sensor)
    has_dist = not isinstance(scenario.disturbance, ZeroSignal)
    accel_f = ("    double f[N];\n    int i;\n    disturbance(t, f);\n    for (i = 0; i < N; ++i)\n        f[i] += tau[i];\n"
               "    return plant_forward(q, dq, f, ddq);" if has_dist else "    (void)t;\n    return plant_forward(q, dq, tau, ddq);")
    plant_c, plant_what = _plant(scenario.plant, t, robot_code)
    return f"""/* example_loop.c: {description}, closed on the scenario's true plant.
   Generated by `fxsmc export-c`. Build and run:
       cc -std=c99 -O2 example_loop.c {P}_law.c -lm -o example_loop && ./example_loop
   {plant_what} is integrated by {note} at dt = {dt:g} s in double; the law
   runs every {ctrl_every} step(s) (control period {period:g} s) and its torque is held in between.{hardware}
   Prints the settling time of each joint (the first sample time after which |e_i| < {threshold:g}
   for good) and the final state. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "{P}_law.h"

#define N {M}_N
#define N_SAMPLES {n_samples}L
#define CTRL_EVERY {ctrl_every}
#define DELAY {delay}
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

{_noise(int(stream_key(sensor.seed if sensor is not None else 0, 0))) if noisy else "/* no noise */"}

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
    double line[DELAY + 1][N] = {{{{0}}}}, tau_in[N] = {{0}}{", ta[N] = {0}" if lag else ""};  /* delay line; actuator input{"; torque loop" if lag else ""} */
    {M}_REAL rq[N], rdq[N], rqd[N], rdqd[N], rddqd[N], rtau[N];
    int settled[N] = {{0}}, to_control = 0, i;
    long k, j = 0;
    const char *failure = 0;
    for (k = 0; k < N_SAMPLES; ++k) {{
        const double t = (double)k * DT;
        if (to_control == 0) {{
            int code;
            to_control = CTRL_EVERY;
            measure(k, j, q, dq, qm, dqm, q_prev, dq_filt);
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
            /* the actuator: the command of instant j - DELAY (0 before it arrives){" plus the torque noise" if torque_noise else ""} */
            for (i = 0; i < N; ++i) {{
                line[j % (DELAY + 1)][i] = tau[i];
                tau_in[i] = j >= DELAY ? line[(j - DELAY) % (DELAY + 1)][i] : 0.0;{f"{chr(10)}                tau_in[i] += {t.lit(torque_noise)} * noise(j, {CHANNEL_TAU}, i);" if torque_noise else ""}
            }}
            j += 1;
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
        if (!step(t, q, dq, {"ta, " if lag else ""}tau_in)) {{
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



def _hardware_note(delay: int, actuator, torque_noise: float, sensor) -> str:
    parts = []
    if delay:
        parts.append(f"delayed by {delay} control period(s)")
    if actuator is not None and actuator.bandwidth_hz is not None:
        parts.append(f"through a {actuator.bandwidth_hz:g} Hz first-order torque loop")
    if torque_noise:
        parts.append(f"with {torque_noise:g} N m torque noise")
    if sensor is not None and (sensor.noise_q or sensor.noise_dq):
        parts.append(f"read with sensor noise (seed {sensor.seed})")
    return ("\n   The torque reaches the joints " + ", ".join(parts) + ".") if parts else ""
