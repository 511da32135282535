r"""A rule of thumb for the boundary layer s0 of eq. (67) in a sampled loop (docs/tuning.md).

Inside the layer (‖s‖ << s0) the switching term is linear, τ2 ≈ -(u/s0) s (eq. 33 with 67),
and it dominates the sliding dynamics: ṡ ≈ -M^-1(q) (u/s0) s + (terms that vanish with s).
Held over a control period T, one step maps s_k to (I - T (u/s0) M^-1) s_k, whose eigenvalues
1 - T u λ_i / s0 lie in [0, 1) (s decays without changing sign from one period to the next,
which is what chattering is) if and only if

.. math:: s_0 \ge s_0^* = T\,\lambda_{max}(M^{-1})\,\bar u,

with ū the switching gain u of eq. (34) on the reference (e = 0). Half of s0* is the stability
limit of the sampled loop; below it the torque flips sign every period.
"""

from __future__ import annotations

import numpy as np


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
