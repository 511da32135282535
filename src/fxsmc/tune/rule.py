r"""A rule of thumb for the boundary layer s0 of eq. (67) in a sampled loop (docs/tuning.md), and
its stability under the hardware between the law and the joint (docs/hardware.md).

Inside the layer (‖s‖ << s0) the switching term is linear, τ2 ≈ -(u/s0) s (eq. 33 with 67),
and it dominates the sliding dynamics: ṡ ≈ -M^-1(q) (u/s0) s + (terms that vanish with s).
Held over a control period T, one step maps s_k to (I - T (u/s0) M^-1) s_k, whose eigenvalues
1 - T u λ_i / s0 lie in [0, 1) (s decays without changing sign from one period to the next,
which is what chattering is) if and only if

.. math:: s_0 \ge s_0^* = T\,\lambda_{max}(M^{-1})\,\bar u,

with ū the switching gain u of eq. (34) on the reference (e = 0). Half of s0* is the stability
limit of the sampled loop; below it the torque flips sign every period.

With an actuator (:class:`fxsmc.Actuator`) the command of instant j acts from j + d through a
first-order torque loop a: along each eigenvector of M^-1 one period maps

.. math:: s_{j+1} = s_j - g\,\bar a_j, \qquad g = T \lambda u / s_0 \le s_0^* / s_0,

with ā_j the torque loop's mean over period j (a = c_{j-d} without a loop). That map neglects the
surface's own slope: near e = 0, s ≈ ė + κ e (eq. 25, κ of :func:`surface_slope`), and τ1 (eq. 32)
cancels κ ė only when applied at once; with a delay κ (ė(t) - ė_{j-d}) is a second loop of gain
κT. :func:`loop_matrix` keeps e and ė (and a differenced velocity), and g = s0*/s0 is stable while
g < g_crit(d, f, T, κ, velocity) (:func:`critical_gain`; the s-only map at κ = 0 with the true
velocity). Derived from the paper's assumptions (eqs. 36-38 bound M^-1 by m2 and the neglected
terms by u of eq. 34), not from the paper; local: inside the layer near e = 0, not the reaching
phase (docs/hardware.md measures both).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._validation import ParameterError
from ..controllers.fcfsmc import FixedTimeSMC
from ..controllers.fixed_tsmc import FixedTSMC
from ..functions import f_p, fixed_tsm_slope
from ..simulation.actuator import Actuator


def switching_gain_on_reference(controller, reference, t_final: float, samples: int = 401) -> float:
    """max over t in [0, t_final] of u of eq. (34) at q = q_d, q̇ = q̇_d (where s = 0, τ = τ0 + τ1)."""
    rt = controller.realtime()
    gamma = controller.gamma
    worst = 0.0
    for t in np.linspace(0.0, t_final, samples):
        q, dq, ddq = reference.evaluate(t)
        tau = rt(t, q, dq, q, dq, ddq)
        u = (controller.k + controller.b0 + getattr(controller, "b1", 0.0) * np.linalg.norm(q)
             + controller.b2 * np.linalg.norm(dq) ** 2 + gamma * np.linalg.norm(tau)) / (1.0 - gamma)  # eq. (34)
        worst = max(worst, float(u))
    return worst


def boundary_layer_rule(controller, plant, reference, control_period: float, t_final: float) -> float:
    """s0* = T λ_max(M^-1) ū for FCFSMC and Fixed TSMC (the laws with u of eq. 34)."""
    lam_max = plant.inverse_mass_eigenvalue_range()[1]
    return control_period * lam_max * switching_gain_on_reference(controller, reference, t_final)


def _check_law(controller):
    if not isinstance(controller, FixedTimeSMC):
        raise ParameterError(f"the rule is for FCFSMC and Fixed TSMC (u of eq. 34, surfaces 25 and 27), "
                             f"got {type(controller).__name__}")


def surface_slope(controller) -> float:
    """κ = ∂s/∂e at e = 0 of the law's surface, the largest over the joints: K1 f^p(0) + K2 h^q(0) for
    FCFSMC (eqs. 17, 20, 25), K1 δ1^(p-1) + 0 for Fixed TSMC (eqs. 26, 27); h^q(0) = 0 since q > 1."""
    _check_law(controller)
    if isinstance(controller, FixedTSMC):
        slope = float(fixed_tsm_slope(0.0, controller.p, controller.delta1))
    else:
        slope = float(f_p(0.0, controller.p, controller.delta))
    return float(np.max(np.asarray(controller.K1, dtype=float))) * slope


def loop_matrix(g: float, actuator: Actuator, control_period: float, surface_slope: float = 0.0,
                velocity: str = "true") -> np.ndarray:
    """One control period of the sampled loop inside the layer, along one eigenvector of M^-1.

    The law (eqs. 30-33 linearised at e = 0, τ0 cancelling the nominal dynamics) commands the error
    acceleration w_j = -κ ė_m - (g/T) s_m with s_m = ė_m + κ e_j (eq. 25 with slope κ), ė_m the
    measured velocity (``"true"``: ė_j; ``"difference"``: (e_j - e_{j-1}) / T); the plant's error
    acceleration over period j is the torque loop's output a(t) driven by c = w_{j-d}, held, exact
    over the period: a(t) = c + (a_j - c) exp(-2πf t) (a = c without a loop). State
    [ė_j, e_j - e_{j-1} (difference), a_j (torque loop), w_{j-1}, ..., w_{j-d}, e_j (κ > 0)]; with
    κ = 0 and the true velocity this is s_{j+1} = s_j - g ā_{j} of the module's docstring."""
    T, d, kappa = control_period, actuator.delay, surface_slope
    names = ["de"] + (["dif"] if velocity == "difference" else []) + (["a"] if actuator.bandwidth_hz else [])
    names += [f"w{k}" for k in range(1, d + 1)] + (["e"] if kappa > 0 else [])
    n = len(names)
    unit = {name: row for name, row in zip(names, np.eye(n))}
    zero = np.zeros(n)
    de_m = unit["de"] if velocity == "true" else unit["dif"] / T
    s_m = de_m + (kappa * unit["e"] if kappa > 0 else zero)
    w_now = -kappa * de_m - (g / T) * s_m
    c = w_now if d == 0 else unit[f"w{d}"]  # the input held over period j: w_{j-d}
    if actuator.bandwidth_hz is None:
        int_a, int2_a = T * c, 0.5 * T * T * c
    else:
        omega = actuator.lag_rate
        i1 = -math.expm1(-omega * T) / omega  # ∫_0^T exp(-ωt) dt
        i2 = (T - i1) / omega  # ∫_0^T ∫_0^t exp(-ωτ) dτ dt
        int_a, int2_a = T * c + i1 * (unit["a"] - c), 0.5 * T * T * c + i2 * (unit["a"] - c)
    rows = {"de": unit["de"] + int_a, "dif": T * unit["de"] + int2_a}
    if "a" in unit:
        rows["a"] = math.exp(-actuator.lag_rate * T) * unit["a"] + (1.0 - math.exp(-actuator.lag_rate * T)) * c
    for k in range(1, d + 1):  # the delay line: w_{j-1} <- w_j, w_{j-k} <- w_{j-k+1}
        rows[f"w{k}"] = w_now if k == 1 else unit[f"w{k - 1}"]
    if kappa > 0:
        rows["e"] = unit["e"] + T * unit["de"] + int2_a
    return np.array([rows[name] for name in names])


