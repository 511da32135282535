"""``example_loop.c``: the exported law closing the loop on the scenario's true plant, in C.

The same loop as the fixed-step simulator (:mod:`fxsmc.simulation._loop`), emitted from the same
declaration (:mod:`fxsmc.simulation.blocks`: each block's C next to its kernel, in the declared
order): sample k at t_k = k dt, at every control instant the sensor reads the state, the
reference is evaluated and the law (``P_control``, saturation included) computes τ, the actuator
delays it and adds its noise, held until the next instant; the true plant (the two-link arm of eq. 68 in closed form, or a robot from URDF: M
by CRBA, C q̇ + G and friction by RNEA, q̈ by Cholesky) is integrated by RK4 (or semi-implicit
Euler) at the scenario's dt with the disturbance at every stage; the settling time of each joint is that of
:mod:`fxsmc.metrics`: the first sample time after which |e_i| < threshold for good, with e the
error against the reference of the last control instant. The plant runs in double with either
precision of the law: it stands for the physical arm, not for the controller's arithmetic.
"""

from __future__ import annotations

import math

from ..signals import ZeroSignal
from ..simulation import blocks, tableaus
from ..simulation._block_noise import noise_c
from ..simulation._noise import stream_key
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


def _step(integrator: str, lag: float, t: Target) -> str:
    """One step of the plant (and of the torque loop's state ta when ``lag`` = 2πf > 0) with the
    actuator input held, generated from the simulator's tableau (fxsmc.simulation.tableaus); it
    calls the stage block's ``slopes`` (fxsmc.simulation._block_stage.slopes_c)."""
    ta_arg = ", double ta[N]" if lag else ""
    head = [f"static int step(double t, double q[N], double dq[N]{ta_arg}, const double tau_in[N])", "{"]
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
    return (f"\n/* {what} of dt for the plant{lag_note}, the actuator input held; 0 if M(q) became "
            "singular */\n" + "\n".join(head + body) + "\n")


def example_loop(t_law: Target, scenario, description: str, robot_code: str = "straight") -> str:
    """The complete program, for a built :class:`~fxsmc.scenario.Scenario`."""
    t = Target("double", t_law.prefix)
    P, M = t_law.prefix, t_law.macro
    sim = scenario.simulation  # the validated run arguments, every default filled in (scenario._run_settings)
    dt = float(sim["dt"])
    t_final = float(sim["t_final"])
    integrator = sim["integrator"]
    period = dt if sim["control_period"] is None else float(sim["control_period"])
    ctrl_every = int(round(period / dt))
    if ctrl_every < 1 or abs(ctrl_every * dt - period) > 1e-9 * max(period, dt):
        raise ExportError(f"[simulation] control_period must be a positive multiple of dt = {dt:g} s, got {period:g} s")
    n_samples = int(math.floor(t_final / dt + 1e-9)) + 1
    threshold = float(sim["settling_threshold"])
    limit = float(sim["divergence_limit"])
    n = scenario.plant.n
    q0 = [float(v) for v in sim["q0"]]
    dq0 = [float(v) for v in sim["dq0"]]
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
    c = blocks.CContext(t=t, prefix=P, macro=M, sensor=sensor, reference=scenario.reference,
                        disturbance=scenario.disturbance, has_disturbance=not isinstance(scenario.disturbance, ZeroSignal),
                        dt=dt, period=period, ctrl_every=ctrl_every, delay=delay, torque_noise=torque_noise, lag=lag)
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
{noise_c(int(stream_key(sensor.seed if sensor is not None else 0, 0))) if noisy else "/* no noise */"}

/* the blocks of the loop (fxsmc.simulation.blocks): the control instant's, then the stage's */
{blocks.c_definitions(c)}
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
            /* one control instant: {" -> ".join(blocks.CONTROL_INSTANT)} */
{blocks.c_instant(c)}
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
