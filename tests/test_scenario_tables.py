"""The command tables [verify] and [tune] in the scenario schema, and the consumers that read the
validated run arguments (``Scenario.simulation``) instead of defaults of their own."""

from __future__ import annotations

import re
import subprocess

import pytest
from typer.testing import CliRunner

from fxsmc.cli import app
from fxsmc.export import render
from fxsmc.scenario import ScenarioError, build
from fxsmc.simulation.result import SimulationDiverged

from _c_build import compile_c, needs_cc

VERIFY = {"starts": 4, "seed": 1, "q0": [[0.5, 1.0], [1.0, 1.5]]}
TUNE = {"trials": 2, "torque_limit": [150.0, 60.0]}
#: wrong command-table keys and what the reader must say, naming the table and the key
BAD_TABLES = [
    ({"verify": {**VERIFY, "seeds": 1}}, r"\[verify\] unknown key 'seeds'; valid keys: starts, seed"),
    ({"verify": {**VERIFY, "starts": "48"}}, r"\[verify\] starts must be an integer, got str '48'"),
    ({"verify": {**VERIFY, "q0": [[0.5, 1.0]]}}, r"\[verify\] q0 must have 2 entries, one per joint"),
    ({"verify": {**VERIFY, "q0": [[0.5, 1.0], [1.0]]}},
     r"\[verify\] q0\[1\] must be a range \[low, high\] of two finite numbers, got list \[1.0\]"),
    ({"verify": {**VERIFY, "dq0": [[0.0, 1.0], 2.0]}}, r"\[verify\] dq0\[1\] must be a range \[low, high\]"),
    ({"verify": {**VERIFY, "q0": [[1.0, 0.5], [1.0, 1.5]]}}, r"\[verify\] q0\[0\] = \[1.0, 0.5\]: low must be <= high"),
    ({"verify": {**VERIFY, "mass_scale": [0.0, 1.0]}}, r"\[verify\] mass_scale = \[0.0, 1.0\]: values must be > 0"),
    ({"verify": {**VERIFY, "sampler": "halton"}}, r"\[verify\] sampler must be one of 'sobol', 'uniform'"),
    ({"verify": {"seed": 1, "q0": VERIFY["q0"]}}, r"\[verify\] starts is required"),
    ({"tune": {**TUNE, "trails": 3}}, r"\[tune\] unknown key 'trails'; valid keys: trials, seed"),
    ({"tune": {**TUNE, "relative": "yes"}}, r"\[tune\] relative must be true or false, got str 'yes'"),
    ({"tune": {**TUNE, "objectives": ["settling_time", 3]}}, r"\[tune\] objectives must be a list of strings"),
    ({"tune": {**TUNE, "objectives": ["speed"]}}, r"\[tune\] unknown objective 'speed'"),
    ({"tune": {**TUNE, "torque_limit": [150.0]}}, r"\[tune\] torque_limit must have 2 entries, one per joint"),
    ({"tune": {"trials": 2}}, r"\[tune\] torque_limit is required"),
    ({"tune": {**TUNE, "space": {"K9": [1.0, 2.0]}}}, r"\[tune\] space.K9: unknown gain 'K9' for fcfsmc"),
    ({"tune": {**TUNE, "q0": [[0.3, -0.3], [0.0, 0.0]]}}, r"\[tune\] q0\[0\] is inverted"),
]


@pytest.mark.parametrize("data, message", BAD_TABLES)
def test_the_reader_names_a_wrong_command_table_key(data, message):
    with pytest.raises(ScenarioError, match=message):
        build(data)


def test_good_command_tables_are_read_and_kept():
    sc = build({"verify": VERIFY, "tune": TUNE, "simulation": {"torque_limit": [150.0, 60.0]}})
    assert sc.tables == {"verify": VERIFY, "tune": TUNE}
    build({"tune": {"trials": 2}, "simulation": {"torque_limit": 50.0}})  # the limit from [simulation]
    # a law that cannot be tuned: its [tune] space is left to fxsmc tune --controllers
    build({"controller": {"type": "open-loop"}, "tune": {**TUNE, "space": {"K1": [1.0, 3.0]}}})


