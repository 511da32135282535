"""What stands between the law's saturated torque and the joint on a real arm: a transport
delay of whole control periods, a first-order torque loop of finite bandwidth, and additive
torque noise. None of it is in the paper, whose Section 5 loop assumes the commanded torque
reaches the joint at once; every field defaults to that ideal actuator.

Order in the loop (declared in :mod:`.blocks`): law → saturation → delay → + noise (the actuate
block, :mod:`._block_actuator`) → torque loop (a row of the stage, :mod:`._block_stage`) → plant.
The metrics and the stored ``tau`` are the law's saturated command (what Table 3 measures);
the plant receives the actuator's output.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .._validation import ParameterError

#: the longest delay accepted, in control periods (the delay line holds delay + 1 torques)
MAX_DELAY = 100_000


@dataclass(frozen=True)
class Actuator:
    """The actuator between the saturated command τ_c and the joint torque.

    ``delay``: the torque computed at control instant j is applied from instant j + delay on
    (an integer >= 0; zero torque until the first one arrives).
    ``bandwidth_hz``: a first-order torque loop dτ_a/dt = 2πf (τ_c − τ_a), τ_a(0) = 0, integrated
    with the plant's state by the run's integrator (None: τ_a = τ_c, infinite bandwidth).
    ``torque_noise``: the standard deviation σ (N m) of a Gaussian torque added to τ_c once per
    control period, after the delay; drawn from the run's noise stream (``Sensor.seed``).
    """

    delay: int = 0
    bandwidth_hz: float | None = None
    torque_noise: float = 0.0

    def __post_init__(self):
        d = self.delay
        if isinstance(d, bool) or not isinstance(d, numbers.Integral) or not 0 <= d <= MAX_DELAY:
            raise ParameterError(f"[actuator] delay must be an integer number of control periods from 0 to "
                                 f"{MAX_DELAY}, got {d!r}")
        f = self.bandwidth_hz
        if f is not None and (isinstance(f, bool) or not isinstance(f, numbers.Real) or not math.isfinite(f) or not f > 0):
            raise ParameterError(f"[actuator] bandwidth_hz must be a finite number > 0 (Hz; dτa/dt = 2πf (τc − τa)), "
                                 f"got {f!r}")
        s = self.torque_noise
        if isinstance(s, bool) or not isinstance(s, numbers.Real) or not math.isfinite(s) or s < 0:
            raise ParameterError(f"[actuator] torque_noise must be a finite number >= 0 (N m, standard deviation), "
                                 f"got {s!r}")

    @property
    def lag_rate(self) -> float:
        """2πf of the torque loop (0: none)."""
        return 0.0 if self.bandwidth_hz is None else 2.0 * math.pi * float(self.bandwidth_hz)

    @property
    def is_ideal(self) -> bool:
        return self.delay == 0 and self.bandwidth_hz is None and self.torque_noise == 0.0