def spectral_radius(g: float, actuator: Actuator, control_period: float, surface_slope: float = 0.0,
                    velocity: str = "true") -> float:
    return float(np.abs(np.linalg.eigvals(loop_matrix(g, actuator, control_period, surface_slope, velocity))).max())


def critical_gain(actuator: Actuator, control_period: float, surface_slope: float = 0.0, velocity: str = "true",
                  g_max: float = 16.0) -> float:
    """g_crit: the smallest discrete gain g > 0 at which :func:`loop_matrix` loses stability
    (spectral radius 1); 2 sin(π / (2 (2d + 1))) with κ = 0, the true velocity and no torque loop.
    Found by a scan in steps of 2 % (the first unstable gain) then bisection; 0 if unstable at every
    g (a κ T too large for the delay), ``g_max`` if stable up to it."""
    if not (control_period > 0 and math.isfinite(control_period)):
        raise ParameterError(f"control_period must be a finite number > 0, got {control_period!r}")
    if velocity not in ("true", "difference"):
        raise ParameterError(f"velocity must be 'true' or 'difference', got {velocity!r}")
    if not (surface_slope >= 0 and math.isfinite(surface_slope)):
        raise ParameterError(f"surface_slope must be a finite number >= 0, got {surface_slope!r}")
    args = (actuator, control_period, surface_slope, velocity)
    lo, hi = 0.0, 1e-3
    while spectral_radius(hi, *args) < 1.0:
        if hi >= g_max:
            return g_max
        lo, hi = hi, min(hi * 1.02, g_max)
    if lo == 0.0:
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spectral_radius(mid, *args) < 1.0 else (lo, mid)
    return lo


