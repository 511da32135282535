"""What the compiled loop takes: the closed loop (:class:`System`), the run's settings
(:class:`Config`) and its preallocated buffers (:class:`Workspace`), as NamedTuples with named
fields instead of positional tuples and index constants. The driver allocates; the loop
kernels never do."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._layout import Layout, Rows
from ..controllers.base import LawData
from ..plants._dispatch import PlantData
from .._jit import jit
from ..plugins import LAW_INPUT, LAW_OUTPUT, LAW_SCRATCH_VECTORS
from ..signals import SignalData

#: what the loop holds between control instants: the applied (saturated) torque and the
#: sensor's memory (last measured position, filtered velocity)
HELD = Rows("tau", "q_prev", "dq_filtered")
#: blocks of n columns of a recorded sample, after its time column
RECORD = Layout("q", "dq", "q_d", "dq_d", "s", "tau", "part0", "part1", "part2")


def record_width(n: int) -> int:
    """Columns of a recorded sample: t, then the :data:`RECORD` blocks of n."""
    return 1 + RECORD.size * n


class System(NamedTuple):
    """The closed loop: true plant, nominal model, law, reference, disturbance, torque limits."""

    plant: PlantData
    model: PlantData
    law: LawData
    reference: SignalData
    disturbance: SignalData
    tau_max: np.ndarray  # float64[n], inf where unlimited


class Config(NamedTuple):
    """A run's settings (scalars only)."""

    t0: float
    dt: float  # integration step (fixed step) or sampling grid (adaptive)
    ctrl_every: int  # samples per control period (zero-order hold)
    quantum: float  # encoder resolution (rad), 0: exact
    velocity: int  # fxsmc._kinds.VELOCITY_*
    velocity_alpha: float  # pole of the velocity filter, 0: none
    threshold: float  # settling threshold (rad)
    divergence_limit: float
    keep_every: int
    integrator: int  # fxsmc._kinds.INTEGRATOR_*
    rtol: float
    atol: float
    t_final: float
    max_steps: int


class Workspace(NamedTuple):
    """Every buffer of one run. ``x_law``/``y_law`` keep the last control instant's inputs and
    outputs (the recorded q_d, s and parts), ``held`` the applied torque and sensor memory."""

    x_law: np.ndarray  # (LAW_INPUT rows, n)
    M0: np.ndarray  # (n, n)
    y_law: np.ndarray  # (LAW_OUTPUT rows, n)
    W: np.ndarray  # law scratch
    held: np.ndarray  # (HELD rows, n)
    model_work: np.ndarray
    plant_work: np.ndarray
    M: np.ndarray  # (n, n) plant scratch
    L: np.ndarray  # (n, n) Cholesky factor scratch
    v: np.ndarray  # (6, n) scratch of the acceleration
    kq: np.ndarray  # (7, n) stage slopes of q
    kv: np.ndarray  # (7, n) stage slopes of q̇
    tmp: np.ndarray  # (8, n) stage states and errors


_IN_ROWS, _OUT_ROWS, _HELD_ROWS, _W_VECTORS = LAW_INPUT.size, LAW_OUTPUT.size, HELD.size, LAW_SCRATCH_VECTORS


@jit
def new_workspace(n, model_work, plant_work):
    """Every buffer of one run (compiled, so the batch engine allocates one per run in parallel)."""
    return Workspace(
        np.zeros((_IN_ROWS, n)), np.zeros((n, n)), np.zeros((_OUT_ROWS, n)), np.zeros((_W_VECTORS + 2 * n, n)),
        np.zeros((_HELD_ROWS, n)), np.zeros(max(model_work, 1)), np.zeros(max(plant_work, 1)),
        np.zeros((n, n)), np.zeros((n, n)), np.zeros((6, n)), np.zeros((7, n)), np.zeros((7, n)), np.zeros((8, n)),
    )
