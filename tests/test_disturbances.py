"""Disturbances for any number of joints ([disturbance] constant, sine, table) and the table
reader's checks (shared with [reference] type = "table")."""

import math

import numpy as np
import pytest

from fxsmc import ParameterError, simulate
from fxsmc.disturbances import constant_disturbance, sine_disturbance, table_disturbance
from fxsmc.references import MAX_TABLE_SAMPLES, table_reference
from fxsmc.scenario import ScenarioError, build

Q0 = [0.4, -0.3]


def _at_rest_under_gravity(disturbance: dict) -> np.ndarray:
    """The two-link arm released at rest at Q0 with no torque, τ_d given by the scenario."""
    sc = build({"controller": {"type": "open-loop"}, "disturbance": disturbance,
                "simulation": {"t_final": 0.2, "dt": 1e-3, "q0": Q0, "dq0": [0.0, 0.0]}})
    return sc.run().q


def test_constant_disturbance_equal_to_gravity_holds_the_arm_at_rest():
    # M q̈ + C q̇ + G = τ + τ_d with τ = 0, q̇ = 0 and τ_d = G(q0): q̈ = 0, the arm does not move
    g = build({}).plant.gravity(np.array(Q0))
    q = _at_rest_under_gravity({"type": "constant", "value": g.tolist()})
    assert np.max(np.abs(q - Q0)) < 1e-12
    # and without it the arm falls: the test can tell
    assert np.max(np.abs(_at_rest_under_gravity({"type": "none"}) - Q0)) > 1e-2


def test_sine_disturbance_is_its_formula():
    d = sine_disturbance([0.5, -1.0], [2.0, 0.25], [3.0, 40.0], [0.1, 0.0])
    for t in (0.0, 0.37, 2.5):
        y, dy, ddy = d.evaluate(t)
        arg = np.array([3.0 * t + 0.1, 40.0 * t])
        np.testing.assert_allclose(y, [0.5, -1.0] + np.array([2.0, 0.25]) * np.sin(arg), rtol=0, atol=1e-14)
        np.testing.assert_allclose(dy, np.array([2.0 * 3.0, 0.25 * 40.0]) * np.cos(arg), rtol=1e-13)
        np.testing.assert_allclose(ddy, -np.array([2.0 * 9.0, 0.25 * 1600.0]) * np.sin(arg), rtol=1e-12, atol=1e-12)


def test_table_disturbance_through_its_samples_and_held_after(tmp_path):
    t = np.linspace(0.0, 1.0, 21)
    tau = np.column_stack([np.sin(3 * t), 0.5 * t ** 2])
    path = tmp_path / "load.csv"
    path.write_text("t,tau1,tau2\n" + "\n".join(f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in zip(t, *tau.T)) + "\n")
    d = table_disturbance(path, 2, smoothing=0.0)  # λ = 0: the interpolating spline
    for k in (0, 7, 20):
        np.testing.assert_allclose(d.evaluate(t[k])[0], tau[k], atol=1e-12)
    np.testing.assert_allclose(d.evaluate(5.0)[0], tau[-1], atol=1e-12)  # held after the last sample


def test_robot_scenario_takes_a_disturbance_per_joint_from_a_relative_table(tmp_path, monkeypatch):
    (tmp_path / "sc").mkdir()
    t = np.linspace(0.0, 0.1, 11)
    (tmp_path / "sc" / "tau.csv").write_text("\n".join(f"{float(v)!r},1.0,-1.0" for v in t) + "\n")
    data = {"plant": {"model": "robot", "robot": "double_pendulum"}, "controller": {"type": "open-loop"},
            "disturbance": {"type": "table", "file": "tau.csv", "smoothing": 0.0},
            "simulation": {"t_final": 0.01, "dt": 1e-3}}
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    sc = build(data, base_dir=tmp_path / "sc")
    np.testing.assert_allclose(sc.disturbance.evaluate(0.05)[0], [1.0, -1.0], atol=1e-12)
    assert sc.run().status == "ok"


@pytest.mark.parametrize("data, message", [
    ({"type": "constant", "value": [1.0, 2.0, 3.0]}, "[disturbance] value must have 2 entries"),
    ({"type": "constant"}, "[disturbance] value"),
    ({"type": "sine", "offset": [0, 0], "amplitude": [1, 1]}, "[disturbance] omega"),
    ({"type": "table", "file": "missing.csv"}, "[disturbance] disturbance table not found"),
    ({"type": "table", "file": "tau.csv", "smoothing": -1.0}, "[disturbance] smoothing must be a finite number >= 0"),
])
def test_disturbance_errors_name_the_key(tmp_path, data, message):
    (tmp_path / "tau.csv").write_text("\n".join(f"{0.1 * k!r},{k!r},0.0" for k in range(6)) + "\n")
    with pytest.raises(ScenarioError) as info:
        build({"disturbance": data}, base_dir=tmp_path)
    assert message in str(info.value)


def test_table_reader_refuses_a_grid_beyond_its_cap(tmp_path):
    path = tmp_path / "uneven.csv"
    path.write_text("0,0\n1e-9,0\n1000,1\n2000,0\n3000,0\n4000,1\n")  # h = 1e-9 s over 4000 s: 4e12 points
    with pytest.raises(ParameterError, match=f"above {MAX_TABLE_SAMPLES:,}"):
        table_reference(path, 1)


def test_table_reader_refuses_a_smoothing_that_breaks_the_spline_solve(tmp_path):
    path = tmp_path / "ref.csv"
    t = np.linspace(0.0, 0.5, 6)
    path.write_text("\n".join(f"{float(a)!r},{b!r}" for a, b in zip(t, [0, 0.1, 0.2, 0.1, 0, 0])) + "\n")
    # λ large but solvable: the least-squares line (the spline's limit as λ grows)
    line = np.polyval(np.polyfit(t, [0, 0.1, 0.2, 0.1, 0, 0], 1), 0.25)
    assert math.isclose(table_reference(path, 1, smoothing=1e6).evaluate(0.25)[0][0], line, rel_tol=1e-6)
    # far beyond it the banded solve loses its precision (the value would be wrong, not just smooth)
    with pytest.raises(ParameterError, match="smoothing = 1e\\+14 is too large"):
        table_reference(path, 1, smoothing=1e14)


def test_constant_disturbance_checks_its_values():
    with pytest.raises(ParameterError, match="value must be finite"):
        constant_disturbance([1.0, math.nan])
    assert constant_disturbance([1.0, -2.0]).evaluate(3.0)[0].tolist() == [1.0, -2.0]


def test_a_scenario_disturbance_enters_the_loop_as_the_api_one():
    d = sine_disturbance([0.0, 0.0], [3.0, 1.0], [5.0, 7.0])
    sc = build({"disturbance": {"type": "sine", "offset": [0, 0], "amplitude": [3, 1], "omega": [5, 7]},
                "simulation": {"t_final": 0.1, "dt": 1e-4}})
    direct = simulate(sc.plant, sc.controller, sc.reference, d, t_final=0.1, dt=1e-4, q0=sc.simulation["q0"])
    np.testing.assert_array_equal(sc.run().q, direct.q[::sc.output_every])
