"""The code paths that run: the closed-form two-link dynamics against a general solve, the
n > 2 linear algebra against NumPy, and the order conditions of every Runge-Kutta tableau."""

from fractions import Fraction

import numpy as np
import pytest

from fxsmc import TwoLinkArm
from fxsmc._jit import jit
from fxsmc._linalg import min_eigenvalue_sym, solve_spd
from fxsmc.simulation import tableaus
from fxsmc.simulation.tableaus import DOPRI5_A, DOPRI5_C, DOPRI5_D, DOPRI5_E


def test_closed_form_forward_dynamics_equals_a_solve_of_M_Cq_G(rng):
    for arm in (TwoLinkArm.paper_true(), TwoLinkArm.cobot_true(), TwoLinkArm(l1=0.3, m2=4.0, I1=0.0, I2=0.01)):
        for _ in range(200):
            q, dq, tau = rng.uniform(-4, 4, 2), rng.uniform(-6, 6, 2), rng.uniform(-50, 50, 2)
            M, cq, g = arm.terms(q, dq)
            expected = np.linalg.solve(M, tau - cq - g)
            assert arm.forward_dynamics(q, dq, tau) == pytest.approx(expected, rel=1e-11, abs=1e-12)


@jit
def _solve(A, b):
    n = b.shape[0]
    out = np.zeros(n)
    ok = solve_spd(A, b, out, np.zeros((n, n)))
    return ok, out


@jit
def _lam_min(A):
    return min_eigenvalue_sym(A, np.zeros_like(A))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 12])
def test_spd_solve_and_smallest_eigenvalue_agree_with_numpy(rng, n):
    for _ in range(20):
        B = rng.normal(size=(n, n))
        A = B @ B.T + 0.1 * np.eye(n)
        b = rng.normal(size=n)
        ok, x = _solve(A, b)
        assert ok
        assert x == pytest.approx(np.linalg.solve(A, b), rel=1e-9, abs=1e-10)
        assert _lam_min(A) == pytest.approx(np.linalg.eigvalsh(A)[0], rel=1e-9, abs=1e-12)


def test_spd_solve_reports_an_indefinite_matrix():
    assert not _solve(np.diag([1.0, -1.0, 2.0]), np.ones(3))[0]
    assert not _solve(np.array([[1.0, 2.0], [2.0, 1.0]]), np.ones(2))[0]


def _order_conditions(b, A, c):
    """Residuals of the Runge-Kutta order conditions up to order 5 (Butcher's 17 trees)."""
    Ac = A @ c
    Ac2 = A @ c**2
    AAc = A @ Ac
    conds = {
        1: [b.sum() - 1],
        2: [b @ c - 1 / 2],
        3: [b @ c**2 - 1 / 3, b @ Ac - 1 / 6],
        4: [b @ c**3 - 1 / 4, b @ (c * Ac) - 1 / 8, b @ Ac2 - 1 / 12, b @ AAc - 1 / 24],
        5: [b @ c**4 - 1 / 5, b @ (c**2 * Ac) - 1 / 10, b @ (Ac * Ac) - 1 / 20, b @ (c * Ac2) - 1 / 15,
            b @ (c * AAc) - 1 / 30, b @ (A @ c**3) - 1 / 20, b @ (A @ (c * Ac)) - 1 / 40, b @ (A @ Ac2) - 1 / 60,
            b @ (A @ AAc) - 1 / 120],
    }
    return conds


def test_dopri5_tableau_satisfies_its_order_conditions():
    A = np.zeros((7, 7))
    A[:, :6] = DOPRI5_A
    c = DOPRI5_C
    assert A.sum(axis=1) == pytest.approx(c, abs=1e-15)  # row-sum condition
    b5 = A[6]  # first same as last: the 5th-order weights are the last stage's row
    b4 = b5 - DOPRI5_E  # the embedded solution
    for order, residuals in _order_conditions(b5, A, c).items():
        assert np.abs(residuals).max() < 1e-14, f"5th-order weights fail order {order}"
    for order, residuals in _order_conditions(b4, A, c).items():
        if order <= 4:
            assert np.abs(residuals).max() < 1e-14, f"embedded weights fail order {order}"
    assert np.abs(_order_conditions(b4, A, c)[5]).max() > 1e-6  # and it really is only 4th order
    # the dense output is exact at both ends of a step: Σ d_i = 0 (no correction at θ = 0, 1)
    assert abs(sum(Fraction(x).limit_denominator(10**12) for x in DOPRI5_D)) < Fraction(1, 10**9)


