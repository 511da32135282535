"""The decorators for compiled kernels.

Kernels never allocate, so they are compiled without Numba's reference counting: with it,
every array argument of a call pays atomic increments and decrements, measured at 15-50 ns a
call, more than the 2x2 solve it wraps. The thin dispatchers (kind code -> kernel) are also
inlined into their callers at Numba's level (``inline_kernel``), which removes a call with a
dozen array arguments; inlining whole kernels as well was measured to triple the compile time
for a 20 % gain, and was left out. Everything is cached on disk, so a process compiles once.
"""

from numba import njit

kernel = njit(cache=True, _nrt=False)
inline_kernel = njit(cache=True, _nrt=False, inline="always")
