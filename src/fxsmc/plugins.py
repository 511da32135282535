"""The compiled interfaces of a control law and of a plant, for fxsmc's laws and a user's own.

A law is a compiled function of one fixed signature, called by the compiled loop through a
function pointer. fxsmc's own laws are written exactly this way, so a user's law runs in the
same compiled loop (``simulate``, ``fxsmc compare``), with no edit of fxsmc and no recompile of the
loop. ``examples/super_twisting.py`` is a complete example.

Law
---
``law(par, gains, state, t, x, M0, out, W) -> int``, compiled with :data:`LAW_SIGNATURE`:

* ``par``   float64[:]       the law's scalar parameters (its own :class:`~fxsmc._layout.Layout`)
* ``gains`` float64[:, :]    per-joint gains, one row per gain (its own :class:`~fxsmc._layout.Rows`)
* ``state`` float64[:]       the law's persistent state (integrators, adaptive gains, filters);
  the loop keeps it across control instants and resets it at the start of each run
* ``t``     float64          time of this control instant (s)
* ``x``     float64[7, n]    inputs, rows :data:`LAW_INPUT`: measured q, q̇, the reference
  q_d, q̇_d, q̈_d, and the nominal model's C0(q, q̇) q̇ and G0(q) (eq. 11)
* ``M0``    float64[n, n]    the nominal model's M0(q); the law may overwrite it (eq. 41 does)
* ``out``   float64[5, n]    outputs, rows :data:`LAW_OUTPUT`: τ, its three parts, the sliding
  variable s (parts and s are for plots and metrics; the loop applies ``out[OUT.tau]``)
* ``W``     float64[4+2n, n] scratch: 4 vectors, then two n x n matrices
* returns ``STATUS_OK`` (0), or ``STATUS_LAW_FAILED`` when it cannot compute τ (the run stops
  with that message)

A law must not allocate (compile it with :func:`law_kernel`, which turns reference counting
off). A stateful law (``state_size > 0``) cannot run under the adaptive integrator, which
evaluates the law at trial stages that it may reject.

Plant
-----
``terms(par, q, dq, M, cq, g, work)``, compiled with :data:`PLANT_TERMS_SIGNATURE`, fills
M(q), C(q, q̇) q̇ and G(q) of eq. (9); forward dynamics is a Cholesky solve of M.

Inside fxsmc (not needed for a user's law or plant)
---------------------------------------------------
A plant may also bring, as :class:`PlantFunctions`, its own forward dynamics
``forward(par, q, dq, f, ddq, work) -> bool`` (:data:`PLANT_FORWARD_SIGNATURE`; q̈ = M^-1 f'
with f' = f - C q̇ - G; False where M is not positive definite) and, as a nominal model, the
model terms of a law ``model_terms(par, q, dq, a, b, ya, yb, work)``
(:data:`MODEL_TERMS_SIGNATURE`): ya = M(q) a + C(q, q̇) q̇ + G(q) and yb = M(q) b, which a
robot evaluates by two passes of RNEA without forming M. A law that needs M0 only in such
products is split (:class:`LawFunctions`) where its model has ``model_terms``
(:meth:`~fxsmc.controllers.Controller.compiled` decides): ``begin`` (the law signature; x's rows
cq0 and g0 and M0 are not filled) writes a into ``W[0]`` and b into ``W[1]``, the loop writes ya
into ``W[2]`` and yb into ``W[3]``, and ``finish`` completes ``out``. With any other model the loop
calls the whole law, which also stays what :meth:`~fxsmc.controllers.Controller.realtime` and a
user's loop call.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

from numba import njit, types
from numba.experimental.function_type import _get_wrapper_address

from ._kinds import STATUS_LAW_FAILED, STATUS_OK
from ._layout import Rows

#: rows of the law's input array ``x``
LAW_INPUT = Rows("q", "dq", "q_d", "dq_d", "ddq_d", "cq0", "g0")
#: rows of the law's output array ``out``
LAW_OUTPUT = Rows("tau", "part0", "part1", "part2", "s")
IN = LAW_INPUT.index
OUT = LAW_OUTPUT.index
#: scratch vectors before the two scratch matrices in ``W``
LAW_SCRATCH_VECTORS = 4

_vec = types.float64[::1]
_mat = types.float64[:, ::1]
LAW_SIGNATURE = types.int64(_vec, _mat, _vec, types.float64, _mat, _mat, _mat, _mat)
PLANT_TERMS_SIGNATURE = types.none(_vec, _vec, _vec, _mat, _vec, _vec, _vec)
PLANT_FORWARD_SIGNATURE = types.boolean(_vec, _vec, _vec, _vec, _vec, _vec)
MODEL_TERMS_SIGNATURE = types.none(_vec, _vec, _vec, _vec, _vec, _vec, _vec, _vec)
#: the rows of W of a split law (LawFunctions): a and b from ``begin``, ya and yb from the loop
SPLIT_A, SPLIT_B, SPLIT_YA, SPLIT_YB = 0, 1, 2, 3


def law_scratch_shape(n: int) -> tuple[int, int]:
    """Shape of ``W``: :data:`LAW_SCRATCH_VECTORS` vectors, then two n x n matrices."""
    return (LAW_SCRATCH_VECTORS + 2 * n, n)


class CompiledFunction(types.WrapperAddressProtocol):
    """A compiled function as a first-class value of one signature, storable in the NamedTuples
    the compiled loop takes (Numba types it as ``FunctionType[signature]``, so the loop compiles
    once for every function of that signature)."""

    def __init__(self, dispatcher, signature):
        dispatcher.compile(signature.args)
        self.dispatcher = dispatcher
        self._signature = signature
        self._address = _get_wrapper_address(dispatcher, signature)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return self._signature

    def __call__(self, *args):
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"CompiledFunction({self.dispatcher.py_func.__qualname__})"


def law_kernel(fn=None, *, cache: bool = True):
    """Compile a law for the loop: ``@law_kernel`` over a function of the law signature."""
    def wrap(f):
        return njit(cache=cache, _nrt=False)(f)
    return wrap(fn) if fn is not None else wrap


def plant_kernel(fn=None, *, cache: bool = True):
    """Compile a plant's terms function: ``@plant_kernel`` over ``terms(par, q, dq, M, cq, g, work)``."""
    def wrap(f):
        return njit(cache=cache, _nrt=False)(f)
    return wrap(fn) if fn is not None else wrap


