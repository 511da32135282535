"""The compiled closed-loop simulator."""

from .result import SimulationDiverged, SimulationResult
from .sensors import Sensor
from .simulate import INTEGRATORS, simulate

__all__ = ["simulate", "SimulationResult", "SimulationDiverged", "Sensor", "INTEGRATORS"]