@pytest.mark.parametrize("name, c, A, b, order", tableaus.FIXED, ids=[row[0] for row in tableaus.FIXED])
def test_fixed_step_tableaus_satisfy_their_order_conditions(name, c, A, b, order):
    """The tableaus the fixed-step loop runs (simulation/tableaus.py): every condition up to their
    order holds, and the next order fails (they are no better than stated)."""
    assert A.sum(axis=1) == pytest.approx(c, abs=1e-15)
    assert np.all(np.triu(A) == 0.0)  # explicit
    conditions = _order_conditions(b, A, c)
    for k in range(1, order + 1):
        assert np.abs(conditions[k]).max() < 1e-15, f"{name} fails order {k}"
    assert np.abs(conditions[order + 1]).max() > 1e-3


_FIXED_WITH_DENOMINATOR = (("euler", tableaus.EULER_C, tableaus.EULER_A, tableaus.EULER_B, tableaus.EULER_B_DENOMINATOR),
                           ("rk4", tableaus.RK4_C, tableaus.RK4_A, tableaus.RK4_B, tableaus.RK4_B_DENOMINATOR))


@pytest.mark.parametrize("name, c, A, B, den", _FIXED_WITH_DENOMINATOR, ids=[row[0] for row in _FIXED_WITH_DENOMINATOR])
@pytest.mark.parametrize("rows", [2, 3])
def test_generated_step_is_bitwise_the_loop_over_its_tableau(name, c, A, B, den, rows, rng):
    """The loop's RK step is source generated from the tableau (simulation/_stages.py): run as plain
    Python on a nonlinear right-hand side, it gives bitwise what a loop over the tableau's arrays
    gives (the same coefficients, stage times and order of operations), over 2 or 3 state rows."""
    from types import SimpleNamespace

    from fxsmc.simulation._stages import step_source

    n, stages = 3, len(c)

    def slopes(sys_, t, xs, tau_in, lag, k_out, ws):  # any smooth field of (t, x) with coupled rows
        for a in range(rows):
            for i in range(n):
                k_out[a, i] = np.sin(xs[(a + 1) % rows, i] * (1.0 + t)) - 0.3 * xs[a, (i + 1) % n] + tau_in[i]
        return True

    namespace = {"slopes": slopes}
    exec(step_source("step", c, A, B, den, rows), namespace)
    x0, tau_in, t, dt = rng.uniform(-2, 2, (rows, n)), rng.uniform(-1, 1, n), 0.3, 1e-2

    x = x0.copy()
    ws = SimpleNamespace(K=np.zeros((stages, rows, n)), stage=np.zeros((rows, n)))
    assert namespace["step"](None, t, dt, x, tau_in, 0.0, ws)

    K, xs, ref = np.zeros((stages, rows, n)), np.zeros((rows, n)), x0.copy()
    for s in range(stages):
        if s == 0:
            slopes(None, t, ref, tau_in, 0.0, K[0], None)
            continue
        for a in range(rows):
            for i in range(n):
                acc = ref[a, i]
                for m in range(s):
                    if A[s, m] != 0.0:
                        acc += (A[s, m] * dt) * K[m, a, i]
                xs[a, i] = acc
        slopes(None, t + c[s] * dt, xs, tau_in, 0.0, K[s], None)
    h = dt / den
    for a in range(rows):
        for i in range(n):
            acc = B[0] * K[0, a, i]
            for m in range(1, stages):
                acc += B[m] * K[m, a, i]
            ref[a, i] += h * acc
    assert x.tobytes() == ref.tobytes()
    assert not np.array_equal(x, x0)
