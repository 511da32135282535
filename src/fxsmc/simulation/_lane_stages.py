"""One step of an explicit Runge-Kutta method over 8 lanes, generated from its tableau
(:mod:`.tableaus`): the lane engines' integrator (:mod:`._lanes`, the two-link arm;
:mod:`._robot_lanes`, an n-joint robot), as :mod:`._stages` generates the generic loop's.

The step is written in the *fused* form: stage s's lane loop computes the slopes k_s at the stage
state and, in the same loop and while k_s is still in registers, the next stage's state
x + Σ_m (a_{s+1,m}·dt)·k_m (the last stage: the update x += (dt / B_DENOMINATOR)·Σ_m B_m k_m).
One loop per stage, no pass that only copies: the form the two-link lanes had written out by hand
(round 3 measured the unfused form, slopes and stage state in separate loops, 1.35 times slower).
The coefficients are literals and the zero ones of A are left out, the sums run in the order of
:func:`._stages.step_source`, so every stage state and the update are bitwise the generic loop's
(``tests/test_lanes.py`` checks it on a scalar lane); semi-implicit Euler is
:func:`._loop._semi_implicit_euler`'s order (velocity first, then the position with the new one).

The robot lanes use the *rows* form (:func:`lane_step_rows`): their plant, ABA over the 8 lanes,
leaves its slopes in rows of its table, and every loop runs over whole rows as views (an index
m = i * LANES + l over all groups' lanes), which LLVM vectorises where it does not vectorise a loop
of 8 lanes at run-time row offsets (the Panda's RK4 step less its ABA: 16 against 55 ns per lane,
docs/performance.md, round 5); the same operations in the same order, so the results are bitwise
the fused form's.

The plant is a parameter, three inlined kernels the engine passes in:

* ``stage_inputs(ctx, t) -> inp``: what the stage's right-hand side reads at time t besides the
  state (the disturbance τ_d(t) of Section 4.2); called once per distinct node C[s];
* ``stage_begin(ctx, inp, src, so, first)``: the work over all lanes at once before the stage's
  lane loop (a robot's straight-line ABA over the 8 lanes, with the state copied into its table at
  the first stage; nothing for the two-link arm, whose slopes are per lane);
* ``lane_slopes(ctx, inp, src, so, groups, i, l) -> (k_0, ..., k_{width-1})``: the slopes of
  lane l's row group i at the stage state in table ``src`` from row ``so``.

State rows: ``groups`` groups of ``width`` rows, row r of group i at ``(r * groups + i)`` from a
table's first row (the (rows, n) state flattened: the two-link arm has one group of 4, q1, q2, q̇1,
q̇2; a robot n groups of 2, q_i and q̇_i); the first half of a group's rows are positions, the
second half their velocities. Quantity k of lane l is at ``T[k * LANES + l]``. A generated step is
``step(ctx, X, xo, S, so, K, ko, groups, t, dt)``: the state in X from row xo (advanced in place),
the stage state in S from row so, stage s's slopes in K from row ko + s * width * groups.
"""

from __future__ import annotations

import numpy as np

from .._jit import generated_kernel
from ._stages import _literal
from .tableaus import EULER_B, EULER_B_DENOMINATOR

LANES = 8


class _Rows:
    """Where lane l of a state row is: with ``one_group`` the rows are literal offsets and there is
    no loop over the groups (a loop of one group, or the count as an argument, kept the two-link
    step from vectorising as well: 110 against 98 ns per trajectory-step, measured), else the
    groups are the run-time argument ``groups``, looped over as i."""

    def __init__(self, one_group: bool):
        self.one_group = one_group
        self.indent = " " * (8 if one_group else 12)
        self.group = "0" if one_group else "i"

    def loops(self) -> list[str]:
        if self.one_group:
            return ["    for l in range(LANES):"]
        return ["    for i in range(groups):", "        for l in range(LANES):"]

    def at(self, table: str, first: str, r: int, offset: int = 0) -> str:
        """Lane l of row r of the group (plus ``offset`` rows of groups) of ``table`` from row ``first``."""
        if self.one_group:
            return f"{table}[({first} + {offset + r}) * LANES + l]"
        extra = f"{offset} * groups + " if offset else ""
        return f"{table}[({first} + {extra}{r} * groups + i) * LANES + l]"


