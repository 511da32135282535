"""The paper's tables and figures, one module each, and the registry of their names.

The registry names its modules and imports one only when it is looked up, so that listing the
experiments (``fxsmc reproduce --help``) imports no Matplotlib or Numba.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from types import ModuleType

#: name used by ``fxsmc reproduce NAME`` -> (module, what it reproduces)
_REGISTRY = {
    "functions": ("functions_figs", "Figs. 1, 2, 3, 5: s^p, its derivatives, s^q, the three functions"),
    "surfaces": ("surfaces_fig", "Fig. 4: convergence on the three surfaces from e(0) = 5"),
    "fixed-tsmc": ("fixed_tsmc_figs", "Figs. 7-8: FCFSMC vs Fixed TSMC at p = 0.2, torque jumps"),
    "initial-conditions": ("initial_conditions", "Table 2, Fig. 9: initial states I2-I8"),
    "disturbance": ("disturbance_figs", "Figs. 10-11: four SMC laws under the disturbance"),
    "table3": ("table3", "Table 3: all eight rows beside the paper"),
    "experiment": ("experiment", "Section 5 in simulation, Figs. 13-14: 5 ms loop, 17-bit encoder"),
    "sampling": ("sampling", "control period x encoder resolution study, FCFSMC vs Fixed TSMC"),
    "fixed-time": ("fixed_time", "settling time vs ||e(0)|| from 1e-3 to 1e3 rad, fixed- vs finite-time laws, T_max"),
}


class _Experiments(Mapping):
    """``EXPERIMENTS[name]`` is ``(module, what)``; the module is imported on that look-up."""

    def __getitem__(self, name: str) -> tuple[ModuleType, str]:
        module, what = _REGISTRY[name]
        return importlib.import_module(f".{module}", __name__), what

    def __iter__(self) -> Iterator[str]:
        return iter(_REGISTRY)

    def __len__(self) -> int:
        return len(_REGISTRY)


EXPERIMENTS: Mapping[str, tuple[ModuleType, str]] = _Experiments()


def describe(name: str) -> str:
    """What experiment ``name`` reproduces, without importing it."""
    return _REGISTRY[name][1]


__all__ = ["EXPERIMENTS", "describe"]
