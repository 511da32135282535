"""Measurement model of a real control loop (Section 5): a quantised absolute encoder and
velocity by differencing, optionally low-pass filtered; beyond the paper, Gaussian noise on the
position (before quantisation) and on a measured velocity, from a seeded stream. The settings;
the block that applies them is :mod:`._block_sensor` (declared in :mod:`.blocks`)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .._validation import ParameterError, check_choice


@dataclass(frozen=True)
class Sensor:
    """What the controller sees.

    ``encoder_bits``: positions are rounded to the grid 2π / 2**bits rad (None: exact).
    ``velocity``: ``"true"`` passes q̇ through; ``"difference"`` uses (q_m,k - q_m,k-1) / T_c of
    the measured positions at the control period T_c (the first reading uses the true q̇0).
    ``velocity_cutoff_hz``: a first-order low-pass filter on the differenced velocity
    (None: unfiltered).
    ``noise_q``: standard deviation (rad) of a Gaussian added to each position reading, before
    quantisation. ``noise_dq``: the same on a measured velocity (``velocity = "true"``; a
    differenced velocity carries the position noise instead).
    ``seed``: the seed of the run's noise stream (sensor and :class:`~.actuator.Actuator`); in a
    batch each run draws its own stream from it (:mod:`._noise`).
    """

    encoder_bits: int | None = None
    velocity: str = "true"
    velocity_cutoff_hz: float | None = None
    noise_q: float = 0.0
    noise_dq: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.encoder_bits is not None and not (isinstance(self.encoder_bits, int) and not isinstance(self.encoder_bits, bool) and 1 <= self.encoder_bits <= 64):
            raise ParameterError(f"encoder_bits must be an integer from 1 to 64 (Section 5), got {self.encoder_bits!r}")
        check_choice("velocity", self.velocity, ("true", "difference"), "Section 5")
        if self.velocity_cutoff_hz is not None and not self.velocity_cutoff_hz > 0:
            raise ParameterError(f"velocity_cutoff_hz must be > 0 (Section 5), got {self.velocity_cutoff_hz}")
        for key in ("noise_q", "noise_dq"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v < 0:
                raise ParameterError(f"{key} must be a finite number >= 0 (a standard deviation), got {v!r}")
        if self.noise_dq and self.velocity != "true":
            raise ParameterError(f"noise_dq is the noise of a measured velocity and is not used with velocity = "
                                 f"{self.velocity!r} (the differenced velocity carries noise_q): remove it")
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or not 0 <= s < 2**63:
            raise ParameterError(f"seed must be an integer from 0 to 2**63 - 1, got {s!r}")

    @property
    def quantum(self) -> float:
        """Encoder resolution in rad (0 when ideal)."""
        return 0.0 if self.encoder_bits is None else 2.0 * math.pi / 2**self.encoder_bits

    @property
    def is_ideal(self) -> bool:
        return self.encoder_bits is None and self.velocity == "true" and not self.noise_q and not self.noise_dq

    def filter_alpha(self, period: float) -> float:
        """Pole of the discrete first-order filter at the control period (0: no filtering)."""
        if self.velocity_cutoff_hz is None:
            return 0.0
        return math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * period)
