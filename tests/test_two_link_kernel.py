"""The one body of eq. (68): the scalar kernels, their array wrappers, and the C traced from them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxsmc import TwoLinkArm
from fxsmc._jit import jit
from fxsmc.plants.two_link_kernel import two_link_accel, two_link_forward, two_link_scalars, two_link_terms


@jit
def _wrappers(par, q, dq, f):
    M, cq, g, ddq = np.zeros((2, 2)), np.zeros(2), np.zeros(2), np.full(2, np.nan)
    two_link_terms(par, q, dq, M, cq, g)
    ok = two_link_forward(par, q, dq, f, ddq)
    return M, cq, g, ok, ddq


@jit
def _scalars(par, q, dq, f):
    trig = math.cos(q[0]), math.sin(q[1]), math.cos(q[1]), math.cos(q[0] + q[1])
    s = two_link_scalars(par[0], par[1], par[2], par[3], par[4], par[5], par[6], trig[0], trig[1], trig[2], trig[3],
                         dq[0], dq[1])
    a = two_link_accel(par[0], par[1], par[2], par[3], par[4], par[5], par[6], trig[0], trig[1], trig[2], trig[3],
                       dq[0], dq[1], f[0], f[1])
    return s, a


def states(rng, k=200):
    return rng.uniform(-4, 4, (k, 2)), rng.uniform(-5, 5, (k, 2)), rng.normal(0, 30, (k, 2))


@pytest.mark.parametrize("arm", [TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()], ids=["true", "nominal"])
def test_wrappers_are_the_scalar_kernels_bitwise(arm, rng):
    par = arm.params()
    for q, dq, f in zip(*states(rng)):
        M, cq, g, ok, ddq = _wrappers(par, q, dq, f)
        (m11, m12, m22, cq1, cq2, g1, g2), (ok_s, a1, a2) = _scalars(par, q, dq, f)
        assert M.tolist() == [[m11, m12], [m12, m22]] and cq.tolist() == [cq1, cq2] and g.tolist() == [g1, g2]
        assert ok and ok_s and ddq.tolist() == [a1, a2]


def test_accel_solves_the_scalars_system(rng):
    """q̈ of two_link_accel satisfies M q̈ = f - C q̇ - G with the entries of two_link_scalars."""
    par = TwoLinkArm.paper_true().params()
    for q, dq, f in zip(*states(rng)):
        (m11, m12, m22, cq1, cq2, g1, g2), (ok, a1, a2) = _scalars(par, q, dq, f)
        M, r = np.array([[m11, m12], [m12, m22]]), np.array([f[0] - cq1 - g1, f[1] - cq2 - g2])
        assert ok and M @ [a1, a2] == pytest.approx(r, rel=1e-12, abs=1e-12 * np.abs(r).max())


def test_forward_refuses_an_indefinite_mass_matrix_and_leaves_ddq():
    par = TwoLinkArm.paper_true().params().copy()
    par[4] = -50.0  # I1 < 0: M11 < 0 < M22, det M < 0 at q2 = 0
    _, _, _, ok, ddq = _wrappers(par, np.zeros(2), np.zeros(2), np.ones(2))
    assert not ok and np.isnan(ddq).all()
    _, (ok_s, a1, a2) = _scalars(par, np.zeros(2), np.zeros(2), np.ones(2))
    assert not ok_s and (a1, a2) == (0.0, 0.0)
