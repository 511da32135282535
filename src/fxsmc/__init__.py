"""fxsmc: fixed-time sliding mode control of uncertain robot manipulators.

The paper's FCFSMC (Sai, Xu et al.) and the laws it is compared against, the uncertain two-link
arm of its Section 4, and a compiled closed-loop simulator.

The public names are imported on first use (PEP 562), so that ``import fxsmc`` and the command
line start without NumPy, Numba or SciPy; ``from fxsmc import FCFSMC`` works as usual.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> the module that defines it
_EXPORTS = {
    "ParameterError": "._validation",
    "SettlingTimeBound": ".bounds", "settling_time_bound": ".bounds",
    "FCFSMC": ".controllers", "NFTSMC": ".controllers", "SFSMC": ".controllers", "Controller": ".controllers",
    "FixedTSMC": ".controllers", "PDGravity": ".controllers",
    "no_disturbance": ".disturbances", "paper_disturbance": ".disturbances",
    "Metrics": ".metrics",
    "Plant": ".plants", "TwoLinkArm": ".plants", "UserPlant": ".plants",
    "constant_reference": ".references", "experiment_reference": ".references", "paper_reference": ".references",
    "BatchResult": ".simulation", "Sensor": ".simulation", "Actuator": ".simulation",
    "SimulationDiverged": ".simulation", "SimulationResult": ".simulation", "simulate": ".simulation",
    "simulate_batch": ".simulation",
}

__all__ = [
    "FCFSMC", "FixedTSMC", "SFSMC", "NFTSMC", "PDGravity", "Controller",
    "TwoLinkArm", "Plant", "UserPlant", "ParameterError",
    "paper_reference", "experiment_reference", "constant_reference",
    "paper_disturbance", "no_disturbance",
    "simulate", "simulate_batch", "BatchResult", "SimulationResult", "SimulationDiverged", "Sensor", "Actuator",
    "Metrics",
    "settling_time_bound", "SettlingTimeBound",
]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fxsmc' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
