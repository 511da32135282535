"""Decorators for compiled kernels, with a disk cache that cannot go stale.

Cache
-----
Numba's own disk cache checks only the file that defines a function. A kernel that inlines or
calls kernels from other files (the loop inlines the plant, the sensor, the metrics...) would be
served from the cache after one of those files changed: measured, an edit of
``functions._pow`` left the cached FCFSMC torque at its old value. Every fxsmc kernel is
therefore cached under one stamp: a hash of all of the package's own sources, of the Numba,
NumPy and Python versions. An edit, a pull or an upgrade recompiles everything once; nothing else
does. The cache lives where Numba would put it: under ``NUMBA_CACHE_DIR`` when that is set, else
in each module's ``__pycache__`` when that is writable, else in the user-wide cache folder.

No reference counting
---------------------
Kernels never allocate, so they are compiled without Numba's reference counting (NRT): with it,
every array argument or row view pays atomic increments and decrements, measured at 15-50 ns a
call. The simulation loops therefore allocate in a thin driver and run their steps in a kernel.

``inline_kernel`` also inlines at Numba's level: the dispatchers (kind code -> kernel), the small
vector helpers, the closed-form plant dynamics, the per-stage acceleration, the sensor and the
control step; with the square-root paths of ``functions._pow`` they took the benchmark's RK4 run
from 0.50 s to 0.32 s (C: 0.285 s). Inlining the control laws as well multiplied the first compile
time (24 s to 87 s) for no gain; laws are called through a function pointer instead (see
:mod:`fxsmc.plugins`), which is what lets a user's own law run in the same compiled loop.

Inlined once, into the kernel
-----------------------------
Numba inlines a callee (``inline="always"``) by running its front end, which inlines the callee's
own inlined callees first, and then deep-copying the resulting IR twice, block by block, each
block's copy taking the function's whole scope of variables with it: the cost grows with the
product of a callee's blocks and variables, so nested inlined kernels (the loop's RK4 step with
its four stage right-hand sides, the control instant with its blocks) were copied at their full
size at every level. :func:`inline_kernel` therefore inlines into the kernel being compiled only,
never into another inlined kernel's body: each inlined kernel's own IR is copied into the kernel,
and its calls are inlined there in turn (Numba's pass goes on through the blocks it has inlined).
The compiled code is the same (the same statements, inlined everywhere they were); a two-link
first run compiled in 10.2 instead of 12.9 s of CPU (docs/performance.md, "Compile time
(round 4)"). An inlined kernel compiled on its own (called from Python) calls its inlined
callees instead of inlining them.

Typed by type, not by value
---------------------------
Numba types a constant argument of a call made from compiled code as a literal
(``Literal[int](0)``), and compiles the callee once more for every such constant: the batch
engine's ``run_fixed(..., 0, ...)`` compiled the whole loop a second time (11 s of CPU time,
``benchmarks/bench_compile.py``), each status code a copy of the lanes' ``_finish``, each noise
channel one of the draw. The kernels here are typed by their arguments' types only (one
compilation per type signature, constants cast at the call), which is also what a call from
Python gets; inlined kernels are unaffected (their body is inlined before typing, so their
constants still fold).
"""

from __future__ import annotations

import hashlib
import sys
import weakref
from pathlib import Path
from types import FunctionType

import numba
import numpy
from numba import njit
from numba.core import types
from numba.core.registry import CPUDispatcher
from numba.core.caching import (CompileResultCacheImpl, FunctionCache, InTreeCacheLocator, UserProvidedCacheLocator,
                                UserWideCacheLocator)

PACKAGE_ROOT = Path(__file__).resolve().parent


def source_stamp(root: Path = PACKAGE_ROOT) -> str:
    """Hash of every ``.py`` file of the package (path and content) and of the tool versions."""
    digest = hashlib.sha256()
    for version in (numba.__version__, numpy.__version__, sys.version):
        digest.update(version.encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


PACKAGE_STAMP = source_stamp()


class _UserProvidedLocator(UserProvidedCacheLocator):
    def get_source_stamp(self):
        return PACKAGE_STAMP


class _InTreeLocator(InTreeCacheLocator):
    def get_source_stamp(self):
        return PACKAGE_STAMP


class _UserWideLocator(UserWideCacheLocator):
    def get_source_stamp(self):
        return PACKAGE_STAMP


class _PackageCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_UserProvidedLocator, _InTreeLocator, _UserWideLocator]


class _PackageCache(FunctionCache):
    _impl_class = _PackageCacheImpl


