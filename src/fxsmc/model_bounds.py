r"""The bounds the fixed-time laws need, estimated from the true and nominal models.

The paper's laws take m1, m2 (eq. 36) and b0, b1, b2 (eq. 38) as known constants. For a 7-joint
arm they cannot be guessed; this module derives them from the two models over the region the
robot will work in, following the proof of Theorem 1 (eqs. 37-43):

With M q̈ + C q̇ + G = τ + τ_d (eq. 9, the true plant, friction included in C q̇) and the nominal
M0, C0, G0 (eq. 11), the coupled uncertainty is

.. math::
    \rho = -\Delta M\ddot q - \Delta C\dot q - \Delta G + \tau_d
         = -E(\tau + \tau_d - C\dot q - G) + \tau_d - \Delta C\dot q - \Delta G,
    \qquad E = I - M_0 M^{-1}   \quad (37), (39), (40)

so ‖ρ‖ <= ‖E‖‖τ‖ + ‖r‖ with r = -E(τ_d - C q̇ - G) + τ_d - ΔC q̇ - ΔG, and eq. (38) holds when

* γ >= max ‖E(q)‖ (eq. 42; with the scalar M0 of eq. 41, γ = (m2 - m1)/(m2 + m1) bounds it when
  m1, m2 bound the eigenvalues of M^-1, eq. 36), and
* b0 + b1‖q‖ + b2‖q̇‖² >= ‖r(q, q̇, t)‖ over the region.

The region: q in the joint limits (±π where a joint has none), |q̇_i| up to the reference's
velocity envelope plus a margin, τ_d over the run. The estimate samples it, then maximises the
violation locally from the worst samples (SciPy), fits the smallest b's that bound every point
(a linear program, SciPy's HiGHS), adds a relative margin, and checks both bounds on held-out
random states. For the nominal M0 reading, m1 and m2 enter the law only through γ (eq. 35):
the printed m1, m2 are chosen to give the measured γ with its margin, and the eigenvalue range
of M^-1 (eq. 36) is reported beside them.

Evaluation: the models' terms come from their compiled kernels (a robot's straight-line ones)
through one allocation-free call per state, and everything else is done on stacks of states
(inverses, products, norms, eigenvalues) in NumPy; BLAS and LAPACK run on one thread here: their
7 x 7 problems and L-BFGS-B's are far too small for threads, and with threads on the shared
2-core machine the Panda's 2000-sample estimate took 25.8 s instead of 1.3 s (measured).

The discrete boundary-layer gain u / s0 · λmax(M^-1) · T_c (T_c the control period) measures
how far τ2 = -u s/(‖s‖ + s0) moves the state in one held period inside the layer; above about 2
the sampled loop oscillates (measured on the Panda), so it is reported with a warning.
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass, field

import numpy as np

from ._validation import ParameterError
from .plants import Plant

MARGIN = 0.1
DISCRETE_GAIN_LIMIT = 2.0


@dataclass(frozen=True)
class UncertaintyBounds:
    """Bounds of eqs. (36), (38) and (42) for one plant, nominal model and M0 reading."""

    M0: str
    m1: float  # for the law (eq. 35 gives gamma from them)
    m2: float
    gamma: float
    b0: float
    b1: float
    b2: float
    inverse_mass_eigenvalues: tuple[float, float]  # eq. (36) on the true plant
    E_norm_max: float  # max ||I - M0 M^-1|| over the region (eq. 42)
    residual_max: float  # max ||r|| over the region
    velocity_envelope: list
    samples: int
    held_out: dict = field(default_factory=dict)
    discrete_gain: float | None = None
    warnings: list = field(default_factory=list)

    def controller_block(self, law: str) -> str:
        """A ``[controller]`` block to paste, with the keys the law ``law`` takes."""
        keys = {"fcfsmc": ("b0", "b1", "b2", "m1", "m2"), "fixed-tsmc": ("b0", "b2", "m1", "m2"),
                "sfsmc": ("b0", "b1", "m1", "m2"), "nftsmc": ("b0", "b1", "b2")}.get(law, ())
        lines = ["[controller]", f'type = "{law}"']
        if law in ("fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc"):
            lines.append(f'M0 = "{self.M0}"')
        lines += [f"{k} = {getattr(self, k):.6g}" for k in keys]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return asdict(self)


#: relative size of a residual ||r|| (N m) that is rounding, not model error, in the held-out check
ROUNDING = 1e-9


def estimate_bounds(plant: Plant, model: Plant, reference, disturbance=None, *, M0: str = "nominal",
                    t0: float = 0.0, t_final: float = 5.0, velocity_margin: float = 1.0, samples: int = 2000,
                    margin: float = MARGIN, seed: int = 0, control_period: float | None = None,
                    s0: float | None = None, k: float = 1.0, rounds: int = 4,
                    local_searches: int = 16) -> UncertaintyBounds:
    """Estimate m1, m2, γ and b0, b1, b2 for ``plant`` (true) against ``model`` (nominal).

    Parameters
    ----------
    plant, model : the true plant and the controller's nominal model (same n).
    reference : the reference; its velocity envelope sets the q̇ region.
    disturbance : τ_d(t), sampled over [t0, t_final] (None: zero).
    M0 : "nominal" (M0(q) of the model) or "scalar" (eq. 41).
    t0, t_final : the run's time span.
    velocity_margin : rad/s added to the reference's velocity envelope on every joint.
    samples : random states for the fit (as many again are held out for the check).
    margin : relative margin added to γ and the b's.
    seed : of the random states.
    control_period, s0, k : for the discrete boundary-layer gain (skipped when not given).
    rounds, local_searches : rounds of local maximisation of the violation and searches per round.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _estimate(plant, model, reference, disturbance, M0, t0, t_final, velocity_margin, samples, margin, seed,
                         control_period, s0, k, rounds, local_searches)


