"""A constant torque, no feedback: for open-loop runs (free swing, identification) and for
checking the integrators' order on smooth dynamics, where a feedback law held over each step
would limit every scheme to first order."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._jit import kernel
from .._validation import ParameterError
from ..plants import Plant
from ._common import HEADER
from .base import OPEN_LOOP_KIND, Controller, default_model


@kernel
def open_loop_torque(par, t, tau, parts, s):
    for i in range(tau.shape[0]):
        tau[i] = par[HEADER + i]
        parts[0, i] = tau[i]
        parts[1, i] = 0.0
        parts[2, i] = 0.0
        s[i] = 0.0


@dataclass(frozen=True)
class OpenLoop(Controller):
    """τ = ``torque`` (constant, per joint)."""

    torque: float | tuple = 0.0
    model: Plant = field(default_factory=default_model)

    kind = OPEN_LOOP_KIND
    name = "open-loop"

    def __post_init__(self):
        arr = np.broadcast_to(np.asarray(self.torque, dtype=float), (self.n,))
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"torque must be finite, got {self.torque!r}")

    @property
    def is_continuous(self) -> bool:
        return True

    def _pack_law(self) -> list[float]:
        return list(np.broadcast_to(np.asarray(self.torque, dtype=float), (self.n,)))
