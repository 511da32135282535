"""One step of an explicit Runge-Kutta method, generated from its tableau (:mod:`.tableaus`).

A loop over the stages of a tableau held in arrays does not compile to the hand-written step:
each stage's body inlines the plant's dynamics, so the compiler keeps the stage loop rolled and
reads every coefficient, tests it against zero and runs the inner loop over the earlier stages
at run time. Measured on ``benchmarks/bench_simulator.py`` (RK4, two-link arm), that loop took
the run from 0.156 s to 0.178 s. The step is therefore written out per tableau, as source text
generated from the tableau's numbers at import, with the coefficients as literals, the zero ones
left out and the rows of the state a constant; the tableau stays the only statement of the
method (the order-condition test checks it, the C example loop is generated from it too).

The generated step computes exactly what the stage loop did, in the same order of operations
(stage state x + (a_sl·dt)·k_l summed over l in order, update x += (dt / B_DENOMINATOR)·Σ B_l k_l),
so the results are bitwise those of the loop over the tableau.

Signature of a generated step: ``step(sys_, t, dt, x, tau_in, lag, ws) -> bool`` (False: M(q)
singular at some stage), with ``slopes(sys_, t, xs, tau_in, lag, k_out, ws) -> bool`` the
right-hand side it calls per stage; the stage slopes go to ``ws.K``, stage states to ``ws.stage``.
"""

from __future__ import annotations

import numpy as np

from .._jit import generated_kernel


def _literal(c: float) -> str:
    return repr(float(c))  # repr round-trips a float64 exactly


def step_source(name: str, C: np.ndarray, A: np.ndarray, B: np.ndarray, B_denominator: float, rows: int) -> str:
    """Python source of the step of the tableau (C, A, B / B_denominator) over ``rows`` state rows."""
    stages = len(C)
    lines = [
        f"def {name}(sys_, t, dt, x, tau_in, lag, ws):",
        "    n = x.shape[1]",
        "    K, xs = ws.K, ws.stage",
        "    if not slopes(sys_, t, x, tau_in, lag, K[0], ws):",
        "        return False",
    ]
    for s in range(1, stages):
        lines.append("    for i in range(n):")
        for a in range(rows):
            terms = "".join(f" + ({_literal(A[s, m])} * dt) * K[{m}, {a}, i]" for m in range(s) if A[s, m] != 0.0)
            lines.append(f"        xs[{a}, i] = x[{a}, i]{terms}")
        lines += [
            f"    if not slopes(sys_, t + {_literal(C[s])} * dt, xs, tau_in, lag, K[{s}], ws):",
            "        return False",
        ]
    lines += [f"    h = dt / {_literal(B_denominator)}", "    for i in range(n):"]
    for a in range(rows):
        weighted = " + ".join(f"{_literal(B[m])} * K[{m}, {a}, i]" for m in range(stages))
        lines.append(f"        x[{a}, i] += h * ({weighted})")
    lines.append("    return True")
    return "\n".join(lines) + "\n"


def explicit_step(name: str, C, A, B, B_denominator, rows: int, slopes, inline: bool = True):
    """The compiled step of a tableau (see the module's docstring); ``inline`` inlines it into its
    caller at Numba's level (the loop's hot path), else it is a call."""
    source = step_source(name, np.asarray(C), np.asarray(A), np.asarray(B), float(B_denominator), rows)
    return generated_kernel(source, name, {"slopes": slopes}, "fxsmc.simulation._stages",
                            f"One step of the tableau over {rows} state rows", inline)