@functools.lru_cache(maxsize=None)
def as_law(dispatcher) -> CompiledFunction:
    """The first-class value of a law kernel (compiled on first use, then kept)."""
    return CompiledFunction(dispatcher, LAW_SIGNATURE)


class PlantFunctions(NamedTuple):
    """A plant's compiled functions, the last fields of its ``PlantData``: its terms, and where it
    has them its own forward dynamics and a law's model terms (placeholders, never called, where
    not)."""

    terms: CompiledFunction  # PLANT_TERMS_SIGNATURE
    forward: CompiledFunction  # PLANT_FORWARD_SIGNATURE
    model_terms: CompiledFunction  # MODEL_TERMS_SIGNATURE
    has_forward: bool
    has_model_terms: bool


class LawFunctions(NamedTuple):
    """A law's compiled functions, the last fields of its ``LawData``: ``fn``, the whole law (M0,
    C0 q̇, G0 given), or, where ``split``, ``begin`` and ``finish`` (see the module's docstring);
    placeholders that return ``STATUS_LAW_FAILED`` stand in for the others."""

    fn: CompiledFunction
    begin: CompiledFunction
    finish: CompiledFunction
    split: bool


@njit(cache=True, _nrt=False)
def _no_forward(par, q, dq, f, ddq, work):
    return False


@njit(cache=True, _nrt=False)
def _no_model_terms(par, q, dq, a, b, ya, yb, work):
    pass


@njit(cache=True, _nrt=False)
def _no_law(par, gains, state, t, x, M0, out, W):
    return STATUS_LAW_FAILED


@functools.lru_cache(maxsize=None)
def plant_functions(terms, forward=None, model_terms=None) -> PlantFunctions:
    """The :class:`PlantFunctions` of compiled kernels (``forward``, ``model_terms`` optional)."""
    return PlantFunctions(CompiledFunction(terms, PLANT_TERMS_SIGNATURE),
                          CompiledFunction(_no_forward if forward is None else forward, PLANT_FORWARD_SIGNATURE),
                          CompiledFunction(_no_model_terms if model_terms is None else model_terms, MODEL_TERMS_SIGNATURE),
                          forward is not None, model_terms is not None)


def as_plant_terms(dispatcher) -> PlantFunctions:
    """A plant given by its terms function alone (a user's plant): q̈ by Cholesky, the law's
    model terms from M."""
    return plant_functions(dispatcher)


@functools.lru_cache(maxsize=None)
def law_functions(whole, begin=None, finish=None) -> LawFunctions:
    """The :class:`LawFunctions` of a law's kernel, or of its two parts for a split law (whose
    loop never calls the whole kernel: only what runs is compiled, a placeholder stands in)."""
    if begin is None:
        return LawFunctions(as_law(whole), as_law(_no_law), as_law(_no_law), False)
    return LawFunctions(as_law(_no_law), as_law(begin), as_law(finish), True)


__all__ = ["LAW_INPUT", "LAW_OUTPUT", "IN", "OUT", "LAW_SIGNATURE", "PLANT_TERMS_SIGNATURE", "law_kernel",
           "plant_kernel", "law_scratch_shape", "CompiledFunction", "STATUS_OK", "STATUS_LAW_FAILED"]
