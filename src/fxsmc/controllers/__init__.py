"""Control laws: FCFSMC and the baselines it is compared against."""

from .base import Controller, ControlOutput, RealtimeController
from .fcfsmc import FCFSMC
from .fixed_tsmc import FixedTSMC
from .nftsmc import NFTSMC
from .open_loop import OpenLoop
from .pd_gravity import PDGravity
from .sfsmc import SFSMC

#: scenario / CLI name -> class
CONTROLLERS = {cls.name: cls for cls in (FCFSMC, FixedTSMC, SFSMC, NFTSMC, PDGravity, OpenLoop)}

__all__ = ["Controller", "ControlOutput", "RealtimeController", "FCFSMC", "FixedTSMC", "SFSMC", "NFTSMC", "PDGravity", "OpenLoop", "CONTROLLERS"]
