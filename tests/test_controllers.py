"""Each law's compiled kernel against a direct NumPy transcription of its equation."""

import numpy as np
import pytest

from fxsmc import FCFSMC, NFTSMC, SFSMC, FixedTSMC, PDGravity, functions as F
from fxsmc import UserPlant
from fxsmc._validation import ParameterError
from fxsmc.plugins import plant_kernel
from fxsmc.surfaces import fcfsm_surface, fixed_tsm_surface, nftsm_surface


def states(rng, k=25):
    for _ in range(k):
        yield (rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 2))


def fcfsmc_numpy(c, model, q, dq, qd, dqd, ddqd, fixed=False):
    """Eqs. (30)-(35), (67) (or (70) with fixed=True), written out with the public functions."""
    e, de = q - qd, dq - dqd
    K0, K1, K2 = (np.asarray(k, dtype=float) for k in (c.K0, c.K1, c.K2))
    M, cq, g = model.terms(q, dq)
    M0 = M if c.M0 == "nominal" else 2.0 / (c.m1 + c.m2) * np.eye(2)
    if fixed:
        s = fixed_tsm_surface(e, de, K1, K2, c.p, c.q, c.delta1)
        Fp = F.fixed_tsm_slope(e, c.p, c.delta1)
    else:
        s = fcfsm_surface(e, de, K1, K2, c.p, c.q, c.delta)
        Fp = F.f_p(e, c.p, c.delta)
    tau0 = M0 @ ddqd + cq + g
    tau1 = -K0 * F.sig(s, c.r) - M0 @ ((K1 * Fp + K2 * F.h_q(e, c.q)) * de)
    gamma = (c.m2 - c.m1) / (c.m2 + c.m1)
    b1 = 0.0 if fixed else c.b1
    u = (c.k + c.b0 + b1 * np.linalg.norm(q) + c.b2 * dq @ dq + gamma * np.linalg.norm(tau0 + tau1)) / (1 - gamma)
    tau2 = -s / (np.linalg.norm(s) + c.s0) * u
    return tau0 + tau1 + tau2, s


@pytest.mark.parametrize("M0", ["nominal", "scalar"])
@pytest.mark.parametrize("p", [0.2, 0.5, 0.8])
def test_fcfsmc_matches_equations(rng, nominal, M0, p):
    c = FCFSMC(p=p, M0=M0, K0=(2.0, 1.5), K1=(2.0, 3.0))
    for q, dq, qd, dqd, ddqd in states(rng):
        out = c.compute(0.0, q, dq, qd, dqd, ddqd)
        tau, s = fcfsmc_numpy(c, nominal, q, dq, qd, dqd, ddqd)
        assert out.tau == pytest.approx(tau, rel=1e-10, abs=1e-10)
        assert out.s == pytest.approx(s, rel=1e-12, abs=1e-12)
        assert out.parts.sum(axis=0) == pytest.approx(out.tau, rel=1e-12, abs=1e-12)


def test_fixed_tsmc_matches_eq70(rng, nominal):
    c = FixedTSMC(p=0.2)
    for q, dq, qd, dqd, ddqd in states(rng):
        # small errors, so that the linear zone |e| < delta1 is exercised too
        qd = q - rng.uniform(-0.02, 0.02, 2)
        out = c.compute(0.0, q, dq, qd, dqd, ddqd)
        tau, s = fcfsmc_numpy(c, nominal, q, dq, qd, dqd, ddqd, fixed=True)
        assert out.tau == pytest.approx(tau, rel=1e-10, abs=1e-10)


def test_sfsmc_matches_eq71(rng, nominal):
    c = SFSMC()
    for q, dq, qd, dqd, ddqd in states(rng):
        e, de = q - qd, dq - dqd
        M0, cq, g = nominal.terms(q, dq)
        s = de + c.K1 * F.sfsm(e, c.delta2) + c.K2 * F.sig(e, c.beta)
        eta = M0 @ (c.K1 * F.sfsm_slope(e, c.delta2) * de) + M0 @ (c.K2 * np.abs(e) ** (c.beta - 1) * de) - cq - g - M0 @ ddqd
        tau0 = -c.K3 * F.sig(s, c.v1) - c.K4 * F.sig(s, c.v2)
        gamma = (c.m2 - c.m1) / (c.m2 + c.m1)
        tau1 = -np.sign(s) * (c.b0 + c.b1 * dq @ dq + gamma * np.linalg.norm(tau0 - eta)) / (1 - gamma)
        out = c.compute(0.0, q, dq, qd, dqd, ddqd)
        assert out.tau == pytest.approx(-eta + tau0 + tau1, rel=1e-10, abs=1e-10)
        assert out.s == pytest.approx(s, rel=1e-12)