def write(tmp_path, data: dict) -> str:
    lines = []
    for table, keys in data.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {_toml(v)}" for k, v in keys.items()]
    path = tmp_path / "s.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _toml(v):
    return repr(v).replace("'", '"').replace("True", "true").replace("False", "false")


def said(res) -> str:
    return " ".join(res.output.split())


@pytest.mark.parametrize("command", ["simulate", "verify", "tune", "export-c"])
def test_every_command_names_a_wrong_verify_key(tmp_path, command):
    path = write(tmp_path, {"simulation": {"t_final": 0.01, "dt": 1e-3}, "verify": {**VERIFY, "seeds": 1}})
    out = tmp_path / "out"
    res = CliRunner().invoke(app, [command, path, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "[verify] unknown key 'seeds'" in said(res) and not out.exists()


@pytest.mark.parametrize("command", ["simulate", "tune"])
def test_simulate_and_tune_name_a_wrong_tune_key(tmp_path, command):
    path = write(tmp_path, {"simulation": {"t_final": 0.01, "dt": 1e-3}, "tune": {**TUNE, "starts": 0}})
    res = CliRunner().invoke(app, [command, path, "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "[tune] starts must be an integer >= 1, got 0" in said(res), res.output


# --- consumers read Scenario.simulation --------------------------------------------------------
@needs_cc
def test_example_loop_stops_at_the_scenarios_divergence_limit_like_simulate(tmp_path):
    """A non-default run argument ([simulation] divergence_limit) reaches the C loop: it stops at
    the sample where simulate stops."""
    sc = build({"simulation": {"t_final": 1.0, "dt": 1e-4, "divergence_limit": 1.6}})  # |q2| reaches 1.72
    with pytest.raises(SimulationDiverged, match="exceeded the divergence limit") as stopped:
        sc.run(keep_every=1)
    result = stopped.value.result
    for name, text in render(sc).items():
        (tmp_path / name).write_text(text)
    exe = compile_c([tmp_path / "example_loop.c", tmp_path / "fxsmc_law.c"], tmp_path / "example_loop")
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    stop = re.search(r"stopped at t = (\S+) s: the state diverged", run.stdout)
    assert run.returncode == 1 and stop, run.stdout
    assert float(stop.group(1)) == pytest.approx(result.t[-1], abs=1e-12)


def test_verify_runs_with_the_scenarios_run_arguments(tmp_path):
    from fxsmc.verify import verify

    path = write(tmp_path, {"simulation": {"t_final": 0.05, "dt": 1e-3, "integrator": "euler",
                                           "settling_threshold": 1e-2}, "verify": VERIFY})
    summ = verify(path, tmp_path / "out")
    assert summ["run"]["dt"] == 1e-3 and summ["run"]["integrator"] == "euler"
    assert summ["run"]["trajectory_steps"] == VERIFY["starts"] * 50


def test_tune_plans_with_the_scenarios_run_arguments(tmp_path):
    pytest.importorskip("optuna", reason="tune needs the tune extra")
    from fxsmc.tune.command import plan
    from fxsmc.tune.config import TuneError

    path = write(tmp_path, {"simulation": {"t_final": 0.05, "dt": 1e-3, "torque_limit": [90.0, 40.0],
                                           "control_period": 2e-3}, "tune": {"trials": 2}})
    p = plan(path, tmp_path / "out")
    assert p.config.torque_limit.tolist() == [90.0, 40.0]  # [tune] has none: the scenario's
    settings = p.problems["fcfsmc"].settings()
    assert settings["dt"] == 1e-3 and settings["control_period"] == 2e-3 and settings["t_final"] == 0.05
    path = write(tmp_path, {"simulation": {"integrator": "dopri5", "torque_limit": 50.0}, "tune": {"trials": 2}})
    with pytest.raises(TuneError, match=r"\[simulation\] integrator: tuning runs batches"):
        plan(path, tmp_path / "out")
