"""fxsmc: fixed-time sliding mode control of uncertain robot manipulators.

The paper's FCFSMC (Sai, Xu et al.) and the laws it is compared against, the uncertain two-link
arm of its Section 4, and a compiled closed-loop simulator.
"""

from ._validation import ParameterError
from .bounds import SettlingTimeBound, settling_time_bound
from .controllers import FCFSMC, NFTSMC, SFSMC, Controller, FixedTSMC, PDGravity
from .disturbances import no_disturbance, paper_disturbance
from .metrics import Metrics
from .plants import Plant, TwoLinkArm, UserPlant
from .references import constant_reference, experiment_reference, paper_reference
from .simulation import Actuator, BatchResult, Sensor, SimulationDiverged, SimulationResult, simulate, simulate_batch

__version__ = "0.1.0"

__all__ = [
    "FCFSMC", "FixedTSMC", "SFSMC", "NFTSMC", "PDGravity", "Controller",
    "TwoLinkArm", "Plant", "UserPlant", "ParameterError",
    "paper_reference", "experiment_reference", "constant_reference",
    "paper_disturbance", "no_disturbance",
    "simulate", "simulate_batch", "BatchResult", "SimulationResult", "SimulationDiverged", "Sensor", "Actuator", "Metrics",
    "settling_time_bound", "SettlingTimeBound",
    "ParameterError",
]
