"""Identities of the two-link model of eq. (68)."""

import numpy as np
import pytest

from fxsmc import TwoLinkArm
from fxsmc._validation import ParameterError


def random_states(rng, k=50):
    return rng.uniform(-np.pi, np.pi, (k, 2)), rng.uniform(-3, 3, (k, 2))


def test_mass_matrix_symmetric_positive_definite(arm, rng):
    for q, _ in zip(*random_states(rng)):
        M = arm.mass_matrix(q)
        assert np.allclose(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_forward_then_inverse_dynamics_is_identity(arm, rng):
    qs, dqs = random_states(rng)
    for q, dq in zip(qs, dqs):
        tau = rng.normal(0, 20, 2)
        tau_d = rng.normal(0, 1, 2)
        ddq = arm.forward_dynamics(q, dq, tau, tau_d)
        M, cq, g = arm.terms(q, dq)
        assert M @ ddq + cq + g == pytest.approx(tau + tau_d, abs=1e-10)


def test_printed_C_matrix_gives_the_coriolis_vector(arm, rng):
    qs, dqs = random_states(rng)
    for q, dq in zip(qs, dqs):
        assert arm.coriolis_matrix(q, dq) @ dq == pytest.approx(arm.coriolis(q, dq), abs=1e-12)


def test_coriolis_vector_matches_lagrangian_from_M(arm, rng):
    """C(q, q̇) q̇ = Ṁ q̇ - ½ ∂(q̇ᵀ M q̇)/∂q, with derivatives of M(q) taken numerically:
    an independent check that eq. (68)'s C and M belong to the same Lagrangian (paper-notes item 9)."""
    h = 1e-6
    qs, dqs = random_states(rng, 20)
    for q, dq in zip(qs, dqs):
        dM = [(arm.mass_matrix(q + h * np.eye(2)[j]) - arm.mass_matrix(q - h * np.eye(2)[j])) / (2 * h) for j in range(2)]
        Mdot = dM[0] * dq[0] + dM[1] * dq[1]
        grad = np.array([0.5 * dq @ dM[j] @ dq for j in range(2)])
        assert Mdot @ dq - grad == pytest.approx(arm.coriolis(q, dq), abs=1e-6)


def test_gravity_is_the_gradient_of_potential_energy(arm, rng):
    def potential(q):
        y1 = arm.l1 * np.sin(q[0])
        y2 = y1 + arm.l2 * np.sin(q[0] + q[1])
        return arm.g * ((arm.m1 + arm.m2) * y1 + arm.m2 * (y2 - y1))

    h = 1e-6
    for q in rng.uniform(-np.pi, np.pi, (20, 2)):
        # P = (m1 + m2) g l1 sin q1 + m2 g l2 sin(q1 + q2) gives G of eq. (68)
        grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(2)]
        assert arm.gravity(q) == pytest.approx(grad, abs=1e-6)


def test_nominal_is_1_2_times_true(arm, nominal, rng):
    assert nominal.params() == pytest.approx(arm.scaled(1.2).params(), rel=1e-15)
    qs, dqs = random_states(rng, 10)
    for q, dq in zip(qs, dqs):
        for a, b in zip(nominal.terms(q, dq), arm.terms(q, dq)):
            assert a == pytest.approx(1.2 * b, rel=1e-12, abs=1e-12)


def test_inverse_mass_eigenvalues_span_table1_bounds(arm):
    lo, hi = arm.inverse_mass_eigenvalue_range()
    assert lo == pytest.approx(0.0889, abs=1e-4)
    assert hi == pytest.approx(0.197, abs=1e-3)
    assert 0.09 > lo * 0.99 and hi < 0.2  # Table 1's m1 = 0.09, m2 = 0.2 (paper-notes item 6)


@pytest.mark.parametrize("kw, msg", [({"l1": 0.0}, "l1 must satisfy l1 > 0 (eq. 68)"), ({"I2": -1.0}, "I2 must satisfy I2 >= 0")])
def test_invalid_parameters(kw, msg):
    with pytest.raises(ParameterError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        TwoLinkArm(**kw)
