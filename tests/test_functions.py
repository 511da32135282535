"""Properties of the paper's nonlinear functions, eqs. (1), (15)-(20), (26), (28)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from fxsmc import functions as F
from fxsmc._validation import ParameterError

ps = st.floats(0.05, 0.95)
deltas = st.floats(1e-3, 1.0)


@settings(max_examples=200, deadline=None)
@given(p=ps, delta=deltas)
def test_s_p_continuous_in_value_slope_and_curvature_at_delta(p, delta):
    eps = 1e-9 * delta
    for x0 in (delta, -delta):
        inside, outside = x0 - math.copysign(eps, x0), x0 + math.copysign(eps, x0)
        assert F.s_p(inside, p, delta) == pytest.approx(F.s_p(outside, p, delta), rel=1e-6)
        assert F.f_p(inside, p, delta) == pytest.approx(F.f_p(outside, p, delta), rel=1e-6)
        assert F.g_p(inside, p, delta) == pytest.approx(F.g_p(outside, p, delta), rel=1e-5)


@settings(max_examples=200, deadline=None)
@given(p=ps, delta=deltas, x=st.floats(-3.0, 3.0))
def test_s_p_is_odd_and_slopes_even_odd(p, delta, x):
    assert F.s_p(-x, p, delta) == -F.s_p(x, p, delta)
    assert F.f_p(-x, p, delta) == F.f_p(x, p, delta)
    assert F.g_p(-x, p, delta) == -F.g_p(x, p, delta)


@settings(max_examples=200, deadline=None)
@given(p=ps, delta=deltas, u=st.floats(1.0, 50.0))
def test_s_p_equals_sig_p_outside_delta(p, delta, u):
    x = delta * u
    assert F.s_p(x, p, delta) == pytest.approx(F.sig(x, p), rel=1e-12)
    assert F.s_p(-x, p, delta) == pytest.approx(F.sig(-x, p), rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(p=ps, delta=st.floats(0.01, 1.0), u=st.floats(0.05, 3.0))
def test_slopes_match_numerical_derivatives(p, delta, u):
    x = delta * u
    if abs(u - 1.0) < 0.02:  # the central difference straddles the joint at delta
        return
    h = 1e-6 * delta
    num_f = (F.s_p(x + h, p, delta) - F.s_p(x - h, p, delta)) / (2 * h)
    num_g = (F.f_p(x + h, p, delta) - F.f_p(x - h, p, delta)) / (2 * h)
    assert F.f_p(x, p, delta) == pytest.approx(num_f, rel=1e-5)
    assert F.g_p(x, p, delta) == pytest.approx(num_g, rel=1e-4, abs=1e-6 * abs(F.g_p(x, p, delta)) + 1e-8)


def test_coefficients_of_eq16_at_table1():
    l1, l2, l3 = F.sp_coefficients(0.5, 0.01)
    assert (l1, l2, l3) == pytest.approx((1.875 * 10.0, -1.25 * 1000.0, 0.375 * 1e5))
    # slope at the origin is l1; Section 3.2 says it is about twice the Fixed TSM slope delta^(p-1)
    assert F.f_p(0.0, 0.5, 0.01) / F.fixed_tsm_slope(0.0, 0.5, 0.01) == pytest.approx(1.875)


def test_exact_at_zero_no_nan():
    x = np.array([0.0, -0.0, 1e-300, -1e-300])
    for values in (F.s_p(x, 0.5, 0.01), F.f_p(x, 0.5, 0.01), F.g_p(x, 0.5, 0.01), F.s_q(x, 1.5), F.h_q(x, 1.5),
                   F.sig(x, 0.2), F.fixed_tsm(x, 0.2, 0.01), F.fixed_tsm_slope(x, 0.2, 0.01), F.sfsm(x, 0.3),
                   F.sfsm_slope(x, 0.3)):
        assert np.all(np.isfinite(values))
    assert F.s_p(0.0, 0.5, 0.01) == 0.0 and F.g_p(0.0, 0.5, 0.01) == 0.0 and F.h_q(0.0, 1.5) == 0.0


def test_scalar_in_scalar_out_array_in_array_out():
    assert isinstance(F.s_p(0.3, 0.5, 0.01), float)
    out = F.s_p(np.linspace(-1, 1, 7).reshape(7, 1), 0.5, 0.01)
    assert out.shape == (7, 1)


@settings(max_examples=100, deadline=None)
@given(q=st.floats(1.05, 3.0), x=st.floats(-3.0, 3.0))
def test_s_q_and_its_slope(q, x):
    assert F.s_q(x, q) == pytest.approx(math.copysign(abs(x) ** q, x) if x else 0.0)
    h = 1e-6
    if abs(x) > 1e-3:
        assert F.h_q(x, q) == pytest.approx((F.s_q(x + h, q) - F.s_q(x - h, q)) / (2 * h), rel=1e-5)


@settings(max_examples=100, deadline=None)
@given(p=ps, delta1=st.floats(1e-3, 1.0))
def test_fixed_tsm_continuous_but_slope_jumps_by_one_over_p(p, delta1):
    eps = 1e-10 * delta1
    assert F.fixed_tsm(delta1 - eps, p, delta1) == pytest.approx(F.fixed_tsm(delta1 + eps, p, delta1), rel=1e-8)
    ratio = F.fixed_tsm_slope(delta1 - eps, p, delta1) / F.fixed_tsm_slope(delta1 + eps, p, delta1)
    assert ratio == pytest.approx(1.0 / p, rel=1e-6)  # paper-notes item 5


def test_sfsm_corrected_values_of_notes_item1():
    d2 = 0.3
    eps = 1e-10
    assert F.sfsm(d2 - eps, d2) == pytest.approx(0.43051, abs=1e-5)
    assert F.sfsm(d2 + eps, d2) == pytest.approx(0.43051, abs=1e-5)
    assert F.sfsm_slope(d2 - eps, d2) == pytest.approx(1.00453, abs=1e-5)
    assert F.sfsm_slope(d2 + eps, d2) == pytest.approx(1.00453, abs=1e-5)
    a, b = F.sfsm_coefficients(d2)
    assert a > 0 and F.sfsm_slope(0.0, d2) == pytest.approx(b)


@settings(max_examples=100, deadline=None)
@given(d2=st.floats(0.01, 0.36), x=st.floats(-2.0, 2.0))
def test_sfsm_odd_continuous_and_slope_matches(d2, x):
    assert F.sfsm(-x, d2) == pytest.approx(-F.sfsm(x, d2), abs=1e-15)
    eps = 1e-10
    assert F.sfsm(d2 - eps, d2) == pytest.approx(F.sfsm(d2 + eps, d2), rel=1e-7)
    assert F.sfsm_slope(d2 - eps, d2) == pytest.approx(F.sfsm_slope(d2 + eps, d2), rel=1e-6)
    h = 1e-7
    if abs(abs(x) - d2) > 1e-3 and abs(x) > 1e-3:
        assert F.sfsm_slope(x, d2) == pytest.approx((F.sfsm(x + h, d2) - F.sfsm(x - h, d2)) / (2 * h), rel=1e-5)


def test_sfsm_as_printed_is_discontinuous():
    assert F.sfsm(0.0, 0.3, form="printed") != 0.0
    assert abs(F.sfsm(0.3 - 1e-12, 0.3, form="printed") - F.sfsm(0.3, 0.3, form="printed")) > 0.1


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: F.s_p(1.0, 1.2, 0.01), "p must satisfy 0 < p < 1 (eq. 15), got 1.2"),
        (lambda: F.s_p(1.0, 0.5, 0.0), "delta must satisfy 0 < delta <= 1 (eq. 15), got 0"),
        (lambda: F.f_p(1.0, 0.5, 1.5), "delta must satisfy 0 < delta <= 1 (eq. 15), got 1.5"),
        (lambda: F.s_q(1.0, 1.0), "q must satisfy q > 1 (eq. 19), got 1"),
        (lambda: F.sfsm(1.0, 0.5), "delta2 must satisfy 0 < delta2 < 0.367879 (eq. 28), got 0.5"),
        (lambda: F.fixed_tsm(1.0, 0.5, 2.0), "delta1 must satisfy 0 < delta1 <= 1 (eq. 26), got 2"),
        (lambda: F.sig(1.0, -1.0), "alpha must satisfy alpha > 0 (eq. 1), got -1"),
        (lambda: F.s_p(1.0, float("nan"), 0.01), "p must be finite"),
    ],
)
def test_validation_messages(call, message):
    with pytest.raises(ParameterError) as info:
        call()
    assert message in str(info.value)


@njit(error_model="numpy")
def _sqrt_all(x, out):
    for i in range(x.size):
        out[i] = F._sqrt(x[i])


def test_sqrt_intrinsic_is_libm_sqrt_bit_for_bit():
    """functions._sqrt (LLVM's llvm.sqrt.f64, which LLVM may speculate) against NumPy's sqrt over
    600 decades, the subnormals, both zeros, inf, nan and a negative: the same bits, nan below 0."""
    rng = np.random.default_rng(0)
    x = rng.random(20000) * 10.0 ** rng.integers(-300, 300, 20000)
    x = np.concatenate([x, [0.0, -0.0, 5e-324, 2.2250738585072014e-308, np.inf, np.nan, -1.0, -np.inf]])
    out = np.empty_like(x)
    _sqrt_all(x, out)
    with np.errstate(invalid="ignore"):
        expected = np.sqrt(x)
    assert np.array_equal(out.view(np.int64)[:-3], expected.view(np.int64)[:-3])
    assert np.isnan(out[-3:]).all()  # nan, -1, -inf