def test_nftsmc_matches_eq72(rng, nominal):
    c = NFTSMC()
    for q, dq, qd, dqd, ddqd in states(rng):
        e, de = q - qd, dq - dqd
        M0, cq, g = nominal.terms(q, dq)
        Minv = np.linalg.inv(M0)
        s3 = nftsm_surface(e, de, c.Gamma1, c.Gamma2)
        zeta = np.linalg.norm(Minv, 2) * (c.b0 + c.b1 * np.linalg.norm(q) + c.b2 * dq @ dq)
        F2 = -Minv @ (cq + g) - ddqd
        extra = (1 / c.Gamma2) * (1 + c.Gamma1 * np.abs(e) ** (c.Gamma1 - 1)) * F.sig(de, 2 - c.Gamma2)
        tau = -M0 @ (c.M2 * s3 + (zeta + c.M1) * s3 / np.linalg.norm(s3) + F2 + extra)
        assert c.compute(0.0, q, dq, qd, dqd, ddqd).tau == pytest.approx(tau, rel=1e-9, abs=1e-9)


def test_pd_gravity_sign(rng, nominal):
    q, dq, qd = np.array([1.0, 0.5]), np.array([0.1, -0.2]), np.array([0.8, 0.7])
    e, de = q - qd, dq
    stab = PDGravity().compute(0.0, q, dq, qd, np.zeros(2), np.zeros(2)).tau
    printed = PDGravity(sign="printed").compute(0.0, q, dq, qd, np.zeros(2), np.zeros(2)).tau
    G0 = nominal.gravity(q)
    kp, kd = np.array([200.0, 200.0]), np.array([100.0, 80.0])
    assert stab == pytest.approx(-kp * e - kd * de + G0)
    assert printed == pytest.approx(kp * e + kd * de + G0)


def test_unsmoothed_law_is_safe_on_the_surface():
    c = FCFSMC(s0=0.0)
    q = np.array([1.0, 1.2])
    out = c.compute(0.0, q, np.zeros(2), q, np.zeros(2), np.zeros(2))  # e = ė = 0 gives s = 0
    assert np.all(np.isfinite(out.tau)) and np.all(out.parts[2] == 0.0)
    assert not c.is_continuous and FCFSMC().is_continuous


def test_realtime_controller_reuses_buffers_and_agrees():
    c = FCFSMC()
    rt = c.realtime()
    args = (0.1, [1.0, 1.5], [0.1, 0.0], [0.2, 2.0], [0.0, 0.0], [4.2, -3.0])
    first = rt(*args)
    assert first is rt(*args)
    assert first == pytest.approx(c.compute(*args).tau)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: FCFSMC(p=1.2), "p must satisfy 0 < p < 1 (eq. 15), got 1.2"),
        (lambda: FCFSMC(q=0.9), "q must satisfy q > 1 (eq. 19), got 0.9"),
        (lambda: FCFSMC(delta=0.0), "delta must satisfy 0 < delta <= 1 (eq. 15), got 0"),
        (lambda: FCFSMC(r=1.0), "r must satisfy r > 1 (eq. 32), got 1"),
        (lambda: FCFSMC(k=0.0), "k must satisfy k > 0 (eq. 34), got 0"),
        (lambda: FCFSMC(m1=0.3, m2=0.2), "m1 and m2 must satisfy 0 < m1 < m2 (eq. 36)"),
        (lambda: FCFSMC(m1=-0.1), "m1 must satisfy m1 > 0 (eq. 36)"),
        (lambda: FCFSMC(K0=-1.0), "K0 must be positive definite"),
        (lambda: FCFSMC(K1=(1.0, 2.0, 3.0)), "K1 must have 2 diagonal entries"),
        (lambda: FCFSMC(s0=-1e-3), "s0 must satisfy s0 >= 0 (eq. 67)"),
        (lambda: FCFSMC(M0="identity"), "M0 must be one of 'nominal', 'scalar'"),
        (lambda: FCFSMC(b2=-1.0), "b2 must satisfy b2 >= 0 (eq. 34)"),
        (lambda: FixedTSMC(delta1=1.5), "delta1 must satisfy 0 < delta1 <= 1 (eq. 26)"),
        (lambda: SFSMC(delta2=0.5), "delta2 must satisfy 0 < delta2 < 0.367879 (eq. 28)"),
        (lambda: SFSMC(v2=1.5), "v2 must satisfy 0 < v2 < 1 (eq. 71)"),
        (lambda: SFSMC(switching="tanh"), "switching must be one of 'sign', 'boundary-layer'"),
        (lambda: NFTSMC(Gamma2=2.5), "Gamma2 must satisfy 1 < Gamma2 < 2"),
        (lambda: PDGravity(kp=0.0), "kp must be positive definite"),
    ],
)
def test_validation_errors_name_parameter_constraint_and_equation(build, message):
    with pytest.raises(ValueError) as info:
        build()
    assert message in str(info.value)


