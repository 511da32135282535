"""A robot's straight-line kernels for the batch engine's SIMD lanes: the graphs of
:mod:`fxsmc.plants.straight_line` (the same ones :mod:`fxsmc.plants.straight_kernels` prints for
one run) printed as one loop over :data:`LANES` runs side by side, compiled by Numba, cached on
disk.

Every input and output is a lane table: a C-contiguous float64 array of shape (rows, LANES),
row k holding quantity k of the 8 runs, so that ``Q[3, l]`` is q_3 of lane l. The loop over l
has no calls that stop LLVM from vectorising it across the lanes:

* sin and cos are :func:`fxsmc.simulation._lanes.sincos` (fdlibm's kernels, within an ulp of
  libm, inlined), one per joint angle;
* ABA's pivot checks (D_i > 0) become a flag per lane (``OK[l]`` = 0.0 where one failed)
  instead of an early return;
* friction is τ_f = fv q̇ + 0.0, the generic helper's value where fc = 0: a tanh is a call LLVM
  cannot vectorise, so a batch with Coulomb friction (fc != 0 in any run) keeps the generic path
  (``simulation.batch._lanes_do_not_apply`` says so).

Kernels, each taking its lane table ``Z`` (one flat array, :func:`table_rows`: the packed model
of each lane (:mod:`fxsmc.plants.robot_model`) in its first rows, then the inputs and outputs
at compile-time row offsets, so that LLVM sees that the rows do not overlap and vectorises with
no runtime alias checks; measured on the Panda, tables as separate arrays did not vectorise):

* ``forward(Z)``  ABA (rows q, q̇, f -> q̈), q̈ = M^-1 (f - C q̇ - G - τ_f); the ok row is set
  to 0.0 where a pivot is not positive (left as it is elsewhere: the caller sets it to 1.0);
* ``terms(Z)``  rows q, q̇ -> M (rows i n + j), C q̇ + τ_f and G: the law's model terms.

Both are compiled with :data:`SIGNATURE` and reach the lane engine
(:mod:`fxsmc.simulation._robot_lanes`) as function pointers, so that engine compiles once for
every robot. The source is written once per structure to ``<cache>/fxsmc_straight/lanes_<hash>.py``
(the hash of :func:`straight_kernels.structure_hash`: the folded model and the package's
sources, this printer included), and Numba's cache keeps the machine code beside it; nothing
is generated or compiled until a batch takes the lane path.
"""

from __future__ import annotations

import re
import threading

import numpy as np
from numba import types

from .._layout import Layout

from .straight_kernels import generated_module, structure_hash
from .straight_line import Arm, forward_graph, terms_graph

#: runs side by side (the width of simulation._lanes)
LANES = 8

#: every kernel takes its lane table, one flat array (:func:`table_rows`)
SIGNATURE = types.none(types.float64[::1])

#: graph inputs -> lane table rows
_INPUT = re.compile(r"\b(par|q|dq|f)\[(\d+)\]")


def _ref(a, rows: dict) -> str:
    if isinstance(a, float):
        text = repr(a)
        return f"({text})" if text.startswith("-") else text
    return _INPUT.sub(lambda m: f"Z[{(rows[m.group(1)] + int(m.group(2))) * LANES} + l]", a)


def _target(key: tuple, n: int, rows: dict) -> str:
    row = rows[key[0]] + (key[1] * n + key[2] if key[0] == "M" else key[1])
    return f"Z[{row * LANES} + l]"


#: the lane tables' blocks: the first row of each (``Z[row * LANES + l]``), then the table's size
FORWARD_TABLE = Layout("par", "q", "dq", "f", "ddq", "ok", "size")
TERMS_TABLE = Layout("par", "q", "dq", "M", "cq", "g", "size")
FT, TT = FORWARD_TABLE.index, TERMS_TABLE.index


def table_rows(kernel: str, par_size: int, n: int) -> np.ndarray:
    """The first row of each block of a kernel's lane table (its layout, :data:`FORWARD_TABLE`
    or :data:`TERMS_TABLE`, packed as int64): the packed model, then the inputs and outputs
    (n rows each; M n*n, M[i, j] at row i n + j; ABA's flag one row, 1.0 while every pivot was
    positive)."""
    layout, blocks = KERNELS[kernel][1:]
    sizes = {"n": n, "n*n": n * n, "1": 1}
    rows, at = {}, 0
    for name, size in (("par", par_size),) + blocks:
        rows[name] = at
        at += sizes[size] if isinstance(size, str) else size
    return layout.pack(rows, size=at).astype(np.int64)


