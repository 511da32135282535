r"""The bounds of eqs. (36-43) from an identification instead of an assumed true model.

With the identified model as M0, C0, G0 (eq. 11), the coupled uncertainty (37) on a logged state
is exactly the negated prediction residual: the log's torque satisfies M q̈ + C q̇ + G = τ + τ_d
(eq. 9), the model predicts τ̂ = M0 q̈ + C0 q̇ + G0, so

.. math:: e = \tau - \hat\tau = \Delta M \ddot q + \Delta C \dot q + \Delta G - \tau_d = -\rho .

* b0: the held-out residuals bound ‖ρ‖ on the states the log visited; the maximum per joint
  (``max_abs_identified_test``) gives ‖e‖ ≤ ‖max_j |e_j|‖₂ for every held-out sample. Off the
  log, the parameters' uncertainty adds r = -E(τ_d - C q̇ - G) + τ_d - ΔC q̇ - ΔG (eq. 43), which
  is sampled below; b0 = (1 + margin) (‖max |e|‖ + max ‖r‖), b1 = b2 = 0.
* γ (eq. 42): the true plant is one of the models the data allow. Its base parameters are drawn
  from N(β̂, cov β̂) (the identification's covariance), M(q) = Σ_k β_k T_k(q) + diag(armature)
  with T_k the columns of the base regressor at q̇ = 0, q̈ = e_i minus those at q̈ = 0, and
  γ = (1 + margin) max over draws and sampled q of ‖I - M0(q) M(q)⁻¹‖ (eq. 40). A draw whose
  M(q) is not positive definite is not a body and is skipped (counted in the warnings).

The states: q uniform within the position limits, q̇ within the reference's velocity envelope
plus ``velocity_margin``, as :func:`fxsmc.model_bounds.estimate_bounds` samples them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._validation import ParameterError
from ..model_bounds import velocity_envelope
from .options import IdentifyOptions
from .regressor import friction_regressor, inertial_regressor
from .solve import parameter_structure


def identification_of(scenario) -> Path | None:
    """The identify.json a scenario's ``[plant] nominal`` names, or None."""
    nominal = scenario.document.get("plant", {}).get("nominal")
    if not isinstance(nominal, dict) or not isinstance(nominal.get("identify", nominal.get("urdf")), str):
        return None
    from .nominal import resolve, sibling_summary

    if "identify" not in nominal:
        return sibling_summary(nominal, resolve(scenario.base_dir, nominal["urdf"]))
    return resolve(scenario.base_dir, nominal["identify"])