def monotone_gain(delay: int) -> float:
    """Without a torque loop, the largest g for which s decays without sign changes: the max of
    z^d (1 - z) on [0, 1], d^d / (d + 1)^(d + 1)."""
    return delay**delay / (delay + 1.0) ** (delay + 1.0) if delay > 0 else 1.0


def delay_margin(g: float, bandwidth_hz: float | None, control_period: float, surface_slope: float = 0.0,
                 velocity: str = "true", max_delay: int = 200) -> int:
    """The largest delay d (control periods) with g < g_crit(d, f, T, κ); -1 if none, ``max_delay`` if
    every delay up to it is stable. g_crit falls with d (about π / (2d + 1)), so the first unstable d
    ends the search."""
    for d in range(max_delay + 1):
        if not g < critical_gain(Actuator(delay=d, bandwidth_hz=bandwidth_hz), control_period, surface_slope, velocity):
            return d - 1
    return max_delay


@dataclasses.dataclass(frozen=True)
class LayerStability:
    """The rule applied to one set of gains in one loop: ``s0_star`` = T λ_max(M^-1) ū, the discrete
    gain ``gain`` = s0*/s0, the surface's slope ``surface_slope`` κ (1/s) and the ``velocity`` it
    was measured with, ``critical_gain`` g_crit(d, f, T, κ) of the actuator, ``stable``
    (gain < critical_gain) and ``delay_margin``, the largest delay stable with the actuator's torque
    loop (-1: none)."""

    s0_star: float
    gain: float
    surface_slope: float
    velocity: str
    critical_gain: float
    stable: bool
    delay_margin: int


def layer_stability(controller, plant, reference, control_period: float, t_final: float,
                    actuator: Actuator | None = None, sensor=None, surface: bool = True) -> LayerStability:
    """:class:`LayerStability` of FCFSMC or Fixed TSMC (u of eq. 34) with a boundary layer s0 > 0
    (eq. 67) in a loop with ``actuator`` and ``sensor`` (its velocity; None: the true one).
    ``surface=False`` drops the surface's slope (κ = 0: the s-only map of docs/hardware.md)."""
    actuator = Actuator() if actuator is None else actuator
    _check_law(controller)
    if not controller.s0 > 0:
        raise ParameterError(f"the rule is for a boundary layer s0 > 0 (eq. 67), got s0 = {controller.s0!r}")
    velocity = "true" if sensor is None else sensor.velocity
    if sensor is not None and sensor.velocity_cutoff_hz is not None:
        raise ParameterError("the rule does not model the velocity filter ([sensor] velocity_cutoff_hz)")
    s0_star = boundary_layer_rule(controller, plant, reference, control_period, t_final)
    g = s0_star / controller.s0
    kappa = surface_slope(controller) if surface else 0.0
    g_crit = critical_gain(actuator, control_period, kappa, velocity)
    return LayerStability(s0_star, g, kappa, velocity, g_crit, bool(g < g_crit),
                          delay_margin(g, actuator.bandwidth_hz, control_period, kappa, velocity))
