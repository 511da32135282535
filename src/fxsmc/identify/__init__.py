"""System identification of an arm from its own log (``fxsmc identify``), exciting trajectories
(``fxsmc excite``) and model bounds from the identification (docs/identify.md).

One job per module: :mod:`.log` reads and checks a CSV log, :mod:`.preprocess` resamples,
filters and differentiates it, :mod:`.regressor` is the linear model (Pinocchio's regressor and
friction), :mod:`.base` the base parameters, :mod:`.consistent` the log-Cholesky bodies,
:mod:`.solve` the weighted least squares and consistent fit, :mod:`.run` one identification end
to end, :mod:`.urdf` and :mod:`.outputs` what it writes, :mod:`.nominal` the scenario's
identified model, :mod:`.excite` exciting trajectories, :mod:`.data_bounds` eqs. (36-43) from data.
Pinocchio (extra ``robots``) is imported only when a function needs it.
"""

from .excite import ExciteOptions, Excitation, excite, write_excitation
from .log import JointLog, LogError, read_log
from .options import IdentifyOptions, options_from_toml
from .outputs import summary, write_outputs
from .run import IdentifyResult, identify
from .solve import ExcitationError, Identification

__all__ = ["identify", "IdentifyOptions", "IdentifyResult", "Identification", "options_from_toml", "read_log",
           "JointLog", "LogError", "ExcitationError", "write_outputs", "summary", "excite", "ExciteOptions",
           "Excitation", "write_excitation"]
