"""A robot's M(q), C(q, q̇) q̇ and G(q) as straight-line C: the C printer of the expression graphs
of :mod:`fxsmc.plants.straight_line` (which the simulator's Numba kernels share, printed as Python
by :mod:`fxsmc.plants.straight_kernels`).

The whole packed model is folded in (inertias included: an export is one robot): one
``const real tK = a op b;`` per operation that is left, in the kernels' order of evaluation.
Only exact identities are folded (x·0 = 0, x·1 = x, ...: see :mod:`fxsmc.plants.straight_line`),
so double results agree with the compiled kernels to rounding.
"""

from __future__ import annotations

from ..plants.straight_line import Arm, Graph, gravity_graph, terms_graph
from ._target import Target


def _ref(t: Target, a) -> str:
    if isinstance(a, float):
        text = t.lit(a)  # the target's precision: float literals for the float law
        return f"({text})" if text.startswith("-") else text
    return a


def c_body(graph: Graph, t: Target, real: str, functions: dict[str, str], target=None, given=None) -> str:
    """The statements of ``graph`` in C: a ``const real`` per live node, then the outputs
    (``target(("M", i, j))`` gives an output's lvalue; by default ``M[i][j]``); a graph with
    pivots returns 0 unless every one is > 0, else 1. ``given`` maps a call ``(function, args)``
    to the C of a value the caller computes beforehand (the simulator's cos and sin of the joints)."""
    target = target or (lambda key: key[0] + "".join(f"[{i}]" for i in key[1:]))
    given = given or {}
    lines = []
    for name, op, args in graph.scheduled():
        if (op, args) in given:
            expr = given[op, args]
        elif op == "neg":
            expr = f"-{_ref(t, args[0])}"
        elif op in ("*", "+", "-", "/"):
            expr = f"{_ref(t, args[0])} {op} {_ref(t, args[1])}"
        else:
            expr = f"{functions[op]}({', '.join(_ref(t, a) for a in args)})"
        lines.append(f"    const {real} {name} = {expr};")
    if graph.checks:
        cond = " && ".join(f"{_ref(t, v)} > 0.0" for v in graph.checks)
        lines.append(f"    if (!({cond}))\n        return 0;")
    for key, value in graph.outputs:
        lines.append(f"    {target(key)} = {_ref(t, value)};")
    if graph.checks:
        lines.append("    return 1;")
    return "\n".join(lines)


def terms_body(arm, t: Target, real: str, cos: str, sin: str, tanh: str) -> str:
    """The body of ``f(q, dq, M, cq, g)``: M by CRBA, cq = C q̇ (+ friction) and G by RNEA."""
    return c_body(terms_graph(Arm(arm.params())), t, real, {"cos": cos, "sin": sin, "tanh": tanh})


def gravity_body(arm, t: Target, real: str, cos: str, sin: str) -> str:
    """The body of ``f(q, g)``: G by RNEA alone."""
    return c_body(gravity_graph(Arm(arm.params())), t, real, {"cos": cos, "sin": sin})


__all__ = ["c_body", "terms_body", "gravity_body"]
