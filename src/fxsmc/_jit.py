"""The decorators for compiled kernels.

Kernels never allocate, so they are compiled without Numba's reference counting (NRT): with it,
every array argument or row view (``kv[0]``, ``H[H_TAU]``) pays atomic increments and
decrements, measured at 15-50 ns a call. The simulation loops therefore allocate in a thin
driver and run their steps inside a kernel.

``inline_kernel`` also inlines at Numba's level: the dispatchers (kind code -> kernel), the small
vector helpers, the closed-form plant dynamics, the per-stage acceleration, the sensor and the
control step; with the square-root paths of ``functions._pow`` they took the benchmark's RK4 run
from 0.50 s to 0.32 s (C: 0.285 s). Inlining the control laws themselves as well was measured to
multiply the first compile time (24 s to 87 s) for no gain, and was left out.
Everything is cached on disk, so a process compiles each kernel once.
"""

from numba import njit

kernel = njit(cache=True, _nrt=False)
inline_kernel = njit(cache=True, _nrt=False, inline="always")