def lane_step_source(name: str, C: np.ndarray, A: np.ndarray, B: np.ndarray, B_denominator: float, width: int,
                     one_group: bool = False) -> str:
    """Python source of the fused lane step of the tableau (C, A, B / B_denominator) over row
    groups of ``width`` rows (``one_group``: a single group, its rows constants); see the module's
    docstring."""
    stages = len(C)
    rows = _Rows(one_group)
    ind = rows.indent
    k_names = ", ".join(f"k{r}" for r in range(width)) + ("," if width == 1 else "")
    lines = [f"def {name}(ctx, X, xo, S, so, K, ko, groups, t, dt):",
             f"    h = dt / {_literal(B_denominator)}"]
    for s in range(stages):
        src, first = ("X", "xo") if s == 0 else ("S", "so")
        if s == 0 or C[s] != C[s - 1]:
            lines.append(f"    inp = stage_inputs(ctx, {'t' if s == 0 else f't + {_literal(C[s])} * dt'})")
        lines += [f"    stage_begin(ctx, inp, {src}, {first}, {s == 0})", *rows.loops(),
                  f"{ind}{k_names} = lane_slopes(ctx, inp, {src}, {first}, groups, {rows.group}, l)"]
        for r in range(width):
            if s < stages - 1:
                terms = "".join(f" + ({_literal(A[s + 1, m])} * dt) * {rows.at('K', 'ko', r, m * width)}"
                                for m in range(s) if A[s + 1, m] != 0.0)
                if A[s + 1, s] != 0.0:
                    terms += f" + ({_literal(A[s + 1, s])} * dt) * k{r}"
                lines += [f"{ind}{rows.at('K', 'ko', r, s * width)} = k{r}",
                          f"{ind}{rows.at('S', 'so', r)} = {rows.at('X', 'xo', r)}{terms}"]
            else:  # the last stage: the update, with its slopes from registers
                weighted = " + ".join([f"{_literal(B[m])} * {rows.at('K', 'ko', r, m * width)}" for m in range(s)]
                                      + [f"{_literal(B[s])} * k{r}"])
                lines.append(f"{ind}{rows.at('X', 'xo', r)} += h * ({weighted})")
    return "\n".join(lines) + "\n"


def lane_euler_source(name: str, width: int, one_group: bool = False) -> str:
    """Python source of the lane step of semi-implicit Euler (:data:`.tableaus.EULER_B`): each
    velocity row first, then its position with the new velocity."""
    half = width // 2
    rows = _Rows(one_group)
    ind = rows.indent
    k_names = ", ".join(f"k{r}" for r in range(width))
    lines = [f"def {name}(ctx, X, xo, S, so, K, ko, groups, t, dt):",
             f"    h = dt * ({_literal(EULER_B[0])} / {_literal(EULER_B_DENOMINATOR)})",
             "    inp = stage_inputs(ctx, t)",
             "    stage_begin(ctx, inp, X, xo, True)", *rows.loops(),
             f"{ind}{k_names} = lane_slopes(ctx, inp, X, xo, groups, {rows.group}, l)"]
    lines += [f"{ind}{rows.at('X', 'xo', r)} += h * k{r}" for r in range(half, width)]
    lines += [f"{ind}{rows.at('X', 'xo', r)} += h * {rows.at('X', 'xo', r + half)}" for r in range(half)]
    return "\n".join(lines) + "\n"


def lane_step_rows_source(name: str, C: np.ndarray, A: np.ndarray, B: np.ndarray, B_denominator: float,
                          width: int) -> str:
    """Python source of the lane step of the tableau in the *rows* form, for a plant whose
    ``stage_begin`` leaves its slopes in rows: ``slope_rows(ctx, inp, src, so, groups)`` gives
    them as ``width`` row views of ``groups * LANES`` (all groups' lanes of one slope row), and
    every loop runs over such a view's index m = i * LANES + l, a non-negative index over a run-time
    length, which LLVM vectorises with run-time alias checks (a loop of 8 lanes at run-time row
    offsets it does not: too short for the checks). Per stage, one loop copies the slopes into K
    and one forms the next stage state from K (fused, the loop would read the slope rows and write
    the stage state, which for a robot are the same rows of ABA's table, and the alias checks would
    fail); the last stage's loop the update. The same operations in the same order as
    :func:`lane_step_source`, so the results are bitwise the same (tests/test_lanes.py)."""
    stages = len(C)
    lines = [f"def {name}(ctx, X, xo, S, so, K, ko, groups, t, dt):",
             f"    h = dt / {_literal(B_denominator)}",
             "    N = groups * LANES"]
    for r in range(width):
        lines += [f"    x{r} = X[(xo + {r} * groups) * LANES:(xo + {r + 1} * groups) * LANES]",
                  f"    s{r} = S[(so + {r} * groups) * LANES:(so + {r + 1} * groups) * LANES]"]
    for m in range(stages - 1):
        for r in range(width):
            row = m * width + r
            lines.append(f"    k{m}_{r} = K[(ko + {row} * groups) * LANES:(ko + {row + 1} * groups) * LANES]")
    slopes = ", ".join(f"d{r}" for r in range(width)) + ("," if width == 1 else "")
    for s in range(stages):
        src, first = ("X", "xo") if s == 0 else ("S", "so")
        if s == 0 or C[s] != C[s - 1]:
            lines.append(f"    inp = stage_inputs(ctx, {'t' if s == 0 else f't + {_literal(C[s])} * dt'})")
        lines += [f"    stage_begin(ctx, inp, {src}, {first}, {s == 0})",
                  f"    {slopes} = slope_rows(ctx, inp, {src}, {first}, groups)"]
        if s < stages - 1:
            lines.append("    for m in range(N):")
            lines += [f"        k{s}_{r}[m] = d{r}[m]" for r in range(width)]
            lines.append("    for m in range(N):")
            for r in range(width):
                terms = "".join(f" + ({_literal(A[s + 1, j])} * dt) * k{j}_{r}[m]" for j in range(s + 1)
                                if A[s + 1, j] != 0.0)
                lines.append(f"        s{r}[m] = x{r}[m]{terms}")
        else:  # the last stage: the update, with its slopes from the rows
            lines.append("    for m in range(N):")
            for r in range(width):
                weighted = " + ".join([f"{_literal(B[j])} * k{j}_{r}[m]" for j in range(s)] + [f"{_literal(B[s])} * d{r}[m]"])
                lines.append(f"        x{r}[m] += h * ({weighted})")
    return "\n".join(lines) + "\n"