def data_bounds(plant, nominal, summary: dict, reference, *, t0: float = 0.0, t_final: float = 5.0,
                velocity_margin: float = 1.0, draws: int = 200, states: int = 64, margin: float = 0.1, seed: int = 0):
    """γ, b0 (b1 = b2 = 0) and m1, m2 for ``nominal`` (the identified RobotArm) from ``summary``
    (identify.json); ``plant`` only gives the joint limits. Returns a
    :class:`fxsmc.model_bounds.UncertaintyBounds`."""
    from ..model_bounds import UncertaintyBounds

    n = nominal.n
    base = summary["base_parameters"]
    free = [name for name, s in zip(base["names"], base.get("std", [])) if s is None] or list(base.get("unexcited", []))
    if free:  # the data bound nothing about them: a bound would pretend they are known
        raise ParameterError(f"[plant.nominal] identify: the log left {len(free)} base parameters unexcited "
                             f"({', '.join(free[:8])}{' ...' if len(free) > 8 else ''}; identified with "
                             "rank_deficient = \"regularize\"), so the data bound nothing about them and the bounds of "
                             "eqs. (36-43) cannot come from it: log a motion that excites them (fxsmc excite), or take "
                             "the bounds from a model (fxsmc bounds without an identified nominal)")
    beta, cov = np.asarray(base["values"], float), np.asarray(base["covariance"], float)
    options = IdentifyOptions(payload="payload" in summary, friction_smoothing=summary.get("friction_smoothing", 1e-2),
                              seed=int(base.get("structure_seed", 0)))
    lo, hi = nominal.position_limits
    structure, cols, _ = parameter_structure(nominal.model, options, lo, hi, nominal.velocity_limits)
    if structure.labels() != list(base["names"]):
        raise ParameterError("[plant.nominal] identify: its base parameters are not those of the nominal URDF "
                             "(another robot, or identified with other options)")
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    ts = np.linspace(t0, t_final, 201)
    v_env = velocity_envelope(reference.sample(ts)[1], velocity_margin)
    q = rng.uniform(lo, hi, (states, n))
    dq = rng.uniform(-v_env, v_env, (states, n))
    w, V = np.linalg.eigh(0.5 * (cov + cov.T))
    L = V * np.sqrt(np.maximum(w, 0))
    betas = beta + rng.normal(size=(draws, beta.size)) @ L.T  # plausible true models
    arm = nominal.armature
    theta_fixed = _fixed_theta(nominal, summary, options)
    e_max, r_max, skipped = 0.0, 0.0, 0

    def regress(qs, vs, acs):
        Y = np.hstack([inertial_regressor(nominal.model, qs, vs, acs), friction_regressor(vs, options.friction_smoothing)])
        return Y[:, cols][:, structure.independent], Y[:, : 10 * n] @ theta_fixed

    for k in range(states):
        eye = np.eye(n)
        Wa, fixed_a = regress(np.repeat(q[k][None], n + 1, 0), np.zeros((n + 1, n)), np.vstack([eye, np.zeros(n)]))
        Wa, fixed_a = Wa.reshape(n + 1, n, -1), fixed_a.reshape(n + 1, n)
        T = Wa[:n] - Wa[n]  # (i, row, k): column i of M(q) per base parameter
        M_fixed = (fixed_a[:n] - fixed_a[n]).T
        Wh, fixed_h = regress(q[k][None], dq[k][None], np.zeros((1, n)))  # C q̇ + G + friction
        M0, h0, g0 = nominal.terms(q[k], dq[k])
        for b in betas:
            M = np.einsum("irk,k->ri", T, b) + M_fixed + np.diag(arm)
            try:
                np.linalg.cholesky(M)
            except np.linalg.LinAlgError:
                skipped += 1
                continue
            E = np.eye(n) - M0 @ np.linalg.inv(M)
            h = Wh @ b + fixed_h
            r = E @ h - (h - (h0 + g0))  # eq. (43) with τ_d = 0: -E(-C q̇ - G) - ΔC q̇ - ΔG
            e_max = max(e_max, float(np.linalg.norm(E, 2)))
            r_max = max(r_max, float(np.linalg.norm(r)))
    residual = float(np.linalg.norm(summary["max_abs_identified_test"]))
    gamma = e_max * (1 + margin)
    b0 = (residual + r_max) * (1 + margin)
    warnings = []
    if skipped:
        warnings.append(f"{skipped} of {draws * states} sampled models had a mass matrix that is not positive definite "
                        "(skipped): the covariance is wide; log a richer motion")
    if gamma >= 1.0 and e_max < 1.0:
        raise ParameterError(f"--margin {margin:g} makes gamma = {gamma:.3g} >= 1 (eq. 42 needs gamma < 1) from "
                             f"||I - M0 M^-1|| <= {e_max:.3g}: use a margin below {1.0 / e_max - 1.0:.3g}")
    if gamma >= 1.0:
        raise ParameterError(f"the identified parameters are too uncertain: ||I - M0 M^-1|| reaches {e_max:.3g} over the "
                             "models the data allow, and eq. (42) needs gamma < 1; log a richer or longer motion")
    lam = np.array([np.linalg.eigvalsh(np.linalg.inv(nominal.mass_matrix(qk)))[[0, -1]] for qk in q])
    return UncertaintyBounds(M0="nominal", m1=1.0 - gamma, m2=1.0 + gamma, gamma=gamma, b0=b0, b1=0.0, b2=0.0,
                             inverse_mass_eigenvalues=(float(lam[:, 0].min()), float(lam[:, 1].max())),
                             E_norm_max=e_max, residual_max=residual, velocity_envelope=v_env.tolist(),
                             samples=draws * states,
                             held_out=dict(states=0, gamma_violations=0, b_violations=0, source="identification",
                                           residual_bound=residual, parametric_r_max=r_max, draws=draws),
                             warnings=warnings)


def _fixed_theta(nominal, summary: dict, options) -> np.ndarray:
    """The inertial parameters outside x: none when every body was identified; with a payload,
    the identified URDF's bodies less the payload (which x holds)."""
    from .regressor import inertial_parameters

    theta = inertial_parameters(nominal.model)
    if not options.payload:
        return np.zeros_like(theta)
    p = summary["payload"]
    m, c, Ic = float(p["mass"]), np.asarray(p["com"], float), np.asarray(p["inertia"], float)
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    I = Ic - m * cx @ cx  # about the joint frame's origin
    theta[-10:] -= np.array([m, *(m * c), I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])
    return theta


def load_summary(path: Path) -> dict:
    from .nominal import read_summary

    data = read_summary(path)
    if "base_parameters" not in data or "covariance" not in data["base_parameters"]:
        raise ParameterError(f"[plant.nominal] identify: {path} has no base_parameters.covariance")
    return data
