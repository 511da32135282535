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

#: what the loop holds between control instants: the law's saturated torque τ_c (what the
#: metrics see), the actuator's input after delay and noise (what the plant, or the torque
#: loop, receives) and the sensor's memory (last measured position, filtered velocity)
HELD = Rows("tau", "tau_in", "q_prev", "dq_filtered")
#: rows of the integrated state x: q, q̇ and, with a torque loop (:class:`~.actuator.Actuator`
#: ``bandwidth_hz``), its output τ_a; x has 2 rows without one
STATE = Rows("q", "dq", "tau_a")
#: most stages of a tableau (DOPRI5)
MAX_STAGES = 7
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
    noise_key: np.uint64  # the run's noise stream (fxsmc.simulation._noise.stream_key)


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
    delay: int  # actuator delay in control periods
    lag_rate: float  # 2πf of the torque loop, 0: none (x has 2 rows)
    torque_noise: float  # σ of the additive torque noise (N m), 0: none
    noise_q: float  # σ of the position noise (rad), 0: none
    noise_dq: float  # σ of the measured-velocity noise (rad/s), 0: none
    seed: int  # seed of every run's noise stream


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
    K: np.ndarray  # (MAX_STAGES, STATE rows, n) stage slopes of the fixed-step integrators
    stage: np.ndarray  # (STATE rows, n) a stage's state
    tmp: np.ndarray  # (8, n) errors
    delay_line: np.ndarray  # (delay + 1, n) the saturated torques in flight, a ring indexed by instant


_IN_ROWS, _OUT_ROWS, _HELD_ROWS, _W_VECTORS = LAW_INPUT.size, LAW_OUTPUT.size, HELD.size, LAW_SCRATCH_VECTORS
_STATE_ROWS = STATE.size


@jit
def new_workspace(n, model_work, plant_work, delay):
    """Every buffer of one run (compiled, so the batch engine allocates one per run in parallel)."""
    return Workspace(
        np.zeros((_IN_ROWS, n)), np.zeros((n, n)), np.zeros((_OUT_ROWS, n)), np.zeros((_W_VECTORS + 2 * n, n)),
        np.zeros((_HELD_ROWS, n)), np.zeros(max(model_work, 1)), np.zeros(max(plant_work, 1)),
        np.zeros((n, n)), np.zeros((n, n)), np.zeros((6, n)), np.zeros((MAX_STAGES, _STATE_ROWS, n)),
        np.zeros((_STATE_ROWS, n)), np.zeros((8, n)), np.zeros((delay + 1, n)),
    )


def workspace(n, model_work, plant_work, delay) -> Workspace:
    """:func:`new_workspace` run by the interpreter, for a driver that allocates once per run
    (:func:`~.simulate.simulate`): the same zeroed buffers, without compiling the allocation (a
    first run's 0.3-0.7 s of CPU, docs/performance.md, "Compile time (round 4)")."""
    return new_workspace.py_func(n, model_work, plant_work, delay)