class _Terms:
    """M, C q̇ + τ_f and G of a model at many states: one compiled call per state into stacks."""

    def __init__(self, plant: Plant):
        self.n, self.fn = plant.n, plant.terms_function()
        self.work = np.zeros(max(plant.workspace_size(), 1))

    @staticmethod
    def single(plant: Plant):
        """``f(q, dq) -> (M, cq, g)`` for one state (fresh arrays: callers keep them)."""
        n, fn, work = plant.n, plant.terms_function(), np.zeros(max(plant.workspace_size(), 1))

        def terms(q, dq):
            M, cq, g = np.empty((n, n)), np.empty(n), np.empty(n)
            fn(np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float), M, cq, g, work)
            return M, cq, g
        return terms

    def many(self, q, dq):
        k, n = q.shape[0], self.n
        M, cq, g = np.empty((k, n, n)), np.empty((k, n)), np.empty((k, n))
        q, dq = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float)
        for i in range(k):
            self.fn(q[i], dq[i], M[i], cq[i], g[i], self.work)
        return M, cq, g


def velocity_envelope(dq_d: np.ndarray, velocity_margin: float) -> np.ndarray:
    """max over the reference's samples of |q̇_d| plus ``velocity_margin``, per joint: the box the
    bounds' states draw q̇ from. Its square must be finite: q̇ enters C(q, q̇) q̇ and the bound
    b2 ||q̇||² of eq. (38) quadratically."""
    v_env = np.max(np.abs(dq_d), axis=0) + velocity_margin
    with np.errstate(over="ignore"):
        too_large = not np.all(np.isfinite(v_env * v_env))
    if too_large:
        raise ParameterError(f"[reference] its velocity envelope max |dq_d| + velocity_margin = {v_env.tolist()} rad/s "
                             "is too large to draw states from for the bounds of eq. (38) (its square must be finite): "
                             "check the reference's amplitudes and rates")
    return v_env


