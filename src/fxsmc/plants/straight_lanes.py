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
  to 0.0 where a pivot is not positive (left as it is elsewhere: the caller sets it to 1.0). The
  values that depend on the packed model alone (:func:`model_only`) it reads from its rows
  ``pre``, which ``forward_setup(Z)`` computes once the rows ``par`` hold the lanes' models (once
  per lane group, not at every call: the same operations, so the same results);
* ``terms(Z)``  rows q, q̇ -> M (rows i n + j), C q̇ + τ_f and G: the law's model terms with
  eq. (41)'s scalar M0;
* ``inverse(Z)``  RNEA (rows q, q̇, q̈ -> τ = M q̈ + C q̇ + G + τ_f): the law's model terms with
  the full nominal model (one RNEA at q̈_d - v, :func:`fxsmc.simulation._lane_law._robot_torque`);
  it shares the terms kernel's table (the rows q̈ and τ after G), so that the law reads either
  from the same rows.

They are compiled with :data:`SIGNATURE` and reach the lane engine
(:mod:`fxsmc.simulation._robot_lanes`) as function pointers, so that engine compiles once for
every robot; a kernel is compiled when a batch first needs it (a law with the full model never
compiles the terms kernel). The source is written once per structure to ``<cache>/fxsmc_straight/lanes_<hash>.py``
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
from .straight_line import Arm, forward_graph, inverse_graph, terms_graph

#: runs side by side (the width of simulation._lanes)
LANES = 8

#: every kernel takes its lane table, one flat array (:func:`table_rows`)
SIGNATURE = types.none(types.float64[::1])

#: graph inputs -> lane table rows
_INPUT = re.compile(r"\b(par|q|dq|ddq|f)\[(\d+)\]")


def _ref(a, rows: dict) -> str:
    if isinstance(a, float):
        text = repr(a)
        return f"({text})" if text.startswith("-") else text
    return _INPUT.sub(lambda m: f"Z[{(rows[m.group(1)] + int(m.group(2))) * LANES} + l]", a)


def _target(key: tuple, n: int, rows: dict) -> str:
    row = rows[key[0]] + (key[1] * n + key[2] if key[0] == "M" else key[1])
    return f"Z[{row * LANES} + l]"


#: the lane tables' blocks: the first row of each (``Z[row * LANES + l]``), then the table's size
FORWARD_TABLE = Layout("par", "q", "dq", "f", "ddq", "ok", "pre", "size")
TERMS_TABLE = Layout("par", "q", "dq", "M", "cq", "g", "ddq", "tau", "size")
FT, TT = FORWARD_TABLE.index, TERMS_TABLE.index


def table_rows(kernel: str, par_size: int, n: int, pre: int = 0) -> np.ndarray:
    """The first row of each block of a kernel's lane table (its layout, :data:`FORWARD_TABLE`
    or :data:`TERMS_TABLE`, packed as int64): the packed model, then the inputs and outputs
    (n rows each; M n*n, M[i, j] at row i n + j; ABA's flag one row, 1.0 while every pivot was
    positive; ABA's model-only values ``pre`` rows, :attr:`LaneKernels.pre`). The terms and inverse
    kernels share one table."""
    layout, blocks = KERNELS[kernel][1:]
    sizes = {"n": n, "n*n": n * n, "1": 1, "pre": pre}
    rows, at = {}, 0
    for name, size in (("par", par_size),) + blocks:
        rows[name] = at
        at += sizes[size] if isinstance(size, str) else size
    return layout.pack(rows, size=at).astype(np.int64)


def _statements(nodes, rows: dict, indent: str, stored: dict):
    """The lines of one assignment per node (one sincos per joint angle), a node in ``stored`` read
    from its table row instead, and the function that prints a reference to a value."""
    def ref(x):
        return f"Z[{stored[x] * LANES} + l]" if isinstance(x, str) and x in stored else _ref(x, rows)

    lines, angles = [], {}
    for name, op, args in nodes:
        if op in ("sin", "cos"):
            arg = args[0]
            if arg not in angles:
                angles[arg] = f"sc{len(angles)}"
                lines.append(f"{indent}{angles[arg]} = sincos({ref(arg)})")
            lines.append(f"{indent}{name} = {angles[arg]}[{0 if op == 'sin' else 1}]")
            continue
        a = [ref(x) for x in args]
        if op == "neg":
            expr = f"-{a[0]}"
        elif op in ("*", "+", "-", "/"):
            expr = f"{a[0]} {op} {a[1]}"
        elif op == "friction":  # rigid_body._friction at fc = 0: fv q̇ + 0.0 (fc = 0 is the lanes' condition)
            expr = f"{a[1]} * {a[0]} + 0.0"
        else:
            raise ValueError(f"the lane printer has no vectorisable form of {op!r}")
        lines.append(f"{indent}{name} = {expr}")
    return lines, ref


_PAR = re.compile(r"par\[\d+\]")


def model_only(graph) -> tuple[list, list]:
    """The live nodes of a graph that depend on the packed model alone (``par`` and constants: the
    inertias' products and sums of ``_spatial_inertia``, ...), in order, and those of them that the
    other nodes, the checks or the outputs read. A lane group's model is fixed over a run, so a
    kernel can read these from its table, computed once (:func:`lane_source`'s setup kernels)."""
    live = graph.live()
    fixed, names = [], set()
    for node in live:
        name, op, args = node
        if op not in ("sin", "cos", "friction") and all(
                isinstance(a, float) or a in names or _PAR.fullmatch(a) for a in args):
            fixed.append(node)
            names.add(name)
    read = {a for name, _, args in live if name not in names for a in args if isinstance(a, str)}
    read |= {v for _, v in graph.outputs if isinstance(v, str)} | {v for v in graph.checks if isinstance(v, str)}
    return fixed, [name for name, _, _ in fixed if name in read]