def test_diagonal_gains_are_used_per_joint(rng, nominal):
    c = FCFSMC(K0=(1.0, 3.0), K1=(2.0, 4.0), K2=(0.5, 2.5))
    for q, dq, qd, dqd, ddqd in states(rng, 5):
        e, de = q - qd, dq - dqd
        s = de + np.array([2.0, 4.0]) * F.s_p(e, 0.5, 0.01) + np.array([0.5, 2.5]) * F.s_q(e, 1.5)
        assert c.compute(0.0, q, dq, qd, dqd, ddqd).s == pytest.approx(s)
    with pytest.raises(ParameterError):
        FCFSMC(K2=np.array([[1.0, 0.5], [0.5, 1.0]]))


def test_pd_gravity_defaults_are_per_joint_on_any_arm():
    """Section 5's diagonals on two joints; Section 5's first-joint gains on every joint of another
    arm (a 7-joint compare used to fail on the 2-entry defaults); a wrong length given is refused."""
    two = PDGravity()
    assert two.gain_values()["kp"].tolist() == [200.0, 200.0] and two.gain_values()["kd"].tolist() == [100.0, 80.0]
    seven = PDGravity(model=_seven_joint_model())
    assert seven.gain_values()["kp"].tolist() == [200.0] * 7 and seven.gain_values()["kd"].tolist() == [100.0] * 7
    with pytest.raises(ParameterError, match="kp"):
        PDGravity(kp=(200.0, 200.0), model=_seven_joint_model())


@plant_kernel
def _unit_terms(par, q, dq, M, cq, g, work):
    for i in range(q.shape[0]):
        for j in range(q.shape[0]):
            M[i, j] = 1.0 if i == j else 0.0
        cq[i] = 0.0
        g[i] = 0.0


def _seven_joint_model():
    return UserPlant(_unit_terms, n=7)


def _range_cases():
    from fxsmc.controllers import CONTROLLERS

    for law, cls in CONTROLLERS.items():
        for name, rng in cls.ranges.items():
            yield pytest.param(cls, name, rng, id=f"{law}-{name}")


@pytest.mark.parametrize("cls, name, rng", list(_range_cases()))
def test_declared_ranges_are_what_the_law_validates(cls, name, rng):
    """Each law's ``ranges`` (read by the tuner) against its constructor: the default lies inside,
    a value at an open bound or beyond a bound is refused with a message naming the parameter."""
    default = getattr(cls(), name)
    assert np.all([rng.contains(float(v)) for v in np.ravel(default)])
    outside = []
    for bound, is_open, step in ((rng.low, rng.low_open, -1.0), (rng.high, rng.high_open, 1.0)):
        if np.isfinite(bound):
            outside.append(bound + step * max(1e-3, 1e-3 * abs(bound)))
            if is_open:
                outside.append(bound)
    assert outside
    for value in outside:
        with pytest.raises(ParameterError, match=name):
            cls(**{name: value})


def test_the_tuner_reads_the_laws_ranges():
    from fxsmc.controllers import CONTROLLERS
    from fxsmc.tune.space import SPACES

    for law, cls in CONTROLLERS.items():  # a law's search ranges are its own, inside what it validates
        assert (law in SPACES) == bool(cls.search), law
        for name, dim in cls.search.items():
            domain, used = SPACES[law][name]
            assert domain is cls.ranges[name] and used == dim, (law, name)
            assert dim.low < dim.high and domain.contains(dim.low) and domain.contains(dim.high), (law, name)
