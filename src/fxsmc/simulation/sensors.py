"""Measurement model of a real control loop (Section 5): a quantised absolute encoder and
velocity by differencing, optionally low-pass filtered."""

from __future__ import annotations

import math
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
    """

    encoder_bits: int | None = None
    velocity: str = "true"
    velocity_cutoff_hz: float | None = None

    def __post_init__(self):
        if self.encoder_bits is not None and not (isinstance(self.encoder_bits, int) and not isinstance(self.encoder_bits, bool) and 1 <= self.encoder_bits <= 64):
            raise ParameterError(f"encoder_bits must be an integer from 1 to 64 (Section 5), got {self.encoder_bits!r}")
        check_choice("velocity", self.velocity, ("true", "difference"), "Section 5")
        if self.velocity_cutoff_hz is not None and not self.velocity_cutoff_hz > 0:
            raise ParameterError(f"velocity_cutoff_hz must be > 0 (Section 5), got {self.velocity_cutoff_hz}")

    @property
    def quantum(self) -> float:
        """Encoder resolution in rad (0 when ideal)."""
        return 0.0 if self.encoder_bits is None else 2.0 * math.pi / 2**self.encoder_bits

    @property
    def is_ideal(self) -> bool:
        return self.encoder_bits is None and self.velocity == "true"

    def filter_alpha(self, period: float) -> float:
        """Pole of the discrete first-order filter at the control period (0: no filtering)."""
        if self.velocity_cutoff_hz is None:
            return 0.0
        return math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * period)
