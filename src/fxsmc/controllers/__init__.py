"""Control laws: FCFSMC and the baselines it is compared against.

The registry below is the one place that lists them: adding a law is its own module plus one
line here (its kernel runs in the compiled loop through a function pointer, see fxsmc.plugins).
"""

from .base import Controller, ControlOutput, LawData, LawFailed, RealtimeController
from .fcfsmc import FCFSMC
from .fixed_tsmc import FixedTSMC
from .nftsmc import NFTSMC
from .open_loop import OpenLoop
from .pd_gravity import PDGravity
from .sfsmc import SFSMC

#: scenario / CLI name -> class
CONTROLLERS = {cls.name: cls for cls in (FCFSMC, FixedTSMC, SFSMC, NFTSMC, PDGravity, OpenLoop)}

__all__ = ["Controller", "ControlOutput", "LawData", "LawFailed", "RealtimeController", "FCFSMC", "FixedTSMC", "SFSMC",
           "NFTSMC", "PDGravity", "OpenLoop", "CONTROLLERS"]
