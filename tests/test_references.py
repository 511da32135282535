"""References for n joints: exact derivatives of the sine and the quintic, the table's spline."""

import numpy as np
import pytest

from fxsmc import ParameterError
from fxsmc.references import quintic_reference, sine_reference, table_reference


def _numeric_derivatives(ref, t, h=1e-5):
    y = [ref.evaluate(t + k * h)[0] for k in (-1, 0, 1)]
    return (y[2] - y[0]) / (2 * h), (y[2] - 2 * y[1] + y[0]) / h**2


@pytest.mark.parametrize("t", [0.0, 0.37, 1.2, 2.9])
def test_sine_and_quintic_derivatives_are_exact(t):
    for ref in (sine_reference([0.1, -0.2, 0.3], [0.3, 0.2, 0.1], [1.0, 2.0, 3.0], [0.0, 0.5, 1.0]),
                quintic_reference([0.0, 1.0, -1.0], [1.0, -1.0, 0.5], 3.0)):
        _, dy, ddy = ref.evaluate(t)
        d1, d2 = _numeric_derivatives(ref, t)
        assert dy == pytest.approx(d1, rel=1e-6, abs=1e-7)
        assert ddy == pytest.approx(d2, rel=1e-3, abs=1e-3)


def test_quintic_goes_rest_to_rest_and_holds():
    ref = quintic_reference([0.0, 2.0], [1.0, -2.0], 2.0)
    for t, y in ((0.0, [0.0, 2.0]), (1.0, [0.5, 0.0]), (2.0, [1.0, -2.0]), (5.0, [1.0, -2.0])):
        assert ref.evaluate(t)[0] == pytest.approx(y)
    for t in (0.0, 2.0, 5.0, -1.0):
        assert ref.evaluate(t)[1] == pytest.approx([0.0, 0.0]) and ref.evaluate(t)[2] == pytest.approx([0.0, 0.0])


def test_table_reference_recovers_a_smooth_motion(tmp_path):
    t = np.linspace(0.0, 2.0, 201)
    y = np.column_stack([np.sin(t), 0.5 * t**2])
    path = tmp_path / "ref.csv"
    path.write_text("t,q1,q2\n" + "\n".join(f"{a},{b},{c}" for a, b, c in zip(t, *y.T)))
    ref = table_reference(path, 2, smoothing=1e-10)
    q, dq, ddq = ref.evaluate(1.0)
    assert q == pytest.approx([np.sin(1.0), 0.5], abs=1e-6)
    assert dq == pytest.approx([np.cos(1.0), 1.0], abs=1e-3)
    assert ddq == pytest.approx([-np.sin(1.0), 1.0], abs=2e-2)


def test_bad_references_name_the_argument(tmp_path):
    with pytest.raises(ParameterError, match="amplitude must have 2 entries"):
        sine_reference([0, 0], [1], [1, 1])
    with pytest.raises(ParameterError, match="duration must be"):
        quintic_reference([0], [1], 0.0)
    with pytest.raises(ParameterError, match="not found"):
        table_reference(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1\n0,1\n0,2\n1,3\n2,4\n3,5\n")
    with pytest.raises(ParameterError, match="strictly increasing"):
        table_reference(bad)
