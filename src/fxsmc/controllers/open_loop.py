"""A constant torque, no feedback: for open-loop runs (free swing, identification) and for
checking the integrators' order on smooth dynamics, where a feedback law held over each step
would limit every scheme to first order."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._jit import kernel
from .._kinds import STATUS_OK
from .._layout import Rows
from .._validation import ParameterError
from ..plants import Plant
from ..plugins import OUT
from .base import Controller, default_model

GAINS = Rows("torque")
G = GAINS.index


@kernel
def open_loop_law(par, gains, state, t, x, M0, out, W):
    for i in range(x.shape[1]):
        out[OUT.tau, i] = gains[G.torque, i]
        out[OUT.part0, i] = gains[G.torque, i]
        out[OUT.part1, i] = 0.0
        out[OUT.part2, i] = 0.0
        out[OUT.s, i] = 0.0
    return STATUS_OK


@dataclass(frozen=True)
class OpenLoop(Controller):
    """τ = ``torque`` (constant, per joint).

    Parameters
    ----------
    torque : the torque (N m), a scalar for every joint or one per joint.
    model : unused by the law; gives the number of joints.
    """

    torque: float | tuple = 0.0
    model: Plant = field(default_factory=default_model)

    name = "open-loop"
    kernel = open_loop_law
    gain_rows = GAINS

    def __post_init__(self):
        arr = np.asarray(self.torque, dtype=float)
        if arr.ndim > 1 or (arr.ndim == 1 and arr.size != self.n):
            raise ParameterError(f"torque must be a scalar or have {self.n} entries, one per joint, got {self.torque!r}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"torque must be finite, got {self.torque!r}")

    @property
    def is_continuous(self) -> bool:
        return True

    def gain_values(self) -> dict:
        return {"torque": np.broadcast_to(np.asarray(self.torque, dtype=float), (self.n,)).copy()}


__all__ = ["OpenLoop"]
