"""Compiled kernels run in Python on symbols: their C cannot drift from their Python.

An inline kernel (:func:`fxsmc._jit.inline_kernel`) is plain Python arithmetic on scalars and
array entries. :func:`traced` returns its Python body (the dispatcher's ``py_func``) with
``math`` and every kernel it calls replaced by tracing versions; run on :class:`Symbol` inputs,
each operation becomes one node of a :class:`~fxsmc.plants.straight_line.Graph`, in the
kernel's order of evaluation and association, which :func:`fxsmc.export.straight_c.c_body`
prints as C. Numbers meet numbers in Python (in double), and the graph folds only exact
identities, so the C computes what the kernel computes, operation by operation.

What a traced kernel may do: + - * / and unary minus on numbers and symbols, the one-argument
functions of :data:`FUNCTIONS` from ``math``, indexing of its array arguments, and one kind of
test, ``x > 0.0`` (recorded as a check: the C function returns 0 unless every one holds; the
trace follows the branch where it holds). Anything else on a symbol (another comparison, a
branch on it, ``float()``) raises :class:`TraceError`, so a kernel that leaves this subset
fails at export time, never with wrong C.
"""

from __future__ import annotations

import math
import types

from ..plants.straight_line import Graph

#: the ``math`` functions a traced kernel may call (one argument; the printer names their C)
FUNCTIONS = ("cos", "sin", "tanh", "sqrt", "exp", "log", "fabs")


class TraceError(TypeError):
    """A kernel does something on a traced value that has no straight-line C (a bug in fxsmc)."""


def _ref(x):
    if isinstance(x, Symbol):
        return x.ref
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return float(x)
    raise TraceError(f"cannot trace an operation with {type(x).__name__} {x!r}")


def _value(graph: Graph, ref):
    """A folded result stays a Python number; a node becomes a symbol."""
    return ref if isinstance(ref, float) else Symbol(graph, ref)


class Symbol:
    """A value of the traced kernel that is not a number: an input (``q[0]``) or a node (``t7``)."""

    __slots__ = ("graph", "ref")

    def __init__(self, graph: Graph, ref: str):
        self.graph, self.ref = graph, ref

    def __add__(self, other):
        return _value(self.graph, self.graph.add(self.ref, _ref(other)))

    def __radd__(self, other):
        return _value(self.graph, self.graph.add(_ref(other), self.ref))

    def __sub__(self, other):
        return _value(self.graph, self.graph.sub(self.ref, _ref(other)))

    def __rsub__(self, other):
        return _value(self.graph, self.graph.sub(_ref(other), self.ref))

    def __mul__(self, other):
        return _value(self.graph, self.graph.mul(self.ref, _ref(other)))

    def __rmul__(self, other):
        return _value(self.graph, self.graph.mul(_ref(other), self.ref))

    def __truediv__(self, other):
        return _value(self.graph, self.graph.div(self.ref, _ref(other)))

    def __rtruediv__(self, other):
        return _value(self.graph, self.graph.div(_ref(other), self.ref))

    def __neg__(self):
        return _value(self.graph, self.graph.neg(self.ref))

    def __gt__(self, other):
        if _ref(other) != 0.0:
            raise TraceError(f"a traced kernel may test x > 0.0 only, got x > {other!r}")
        self.graph.require_positive(self.ref)
        return True

    def _refuse(self, *args):
        raise TraceError(f"{self.ref}: a traced value has no Python truth value, order or float "
                         "(only x > 0.0 is traced, as a check)")

    __bool__ = __float__ = __int__ = __index__ = __lt__ = __le__ = __ge__ = __eq__ = __ne__ = _refuse
    __hash__ = None


class _Math:
    """``math`` for a traced kernel: :data:`FUNCTIONS` of a symbol are nodes, of a number numbers."""

    def __getattr__(self, name):
        if name not in FUNCTIONS:
            raise TraceError(f"math.{name} cannot be traced; traced functions: {', '.join(FUNCTIONS)}")
        exact = getattr(math, name)

        def call(x):
            return _value(x.graph, x.graph.call(name, x.ref)) if isinstance(x, Symbol) else exact(x)

        return call


SYMBOLIC_MATH = _Math()


def traced(kernel):
    """The Python body of ``kernel`` (a Numba dispatcher or a plain function) with ``math`` and
    the kernels it calls (anything with a ``py_func``) replaced by their traced versions."""
    py = getattr(kernel, "py_func", kernel)
    names = dict(py.__globals__)
    for name in py.__code__.co_names:
        value = names.get(name)
        if value is math:
            names[name] = SYMBOLIC_MATH
        elif hasattr(value, "py_func"):
            names[name] = traced(value)
    return types.FunctionType(py.__code__, names, py.__name__, py.__defaults__, py.__closure__)


class Inputs:
    """An array argument of the traced kernel: entry k is the symbol ``name(k)``."""

    def __init__(self, graph: Graph, name):
        self.graph, self.name = graph, name if callable(name) else (lambda k, base=name: f"{base}[{k}]")

    def __getitem__(self, k):
        if not isinstance(k, int):
            raise TraceError(f"a traced input is indexed by one integer, got {k!r}")
        return Symbol(self.graph, self.name(k))


class Outputs:
    """An array argument that the traced kernel writes: each store is an output of the graph,
    ``(name, *index)``; a read gives back what was stored."""

    def __init__(self, graph: Graph, name: str):
        self.graph, self.name, self.values = graph, name, {}

    def __setitem__(self, k, value):
        key = k if isinstance(k, tuple) else (k,)
        self.values[key] = value
        self.graph.out((self.name, *key), _ref(value))

    def __getitem__(self, k):
        return self.values[k if isinstance(k, tuple) else (k,)]


__all__ = ["traced", "Symbol", "Inputs", "Outputs", "TraceError", "FUNCTIONS", "SYMBOLIC_MATH"]
