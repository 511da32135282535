"""The uncertain two-link arm of Section 4, eq. (68)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._kinds import PLANT_TWO_LINK
from .._layout import Layout
from .._validation import ParameterError, check_finite, check_greater, check_nonnegative
from ..paper import ARM_NOMINAL, ARM_TRUE
from .base import Plant
from .two_link_kernel import PARAMETERS

#: Section 4: l1 = 1 m, l2 = 0.8 m, m1 = 0.5 kg, m2 = 1.5 kg, I1 = I2 = 5 kg m^2, g = 9.81
PAPER_TRUE = dict(ARM_TRUE)
#: Section 4: m1^0 = 0.6 kg, m2^0 = 1.8 kg, I1^0 = I2^0 = 6 kg m^2 (1.2 x true, paper-notes item 8)
PAPER_NOMINAL = dict(ARM_NOMINAL)
#: Joints 2 and 3 of a small collaborative arm in a vertical plane, for Section 5
#: (docs/experiment.md says where each number comes from): upper arm 0.26 m and forearm 0.22 m;
#: 3.8 kg at the elbow (joint-3 drive and upper arm) and 0.7 kg at the forearm end; I1, I2 the
#: rotor inertias reflected through the 101:1 gearboxes (J_rotor * 101^2 with J_rotor =
#: 3.0e-5 and 4.6e-5 kg m^2). Chosen so that the eigenvalues of M^-1 lie within the
#: experiment's m1 = 1.3, m2 = 2.1 (eq. 36): they span [1.32, 2.08].
COBOT_TRUE = dict(l1=0.26, l2=0.22, m1=3.8, m2=0.7, I1=0.31, I2=0.47, g=9.81)
#: the controllers' model of it: masses and inertias 1.2 x true, the uncertainty of Section 4
COBOT_NOMINAL = dict(l1=0.26, l2=0.22, m1=4.56, m2=0.84, I1=0.372, I2=0.564, g=9.81)


@dataclass(frozen=True)
class TwoLinkArm(Plant):
    """Two-link arm in a vertical plane, eq. (68).

    Link masses are point masses at the link ends; ``I1`` and ``I2`` are joint-side inertias
    that enter M11 and M22 only, as printed (docs/paper-notes.md, item 9). Defaults are the true
    parameters of Section 4; :meth:`paper_nominal` gives the controller's nominal model.

    Parameters
    ----------
    l1, l2 : link lengths (m), > 0.
    m1, m2 : point masses at the link ends (kg), > 0.
    I1, I2 : joint-side inertias (kg m^2), >= 0.
    g : gravity (m/s^2), in the plane of the arm.
    """

    l1: float = PAPER_TRUE["l1"]
    l2: float = PAPER_TRUE["l2"]
    m1: float = PAPER_TRUE["m1"]
    m2: float = PAPER_TRUE["m2"]
    I1: float = PAPER_TRUE["I1"]
    I2: float = PAPER_TRUE["I2"]
    g: float = PAPER_TRUE["g"]

    kind: ClassVar[int] = PLANT_TWO_LINK
    n: ClassVar[int] = 2
    layout: ClassVar[Layout] = PARAMETERS

    def __post_init__(self):
        for name in ("l1", "l2", "m1", "m2"):
            check_greater(name, getattr(self, name), 0.0, "eq. 68")
        for name in ("I1", "I2"):
            check_nonnegative(name, getattr(self, name), "eq. 68")
        check_finite("g", self.g, "eq. 68")

    @classmethod
    def paper_true(cls) -> "TwoLinkArm":
        """The true arm of Section 4."""
        return cls(**PAPER_TRUE)

    @classmethod
    def paper_nominal(cls) -> "TwoLinkArm":
        """The nominal arm of Section 4 used to build M0, C0, G0 (eq. 11)."""
        return cls(**PAPER_NOMINAL)

    @classmethod
    def cobot_true(cls) -> "TwoLinkArm":
        """Joints 2 and 3 of the Section 5 cobot (a documented stand-in: the paper gives no model)."""
        return cls(**COBOT_TRUE)

    @classmethod
    def cobot_nominal(cls) -> "TwoLinkArm":
        """The controllers' nominal model of :meth:`cobot_true` (1.2 x masses and inertias)."""
        return cls(**COBOT_NOMINAL)

    def replace(self, **changes) -> "TwoLinkArm":
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ParameterError(f"unknown two-link parameter(s) {sorted(unknown)}; valid: l1, l2, m1, m2, I1, I2, g")
        return dataclasses.replace(self, **changes)

    def scaled(self, factor: float) -> "TwoLinkArm":
        """Masses and inertias times ``factor`` (the paper's nominal model is ``scaled(1.2)``)."""
        return self.replace(m1=self.m1 * factor, m2=self.m2 * factor, I1=self.I1 * factor, I2=self.I2 * factor)

    def params(self) -> np.ndarray:
        return PARAMETERS.pack({name: getattr(self, name) for name in PARAMETERS.names})

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, q̇) as printed in eq. (68). Its C q̇ is right, but Ṁ - 2C is not skew-symmetric
        for this factorisation (docs/paper-notes.md, item 9)."""
        a = self.m2 * self.l1 * self.l2 * math.sin(q[1])
        return np.array([[-2.0 * a * dq[1], -a * dq[1]], [a * dq[0], 0.0]])

    def inverse_mass_eigenvalue_range(self, samples: int = 721) -> tuple[float, float]:
        """Extreme eigenvalues of M^-1 over q2 in [-pi, pi] (M depends on q2 only)."""
        lo, hi = np.inf, -np.inf
        for q2 in np.linspace(-np.pi, np.pi, samples):
            ev = np.linalg.eigvalsh(np.linalg.inv(self.mass_matrix([0.0, q2])))
            lo, hi = min(lo, ev[0]), max(hi, ev[-1])
        return float(lo), float(hi)