def lane_body(graph, n: int, rows: dict, indent: str = "        ", pre: list | None = None) -> list[str]:
    """The statements of a graph for lane l: one sincos per joint angle, one assignment per live
    node, the pivots folded into the ok row, then the outputs. ``pre``: the graph's model-only
    values read from the rows ``pre`` on (:func:`model_only`, written by :func:`setup_body`), not
    computed."""
    skip, stored = set(), {}
    if pre is not None:
        skip = {name for name, _, _ in model_only(graph)[0]}
        stored = {name: rows["pre"] + k for k, name in enumerate(pre)}
    lines, ref = _statements([node for node in graph.live() if node[0] not in skip], rows, indent, stored)
    if graph.checks:
        cond = " and ".join(f"{ref(v)} > 0.0" for v in graph.checks)
        ok = f"Z[{rows['ok'] * LANES} + l]"
        lines.append(f"{indent}{ok} = {ok} if ({cond}) else 0.0")
    for target, value in graph.outputs:
        lines.append(f"{indent}{_target(target, n, rows)} = {ref(value)}")
    return lines


def setup_body(graph, rows: dict, indent: str = "        ") -> tuple[list[str], list]:
    """The statements that compute a graph's model-only values (:func:`model_only`) of lane l into
    the rows ``pre`` on, and the values' names in row order."""
    fixed, pre = model_only(graph)
    lines, _ = _statements(fixed, rows, indent, {})
    lines += [f"{indent}Z[{(rows['pre'] + k) * LANES} + l] = {name}" for k, name in enumerate(pre)]
    return lines, pre


_TERMS_BLOCKS = (("q", "n"), ("dq", "n"), ("M", "n*n"), ("cq", "n"), ("g", "n"), ("ddq", "n"), ("tau", "n"))
#: the kernels: their graphs, their tables' layouts and blocks after the packed model (name, rows)
KERNELS = {
    "forward": (forward_graph, FORWARD_TABLE, (("q", "n"), ("dq", "n"), ("f", "n"), ("ddq", "n"), ("ok", "1"),
                                               ("pre", "pre"))),
    "terms": (terms_graph, TERMS_TABLE, _TERMS_BLOCKS),
    "inverse": (inverse_graph, TERMS_TABLE, _TERMS_BLOCKS),
}


#: the kernels whose model-only values a setup kernel computes once per lane group (``<name>_setup``):
#: ABA, four times a step, reads its 217 (of 2164 operations, the Panda) from its table
HOISTED = ("forward",)


def lane_source(par) -> tuple[str, int]:
    """The module text of the lane kernels of ``par``'s structure and its number of operations."""
    arm = Arm(par, inertia_from_par=True)
    parts = ['"""Straight-line dynamics in SIMD lanes, generated by fxsmc.plants.straight_lanes; do not edit."""',
             "from numba import njit", "from fxsmc.simulation._lanes import sincos", ""]
    nodes = 0
    head = "@njit(cache=True, _nrt=False, error_model='numpy', nogil=True)"
    for name, (make, layout, _) in KERNELS.items():
        graph = make(arm)
        nodes += graph.size()
        pre = None
        if name in HOISTED:  # its model-only values once per lane group, by its setup kernel
            pre = model_only(graph)[1]
            rows = dict(zip(layout.names, table_rows(name, len(par), arm.n, len(pre)).tolist()))
            parts += ["", f"{name.upper()}_PRE = {len(pre)}", "", head, f"def {name}_setup(Z):",
                      f"    for l in range({LANES}):", *setup_body(graph, rows)[0]]
        else:
            rows = dict(zip(layout.names, table_rows(name, len(par), arm.n).tolist()))
        parts += ["", head, f"def {name}(Z):", f"    for l in range({LANES}):", *lane_body(graph, arm.n, rows, pre=pre)]
    return "\n".join(parts) + "\n", nodes


class LaneKernels:
    """The lane kernels of one structure: :attr:`forward`, :attr:`terms` and :attr:`inverse` as
    first-class functions of their signatures (:class:`fxsmc.plugins.CompiledFunction`), each
    compiled on first use, and the dispatchers (:attr:`module`)."""

    def __init__(self, module):
        self.module = module
        self._compiled = {}
        self._lock = threading.Lock()

    def _kernel(self, name: str):
        from ..plugins import CompiledFunction

        with self._lock:
            if name not in self._compiled:
                self._compiled[name] = CompiledFunction(getattr(self.module, name), SIGNATURE)
            return self._compiled[name]

    @property
    def forward(self):
        return self._kernel("forward")

    @property
    def forward_setup(self):
        """ABA's setup kernel: its model-only values into the rows ``pre`` of its table, once the
        rows ``par`` hold the lanes' models (:func:`model_only`)."""
        return self._kernel("forward_setup")

    def pre(self, name: str) -> int:
        """The rows of kernel ``name``'s model-only values (:func:`table_rows`' ``pre``)."""
        return getattr(self.module, f"{name.upper()}_PRE", 0)

    @property
    def terms(self):
        return self._kernel("terms")

    @property
    def inverse(self):
        return self._kernel("inverse")

    def law_kernel(self, m0_scalar: bool):
        """The law's model terms over the lanes: the terms kernel for eq. (41)'s scalar M0, else
        the inverse (RNEA) kernel."""
        return self.terms if m0_scalar else self.inverse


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


__all__ = ["LANES", "lane_kernels", "lane_source", "LaneKernels", "SIGNATURE", "KERNELS", "HOISTED", "table_rows",
           "FORWARD_TABLE", "TERMS_TABLE", "model_only"]
