"""The compiled closed-loop simulator."""

from .actuator import Actuator
from .batch import BatchResult, simulate_batch
from .result import SimulationDiverged, SimulationResult
from .sensors import Sensor
from .simulate import INTEGRATORS, simulate

__all__ = ["simulate", "simulate_batch", "BatchResult", "SimulationResult", "SimulationDiverged", "Sensor", "Actuator", "INTEGRATORS"]
