"""``fxsmc tune``: gains for a user-defined torque range, robust over a set of starts, searched by
Optuna in the scenario's own sampled loop (config, space, objectives, problem, study, outputs)."""

from .command import plan, tune
from .config import TuneConfig, TuneError, parse_tune
from .objectives import CONSTRAINTS, OBJECTIVES
from .space import PLANT_BOUNDS, SPACES, default_space

__all__ = ["tune", "plan", "TuneConfig", "TuneError", "parse_tune", "OBJECTIVES", "CONSTRAINTS", "SPACES",
           "PLANT_BOUNDS", "default_space"]
