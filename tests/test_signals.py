"""References and disturbances: exact derivatives of the series forms, tabulated user signals."""

import math

import numpy as np
import pytest

from fxsmc import FCFSMC, TwoLinkArm, experiment_reference, paper_disturbance, paper_reference, simulate
from fxsmc.signals import QuinticSignal, TabulatedSignal, ZeroSignal


@pytest.mark.parametrize("signal", [paper_reference(), experiment_reference(), paper_disturbance("200")])
def test_series_derivatives_match_finite_differences(signal):
    h = 1e-6
    for t in (0.0, 0.3, 1.7, 4.2):
        y, dy, ddy = signal.evaluate(t)
        yp, dyp, _ = signal.evaluate(t + h)
        ym, dym, _ = signal.evaluate(t - h)
        assert dy == pytest.approx((yp - ym) / (2 * h), rel=1e-6, abs=1e-6)
        assert ddy == pytest.approx((dyp - dym) / (2 * h), rel=1e-5, abs=1e-4)


@pytest.mark.parametrize("signal", [
    paper_reference(), experiment_reference(), paper_disturbance("200"), ZeroSignal(3),
    QuinticSignal((0.1, -0.4), (1.0, 0.5), duration=2.0, t0=0.5),
    TabulatedSignal.from_samples(np.linspace(0, 2, 41), np.sin(np.linspace(0, 2, 41))),
], ids=["paper", "experiment", "disturbance", "zero", "quintic", "table"])
def test_sample_is_evaluate_at_each_time(signal):
    times = np.concatenate([np.linspace(-0.5, 5.0, 23), [1e-300, 7.25]])  # before, inside and after each form
    y, dy, ddy = signal.sample(times)
    assert y.shape == dy.shape == ddy.shape == (times.size, signal.n)
    for k, t in enumerate(times):
        for got, want in zip((y[k], dy[k], ddy[k]), signal.evaluate(t)):
            assert np.array_equal(got, want)  # the same compiled evaluator: bitwise


def test_paper_reference_and_disturbance_values():
    y, dy, _ = paper_reference().evaluate(0.0)
    assert y == pytest.approx([0.2, 2.0]) and dy == pytest.approx([0.0, 0.0])  # paper-notes item 4
    t = 0.123
    d = paper_disturbance().evaluate(t)[0]
    w = 200 * math.pi
    assert d == pytest.approx([2 * math.sin(t) + 0.5 * math.sin(w * t), math.cos(2 * t) + 0.5 * math.sin(w * t)])
    e = experiment_reference().evaluate(2.0)[0]
    assert e == pytest.approx([math.pi / 4 * math.sin(1.1), 1.2 - math.exp(-0.2)])


def test_tabulated_signal_from_callable_reproduces_the_series_run():
    ref = paper_reference()
    table = TabulatedSignal.from_callable(ref.evaluate, t_final=0.5, h=1e-4)
    for t in (0.0, 0.01234, 0.3):
        for a, b in zip(table.evaluate(t), ref.evaluate(t)):
            assert a == pytest.approx(b, rel=1e-5, abs=1e-5)
    arm = TwoLinkArm.paper_true()
    a = simulate(arm, FCFSMC(), ref, q0=[1.0, 1.5], t_final=0.5, dt=1e-4)
    b = simulate(arm, FCFSMC(), table, q0=[1.0, 1.5], t_final=0.5, dt=1e-4)
    assert b.q[-1] == pytest.approx(a.q[-1], abs=1e-5)


def test_tabulated_from_samples_uses_a_spline_for_derivatives():
    t = np.linspace(0, 2, 201)
    sig = TabulatedSignal.from_samples(t, np.sin(t))
    y, dy, ddy = sig.evaluate(1.0)
    assert y[0] == pytest.approx(math.sin(1.0), abs=1e-6)
    assert dy[0] == pytest.approx(math.cos(1.0), abs=1e-4)
    assert ddy[0] == pytest.approx(-math.sin(1.0), abs=1e-2)
    with pytest.raises(ValueError, match="strictly increasing"):
        TabulatedSignal.from_samples([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