def lane_euler_rows_source(name: str, width: int) -> str:
    """Python source of the semi-implicit Euler lane step in the rows form (see
    :func:`lane_step_rows_source`): each velocity row first, then its position with the new one."""
    half = width // 2
    slopes = ", ".join(f"d{r}" for r in range(width))
    lines = [f"def {name}(ctx, X, xo, S, so, K, ko, groups, t, dt):",
             f"    h = dt * ({_literal(EULER_B[0])} / {_literal(EULER_B_DENOMINATOR)})",
             "    N = groups * LANES"]
    lines += [f"    x{r} = X[(xo + {r} * groups) * LANES:(xo + {r + 1} * groups) * LANES]" for r in range(width)]
    lines += ["    inp = stage_inputs(ctx, t)", "    stage_begin(ctx, inp, X, xo, True)",
              f"    {slopes} = slope_rows(ctx, inp, X, xo, groups)", "    for m in range(N):"]
    lines += [f"        x{r}[m] += h * d{r}[m]" for r in range(half, width)]
    lines += [f"        x{r}[m] += h * x{r + half}[m]" for r in range(half)]
    return "\n".join(lines) + "\n"


def lane_step_rows(name: str, C, A, B, B_denominator, width: int, stage_inputs, stage_begin, slope_rows):
    """The compiled (inlined) lane step of a tableau in the rows form (:func:`lane_step_rows_source`)."""
    source = lane_step_rows_source(name, np.asarray(C), np.asarray(A), np.asarray(B), float(B_denominator), width)
    return _compiled(source, name, stage_inputs, stage_begin, slope_rows,
                     f"One lane step of the tableau over slope rows of width {width}", "slope_rows")


def lane_euler_rows(name: str, width: int, stage_inputs, stage_begin, slope_rows):
    """The compiled (inlined) semi-implicit Euler lane step in the rows form."""
    return _compiled(lane_euler_rows_source(name, width), name, stage_inputs, stage_begin, slope_rows,
                     f"One semi-implicit Euler lane step over slope rows of width {width}", "slope_rows")


def lane_step(name: str, C, A, B, B_denominator, width: int, stage_inputs, stage_begin, lane_slopes,
              one_group: bool = False):
    """The compiled (inlined) fused lane step of a tableau over the plant's three kernels."""
    source = lane_step_source(name, np.asarray(C), np.asarray(A), np.asarray(B), float(B_denominator), width, one_group)
    return _compiled(source, name, stage_inputs, stage_begin, lane_slopes, f"One lane step of the tableau over row groups of {width}")


def lane_euler(name: str, width: int, stage_inputs, stage_begin, lane_slopes, one_group: bool = False):
    """The compiled (inlined) lane step of semi-implicit Euler over the plant's three kernels."""
    return _compiled(lane_euler_source(name, width, one_group), name, stage_inputs, stage_begin, lane_slopes,
                     f"One semi-implicit Euler lane step over row groups of {width}")


def _compiled(source, name, stage_inputs, stage_begin, lane_slopes, doc, slopes_name="lane_slopes"):
    namespace = {"LANES": LANES, "stage_inputs": stage_inputs, "stage_begin": stage_begin, slopes_name: lane_slopes}
    return generated_kernel(source, name, namespace, "fxsmc.simulation._lane_stages", doc, inline=True)