class _TypedDispatcher(CPUDispatcher):
    """A dispatcher that compiles a call from compiled code for its arguments' types, not for
    the values of its constant arguments (see the module's docstring)."""

    def get_call_template(self, args, kws):
        return super().get_call_template(tuple(types.unliteral(a) for a in args),
                                         {k: types.unliteral(v) for k, v in kws.items()})


def _cached(dispatcher):
    # what Dispatcher.enable_caching() does, with the package-wide stamp
    dispatcher._cache = _PackageCache(dispatcher.py_func)
    if type(dispatcher) is CPUDispatcher and dispatcher.targetoptions.get("inline", "never") == "never":
        dispatcher.__class__ = _TypedDispatcher
    return dispatcher


def jit(fn=None, **options):
    """``numba.njit`` with the package-wide cache (NRT stays on: for drivers that allocate)."""
    if fn is None:
        return lambda f: _cached(njit(**options)(f))
    return _cached(njit(**options)(fn))


def kernel(fn):
    """A compiled kernel: no allocation, no reference counting, package-wide cache. Called from
    Python it releases the GIL (it touches no Python object), so independent runs can share a
    thread pool (:func:`fxsmc.experiments._common.run_all`)."""
    return _cached(njit(_nrt=False, nogil=True)(fn))


#: the Python functions of the kernels inlined by :func:`inline_kernel` (weakly: generated ones)
_INLINED = weakref.WeakSet()


def _into_kernels(call, caller_ir, callee_ir) -> bool:
    """Numba's inlining decision for :func:`inline_kernel`: inline into a kernel being compiled,
    not into the body of another inlined kernel (see the module's docstring)."""
    return caller_ir.func_id.func not in _INLINED


def inlined(fn, **options):
    """``fn`` compiled as an inlined kernel, not disk-cached (a generated or nested function:
    compiled into, and cached with, the kernel it is inlined into), as :func:`inline_kernel`."""
    _INLINED.add(fn)
    return njit(_nrt=False, inline=_into_kernels, **options)(fn)


def inline_kernel(fn):
    """A compiled kernel inlined into its callers at Numba's level."""
    return _cached(inlined(fn))


def generated_kernel(source: str, name: str, namespace: dict, origin: str, doc: str, inline: bool = True):
    """The kernel ``name`` defined by generated Python ``source`` (a tableau's step, the blocks'
    control instant) over the globals ``namespace``; its docstring is ``doc`` and the source.
    Not disk-cached itself (it has no source file): it is compiled into, and cached with, the
    cached kernel that calls it, whose package-wide stamp covers the modules that generate it.
    ``inline`` inlines it into its caller at Numba's level (a hot path), else it is a call."""
    scope = dict(namespace)
    exec(compile(source, f"<{origin}: {name}>", "exec"), scope)
    fn = scope[name]
    fn.__doc__ = f"{doc}, generated by {origin}:\n\n{source}"
    if inline:
        return inlined(fn)
    return njit(_nrt=False, nogil=True)(fn)


class _BoundGlobals(dict):
    """A function's globals with some names bound to other objects, every other name looked up in
    its module's globals when it is used (so a module global replaced later is still seen)."""

    def __init__(self, module_globals: dict, bindings: dict):
        # a generated function's globals (exec's scope) have no __name__
        super().__init__(bindings, __name__=module_globals.get("__name__"), __builtins__=module_globals["__builtins__"])
        self.module_globals = module_globals

    def __missing__(self, name):
        return self.module_globals[name]


def bound_kernel(fn, name: str, doc: str, compile_with=None, **bindings):
    """A kernel (:func:`kernel`, or ``compile_with``; disk-cached) of a copy of the plain function ``fn`` under the name
    ``name``, in which the globals named in ``bindings`` are those objects: one body compiled into
    several kernels that differ in the kernels it calls (the fixed-step loop and its integrator's
    step), each a global of its copy, so that a call to it is compiled like a call to any global
    kernel (inlined if that one is inlined) and nothing compiles that a kernel does not call.
    Its own qualified name keeps its disk cache apart from the other copies'. With
    ``compile_with=inlined`` the copy is an inlined kernel (a block's form for one plant or law:
    ``simulation._loop.fixed_step_loop``), compiled into, and cached with, the kernel that calls it."""
    copy = FunctionType(fn.__code__, _BoundGlobals(fn.__globals__, bindings), name, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = name
    copy.__module__ = fn.__module__
    copy.__doc__ = doc
    return (kernel if compile_with is None else compile_with)(copy)


def is_cached(dispatcher) -> bool:
    """Whether the disk cache holds a compilation of ``dispatcher`` for the current package stamp."""
    cache = getattr(dispatcher, "_cache", None)
    return isinstance(cache, _PackageCache) and bool(cache._cache_file._load_index())