def _estimate(plant, model, reference, disturbance, M0, t0, t_final, velocity_margin, samples, margin, seed,
              control_period, s0, k, rounds, local_searches):
    from scipy.optimize import linprog, minimize

    if M0 not in ("nominal", "scalar"):
        raise ParameterError(f"M0 must be 'nominal' or 'scalar' (eq. 41), got {M0!r}")
    n = plant.n
    if model.n != n:
        raise ParameterError(f"the nominal model has {model.n} joints but the plant has {n}")
    if not (isinstance(samples, int) and samples >= 50):
        raise ParameterError(f"samples must be an integer >= 50, got {samples!r}")
    rng = np.random.default_rng(seed)
    lo, hi = _position_box(plant)
    ts = np.linspace(t0, t_final, 201)
    y, dy, ddy = reference.sample(ts)
    ref = list(zip(y, dy, ddy))  # (q_d, q̇_d, q̈_d) per time
    v_env = velocity_envelope(dy, velocity_margin)
    taud = np.zeros((ts.size, n)) if disturbance is None else disturbance.sample(ts)[0]

    def draw(count):
        q = rng.uniform(lo, hi, (count, n))
        dq = rng.uniform(-v_env, v_env, (count, n))
        td = taud[rng.integers(0, ts.size, count)]
        return q, dq, td

    q, dq, td = draw(samples)
    true_terms, nominal_terms = _Terms(plant), _Terms(model)
    # eq. (36) on the true plant: the eigenvalue range of M^-1 over the sampled positions
    lam = np.linalg.eigvalsh(np.linalg.inv(true_terms.many(q, np.zeros_like(q))[0]))[:, [0, -1]]
    m1_plant, m2_plant = float(lam[:, 0].min()), float(lam[:, 1].max())
    if M0 == "scalar":  # eq. (41) with the eigenvalue range widened by the margin
        m1s, m2s = m1_plant / (1 + margin), m2_plant * (1 + margin)
        scalar = 2.0 / (m1s + m2s)

    def points(qs, dqs, tds):
        """E = I - M0 M^-1 (eq. 40) and the τ-free part r of ρ at states (stacks)."""
        M, cq, g = true_terms.many(qs, dqs)
        M0q, cq0, g0 = nominal_terms.many(qs, dqs)
        if M0 == "scalar":
            M0q = np.broadcast_to(scalar * np.eye(n), M.shape)
        E = np.eye(n) - M0q @ np.linalg.inv(M)
        return E, -(E @ (tds - cq - g)[:, :, None])[:, :, 0] + tds - (cq - cq0) - (g - g0)

    one = [_Terms.single(p) for p in (plant, model)]
    eye = np.eye(n)

    def point(qi, dqi, tdi):
        """The same at one state, without the stacks' overhead (the local searches' inner loop)."""
        M, cq, g = one[0](qi, dqi)
        M0q, cq0, g0 = one[1](qi, dqi)
        if M0 == "scalar":
            M0q = scalar * eye
        E = eye - M0q @ np.linalg.inv(M)
        return E, -E @ (tdi - cq - g) + tdi - (cq - cq0) - (g - g0)

    with np.errstate(all="ignore"):  # a non-finite sample is reported below, by name
        E_all, r_all = points(q, dq, td)
        e_norms = np.linalg.norm(E_all, 2, axis=(1, 2))
        r_norms = np.linalg.norm(r_all, axis=1)
    bad = ~(np.isfinite(e_norms) & np.isfinite(r_norms))
    if bad.any():
        raise ParameterError(
            f"the residual r of eq. (38) (or E of eq. 40) is not finite at {int(bad.sum())} of {samples} sampled states "
            f"(|dq| up to {float(np.max(v_env)):.3g} rad/s, the [reference]'s velocity envelope; |tau_d| up to "
            f"{float(np.max(np.abs(td), initial=0.0)):.3g} N m, the [disturbance]): the bounds would be infinite; check "
            "the reference's and the disturbance's amplitudes and rates")
    feats = np.column_stack([np.ones(samples), np.linalg.norm(q, axis=1), np.sum(dq**2, axis=1)])

    def fit(features, targets):
        # smallest mean bound over the samples that stays above every ||r|| (b >= 0)
        res = linprog(features.mean(axis=0), A_ub=-features, b_ub=-targets, bounds=[(0, None)] * 3, method="highs")
        if not res.success:
            raise ParameterError(f"could not fit b0, b1, b2 (eq. 38) over states with |dq| up to {float(np.max(v_env)):.3g} "
                                 f"rad/s (the [reference]'s velocity envelope): {res.message}")
        return res.x

    b = fit(feats, r_norms)
    box = list(zip(lo, hi)) + list(zip(-v_env, v_env))

    def excess(z, tdi, b):
        qi, dqi = z[:n], z[n:]
        return -(np.linalg.norm(point(qi, dqi, tdi)[1]) - (b[0] + b[1] * np.linalg.norm(qi) + b[2] * dqi @ dqi))

    # local maximisation of the violation ||r|| - bound, from the worst states so far, then a
    # refit, until a round finds no violation (the sampled maximum of a 7-D box is not enough)
    zs = np.column_stack([np.vstack([q]), np.vstack([dq])])
    tds = td
    for _round in range(rounds):
        worst = np.argsort(r_norms[: len(zs)] - feats[: len(zs)] @ b)[-local_searches:]
        violated = False
        for i in worst:
            opt = minimize(excess, zs[i], args=(tds[i], b), method="L-BFGS-B", bounds=box, options={"maxiter": 40})
            E, r = point(opt.x[:n], opt.x[n:], tds[i])
            violated |= opt.fun < 0
            zs = np.vstack([zs, opt.x])
            tds = np.vstack([tds, tds[i]])
            e_norms = np.append(e_norms, np.linalg.norm(E, 2))
            r_norms = np.append(r_norms, np.linalg.norm(r))
            feats = np.vstack([feats, [1.0, np.linalg.norm(opt.x[:n]), opt.x[n:] @ opt.x[n:]]])
        b = fit(feats, r_norms)
        if not violated:
            break
    b = fit(feats, r_norms) * (1 + margin)
    e_max = float(e_norms.max())
    gamma = e_max * (1 + margin)
    warnings = []
    if M0 == "scalar":
        m1_law, m2_law = m1s, m2s
        gamma = (m2s - m1s) / (m2s + m1s)
        if gamma >= 1.0:  # m1s/m2s below rounding: u of eq. (34) would divide by 1 - gamma = 0
            ratio = m1_plant / m2_plant
            raise ParameterError(f"margin (--margin) {margin:g} widens the eigenvalue range of M^-1 (eq. 36) to "
                                 f"m1 = {m1s:.3g}, m2 = {m2s:.3g}, so gamma of eq. (35) rounds to 1 and u of eq. (34) "
                                 f"divides by 1 - gamma = 0: give a margin below about "
                                 f"{math.sqrt(ratio / 1e-15) - 1.0:.3g}")
        if e_max > gamma:
            warnings.append(f"||E|| reaches {e_max:.3g} > gamma {gamma:.3g}: eq. (42) fails on the region")
    else:
        if gamma >= 1.0 and e_max < 1.0:  # the model would do; the margin pushes gamma over 1
            raise ParameterError(f"margin (--margin) {margin:g} makes gamma = {e_max:.3g} (1 + margin) = {gamma:.3g}, and "
                                 f"eq. (42) needs gamma < 1: give a margin below {1.0 / e_max - 1.0:.3g}")
        if gamma >= 1.0:
            raise ParameterError(f"the nominal model is too far from the plant: ||I - M0 M^-1|| reaches {e_max:.3g}, "
                                 "and eq. (42) needs gamma < 1; use a better nominal model")
        m1_law, m2_law = 1.0 - gamma, 1.0 + gamma  # gives gamma through eq. (35)
    # held-out check of both bounds
    q, dq, td = draw(samples)
    E_all, r_all = points(q, dq, td)
    # a violation must exceed rounding: with an exact nominal model (the paper's 1.2 x true) r is
    # ~1e-14, b fits to ~0, and every held-out state would "fail" by a few ulps
    tol_e, tol_r = 1e-12, ROUNDING * (1.0 + float(r_norms.max()))
    viol_e = np.sum(np.linalg.norm(E_all, 2, axis=(1, 2)) > gamma + tol_e)
    viol_r = np.sum(np.linalg.norm(r_all, axis=1)
                    > b[0] + b[1] * np.linalg.norm(q, axis=1) + b[2] * np.sum(dq * dq, axis=1) + tol_r)
    held = dict(states=samples, gamma_violations=int(viol_e), b_violations=int(viol_r))
    if viol_e or viol_r:
        warnings.append(f"on {samples} held-out states the bounds fail {viol_e} (gamma) and {viol_r} (b) times: "
                        "raise the margin or the samples")
    gain = None
    if control_period is not None and s0 is not None and s0 > 0:
        gain = _discrete_gain(plant, model, ref, M0, m1_law, m2_law, gamma, b, k, s0, control_period)
        if gain > DISCRETE_GAIN_LIMIT:
            warnings.append(f"discrete boundary-layer gain u/s0·λmax(M^-1)·T_c = {gain:.3g} > {DISCRETE_GAIN_LIMIT:g}: "
                            "the sampled loop will oscillate inside the layer; raise s0, shorten the control period, "
                            "or add armature")
    return UncertaintyBounds(M0=M0, m1=float(m1_law), m2=float(m2_law), gamma=float(gamma), b0=float(b[0]),
                             b1=float(b[1]), b2=float(b[2]), inverse_mass_eigenvalues=(m1_plant, m2_plant),
                             E_norm_max=e_max, residual_max=float(r_norms.max()), velocity_envelope=v_env.tolist(),
                             samples=samples, held_out=held, discrete_gain=gain, warnings=warnings)


def _position_box(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(plant, "position_limits"):
        lo, hi = (np.asarray(v, dtype=float) for v in plant.position_limits)
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        return lo, hi
    return np.full(plant.n, -np.pi), np.full(plant.n, np.pi)


def _discrete_gain(plant, model, ref, M0, m1, m2, gamma, b, k, s0, period) -> float:
    """max over the reference of u/s0 · λmax(M^-1) · T_c, with τ0 + τ1 = M0 q̈_d + C0 q̇_d + G0 on it."""
    worst = 0.0
    for q, dq, ddq in ref[:: max(len(ref) // 40, 1)]:
        M, _, _ = plant.terms(q, dq)
        M0m, cq0, g0 = model.terms(q, dq)
        if M0 == "scalar":
            M0m = 2.0 / (m1 + m2) * np.eye(plant.n)
        tau01 = M0m @ ddq + cq0 + g0
        u = (k + b[0] + b[1] * np.linalg.norm(q) + b[2] * dq @ dq + gamma * np.linalg.norm(tau01)) / (1 - gamma)
        worst = max(worst, u / s0 * np.linalg.eigvalsh(np.linalg.inv(M))[-1] * period)
    return float(worst)
