"""The reference block of a control instant: q_d(t), q̇_d(t), q̈_d(t) (eq. 69 or any signal) into
the law's input rows, checked finite; and the C of a signal (the reference and the disturbance of
the exported example loop), generated from the signal's terms."""

from __future__ import annotations

import math

from .._jit import inline_kernel
from .._kinds import STATUS_OK, STATUS_REFERENCE_NONFINITE
from ..plugins import IN
from ..signals import QuinticSignal, SeriesSignal, ZeroSignal, signal_eval
from ._lane_math import lane_kernel


@inline_kernel
def reference(sys_, cfg, k, j, t, q, dq, ws):
    """The block: the reference at t into the rows q_d, q̇_d, q̈_d of ws.x_law."""
    x = ws.x_law
    n = x.shape[1]
    ref = sys_.reference
    signal_eval(ref.kind, ref.par, t, x[IN.q_d], x[IN.dq_d], x[IN.ddq_d])
    for i in range(n):
        if not (math.isfinite(x[IN.q_d, i]) and math.isfinite(x[IN.dq_d, i]) and math.isfinite(x[IN.ddq_d, i])):
            return STATUS_REFERENCE_NONFINITE
    return STATUS_OK


def quintic_c(name: str, signal: QuinticSignal, t) -> str:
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


def signal_c(name: str, signal, t, derivatives: bool) -> str:
    """C for a series signal (eq. 69, Section 5, Section 4.2, set points): y = c + Σ a e^(λt)
    + Σ b sin(ωt + φ), with exact derivatives; terms in the simulator's order of summation."""
    if isinstance(signal, QuinticSignal) and derivatives:
        return quintic_c(name, signal, t)
    from ..export._target import ExportError  # here: fxsmc.export imports the simulator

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


def reference_c(c) -> str:
    return "/* the reference q_d(t) with its derivatives */\n" + signal_c("reference", c.reference, c.t, True)


def reference_call_c(c) -> list[str]:
    return ["reference(t, qd, dqd, ddqd);"]


@lane_kernel
def reference_lanes(ctx, k, j, t):
    """The block's lane form (either lane engine): the reference at t into ctx.ref (rows q_d, q̇_d,
    q̈_d), once for the 8 lanes, checked finite (a status that stops every lane)."""
    ref = ctx.ref
    signal_eval(ctx.ref_kind, ctx.ref_par, t, ref[0], ref[1], ref[2])
    for i in range(ref.shape[1]):
        if not (math.isfinite(ref[0, i]) and math.isfinite(ref[1, i]) and math.isfinite(ref[2, i])):
            return STATUS_REFERENCE_NONFINITE
    return STATUS_OK
