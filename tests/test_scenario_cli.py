"""Scenario files and the command line."""

import json

import pytest
from typer.testing import CliRunner

from fxsmc import FCFSMC, SFSMC, settling_time_bound
from fxsmc.cli import app
from fxsmc.scenario import ScenarioError, build, load

EXAMPLE = "examples/fcfsmc_paper.toml"


def test_example_scenario_builds_the_paper_setup():
    sc = load(EXAMPLE)
    assert isinstance(sc.controller, FCFSMC) and sc.controller.M0 == "nominal" and sc.controller.s0 == 5e-3
    assert sc.plant.m2 == 1.5 and sc.controller.model.m2 == 1.8
    assert sc.simulation["q0"] == [1.0, 1.5] and sc.output_every == 10


@pytest.mark.parametrize(
    "data, message",
    [
        ({"controller": {"pp": 0.5}}, "[controller] unknown key 'pp'"),
        ({"controller": {"p": "half"}}, "[controller] p must be a number"),
        ({"controller": {"p": 1.5}}, "[controller] p must satisfy 0 < p < 1 (eq. 15), got 1.5"),
        ({"controller": {"type": "lqr"}}, "[controller] type must be one of"),
        ({"controller": {"type": "sfsmc", "delta": 0.1}}, "unknown key 'delta'"),
        ({"simulation": {"dt": "small"}}, "[simulation] dt must be"),
        ({"simulation": {"tfinal": 5}}, "[simulation] unknown key 'tfinal'"),
        ({"simulation": {"integrator": "rk45"}}, "[simulation] integrator must be one of"),
        ({"simulation": {"q0": [1.0, "a"]}}, "[simulation] q0 must be a list of numbers"),
        ({"plant": {"true": {"mass": 1.0}}}, "[plant.true] unknown key 'mass'"),
        ({"plant": {"model": "ur5"}}, "[plant] model must be one of 'two-link', 'cobot'"),
        ({"reference": {"type": "chirp"}}, "[reference] type must be"),
        ({"disturbance": {"type": "paper", "frequency": "100"}}, "[disturbance] frequency must be one of"),
        ({"output": {"every": 0}}, "[output] every must be an integer >= 1"),
        ({"outputs": {}}, "unknown table [outputs]"),
        ({"controller": {"include_b1": 1}}, "unknown key 'include_b1'"),
    ],
)
def test_scenario_errors_name_the_key(data, message):
    with pytest.raises(ScenarioError) as info:
        build(data)
    assert message in str(info.value)


def test_baseline_selectable_with_list_gains():
    sc = build({"controller": {"type": "sfsmc", "switching": "boundary-layer", "K3": [2.0, 3.0]}})
    assert isinstance(sc.controller, SFSMC) and sc.controller.K3 == (2.0, 3.0)


def test_cli_simulate_writes_metrics_trajectory_and_figures(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(open(EXAMPLE).read().replace("t_final = 5.0", "t_final = 0.2"))
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["simulate", str(scen), "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("settling_time", "torque_min", "torque_max", "max_torque_jump", "max_torque_jump_time",
                "total_variation", "mae", "energy_sum", "energy_integral"):
        assert key in metrics
    assert len(metrics["torque_min"]) == 2 and metrics["settling_time"] == [None, None]
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,q1,q2,dq1,dq2,qd1,qd2,e1,e2,tau1,tau2"
    assert (out / "tracking_error.png").stat().st_size > 1000 and (out / "torque.png").stat().st_size > 1000


def test_cli_reports_scenario_errors(tmp_path):
    scen = tmp_path / "bad.toml"
    scen.write_text("[controller]\np = 2.0\n")
    res = CliRunner().invoke(app, ["simulate", str(scen), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "p must satisfy 0 < p < 1 (eq. 15)" in res.output
    assert not (tmp_path / "o").exists()


def test_cli_divergence_exits_nonzero_and_keeps_partial_output(tmp_path):
    scen = tmp_path / "div.toml"
    scen.write_text('[controller]\ntype = "pd-gravity"\nsign = "printed"\n[simulation]\nt_final = 20.0\ndt = 1e-4\ndivergence_limit = 1e3\n')
    out = tmp_path / "o"
    res = CliRunner().invoke(app, ["simulate", str(scen), "--out", str(out)])
    assert res.exit_code == 1 and "diverged" in res.output
    assert json.loads((out / "metrics.json").read_text())["status"] == "diverged"


def test_settling_time_bound_formula():
    b = settling_time_bound()  # Table 1
    msum = 0.29
    T_r = 2 / msum**0.5 + 2 / (2 ** (-0.1) * 2 * msum**1.1 * 0.2)
    T_s = 2**0.25 / (0.5 * 2) + 1.0 ** (-0.25) / (0.5 * 2)
    assert b.T_r == pytest.approx(T_r) and b.T_s == pytest.approx(T_s) and b.T_max == pytest.approx(T_r + T_s)
    # larger gains tighten the bound; the bound holds for any n
    assert settling_time_bound(K0=4.0, k=2.0).T_r < b.T_r
    assert settling_time_bound(6).T_max > 0
    with pytest.raises(ValueError, match=r"r must satisfy r > 1 \(eq. 45\)"):
        settling_time_bound(r=1.0)


def test_cli_bound():
    res = CliRunner().invoke(app, ["bound"])
    assert res.exit_code == 0 and "T_max" in res.output