def lane_body(graph, n: int, rows: dict, indent: str = "        ") -> list[str]:
    """The statements of a graph for lane l: one sincos per joint angle, one assignment per live
    node, the pivots folded into the ok row, then the outputs."""
    lines, angles = [], {}
    for name, op, args in graph.live():
        if op in ("sin", "cos"):
            arg = args[0]
            if arg not in angles:
                angles[arg] = f"sc{len(angles)}"
                lines.append(f"{indent}{angles[arg]} = sincos({_ref(arg, rows)})")
            lines.append(f"{indent}{name} = {angles[arg]}[{0 if op == 'sin' else 1}]")
            continue
        a = [_ref(x, rows) for x in args]
        if op == "neg":
            expr = f"-{a[0]}"
        elif op in ("*", "+", "-", "/"):
            expr = f"{a[0]} {op} {a[1]}"
        elif op == "friction":  # rigid_body._friction at fc = 0: fv q̇ + 0.0 (fc = 0 is the lanes' condition)
            expr = f"{a[1]} * {a[0]} + 0.0"
        else:
            raise ValueError(f"the lane printer has no vectorisable form of {op!r}")
        lines.append(f"{indent}{name} = {expr}")
    if graph.checks:
        cond = " and ".join(f"{_ref(v, rows)} > 0.0" for v in graph.checks)
        ok = f"Z[{rows['ok'] * LANES} + l]"
        lines.append(f"{indent}{ok} = {ok} if ({cond}) else 0.0")
    for target, value in graph.outputs:
        lines.append(f"{indent}{_target(target, n, rows)} = {_ref(value, rows)}")
    return lines


#: the kernels: their graphs, their tables' layouts and blocks after the packed model (name, rows)
KERNELS = {
    "forward": (forward_graph, FORWARD_TABLE, (("q", "n"), ("dq", "n"), ("f", "n"), ("ddq", "n"), ("ok", "1"))),
    "terms": (terms_graph, TERMS_TABLE, (("q", "n"), ("dq", "n"), ("M", "n*n"), ("cq", "n"), ("g", "n"))),
}


def lane_source(par) -> tuple[str, int]:
    """The module text of the lane kernels of ``par``'s structure and its number of operations."""
    arm = Arm(par, inertia_from_par=True)
    parts = ['"""Straight-line dynamics in SIMD lanes, generated by fxsmc.plants.straight_lanes; do not edit."""',
             "from numba import njit", "from fxsmc.simulation._lanes import sincos", ""]
    nodes = 0
    for name, (make, layout, _) in KERNELS.items():
        graph = make(arm)
        nodes += graph.size()
        rows = dict(zip(layout.names, table_rows(name, len(par), arm.n).tolist()))
        parts += ["", "@njit(cache=True, _nrt=False, error_model='numpy', nogil=True)", f"def {name}(Z):",
                  f"    for l in range({LANES}):", *lane_body(graph, arm.n, rows)]
    return "\n".join(parts) + "\n", nodes


class LaneKernels:
    """The lane kernels of one structure: :attr:`forward` and :attr:`terms` as first-class
    functions of their signatures (:class:`fxsmc.plugins.CompiledFunction`), and the dispatchers."""

    def __init__(self, module):
        from ..plugins import CompiledFunction

        self.module = module
        self.forward = CompiledFunction(module.forward, SIGNATURE)
        self.terms = CompiledFunction(module.terms, SIGNATURE)


_LOADED: dict[str, object] = {}
_LOADING = threading.Lock()


def lane_kernels(par):
    """The :class:`LaneKernels` of ``par``'s structure (generated, compiled and written once per
    structure), or None for a model too large to unroll (:data:`straight_kernels.MAX_NODES`)."""
    key = structure_hash(par)
    with _LOADING:
        if key not in _LOADED:
            _LOADED[key] = _load(key, par)
        return _LOADED[key]


def _load(key: str, par):
    module = generated_module("lanes", key, par, lane_source)
    return None if module is None else LaneKernels(module)


__all__ = ["LANES", "lane_kernels", "lane_source", "LaneKernels", "SIGNATURE", "KERNELS", "table_rows",
           "FORWARD_TABLE", "TERMS_TABLE"]
