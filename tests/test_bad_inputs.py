"""No traceback for any input: every bad scenario key, API argument, file and output folder gives
one clear error naming it (CLI exit code 2), extreme but valid inputs give a result or a clean
divergence (exit 1), and outputs are written as whole sets."""

import inspect
import json
import os
import re
import threading
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import fxsmc
from fxsmc import FCFSMC, ParameterError, TwoLinkArm, constant_reference, simulate
from fxsmc import functions as F
from fxsmc._io import MARKER, OutputError, output_set
from fxsmc.cli import app
from fxsmc.metrics import metrics_from_samples
from fxsmc.scenario import ScenarioError, build, load

from _bad_cases import CASES, STRESS, merged
from _toml import dumps

NAN, INF = float("nan"), float("inf")


def run_cli(args):
    res = CliRunner().invoke(app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output and "internal error" not in res.output, res.output
    return res


def write_scenario(path, doc) -> str:
    path.write_bytes(doc if isinstance(doc, bytes) else dumps(merged(doc)).encode())
    return str(path)


@pytest.mark.parametrize("name, doc, expect", CASES, ids=[c[0] for c in CASES])
def test_bad_scenario_is_one_clear_error_and_exit_2(tmp_path, name, doc, expect):
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", doc), "--out", tmp_path / "out"])
    assert res.exit_code == 2, res.output
    assert expect in res.output, res.output
    assert res.output.count("error:") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name, doc", STRESS, ids=[c[0] for c in STRESS])
def test_extreme_valid_input_runs_or_diverges_with_a_whole_output_set(tmp_path, name, doc):
    out = tmp_path / "out"
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", doc), "--out", out])
    assert res.exit_code in (0, 1), res.output
    metrics = json.loads((out / "metrics.json").read_text())  # strict JSON: no NaN or Infinity
    assert {p.name for p in out.iterdir()} - {"replay.html"} == {"metrics.json", "trajectory.csv", "tracking_error.png",
                                                                 "torque.png", "report.html", "scenario.toml", MARKER}
    if res.exit_code == 0:
        assert metrics["status"] == "ok" and metrics["nonfinite"] == []
    else:
        assert metrics["status"] != "ok" or metrics["nonfinite"]


def test_non_finite_metrics_are_null_with_the_status_and_exit_1(tmp_path):
    out = tmp_path / "out"
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", {"controller": {"k": 1e300}}), "--out", out])
    assert res.exit_code == 1 and "diverged" in res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "diverged" and metrics["message"]
    assert "energy_sum" in metrics["nonfinite"] and metrics["energy_sum"] is None


def test_metrics_to_dict_marks_every_non_finite_value():
    t = np.arange(3) * 0.1
    m = metrics_from_samples(t, np.zeros((3, 2)), np.array([[1.0, 0.0], [1e200, 0.0], [np.inf, 0.0]]))
    data = m.to_dict()
    assert not m.finite and data["energy_sum"] is None and data["torque_max"] == [None, 0.0]
    assert set(data["nonfinite"]) >= {"energy_sum", "torque_max", "total_variation"}
    json.dumps(data, allow_nan=False)
    assert metrics_from_samples(t, np.zeros((3, 2)), np.ones((3, 2))).to_dict()["nonfinite"] == []


# --- the same checks in simulate() -------------------------------------------------------------

PLANT, LAW = TwoLinkArm.paper_true(), FCFSMC()
RUN = dict(q0=[1.0, 1.5], t_final=0.01, dt=1e-4)
API_CASES = [
    ({"q0": [1.0]}, "q0 must have 2 entries"), ({"q0": [NAN, 1.0]}, "q0 must be finite"),
    ({"q0": ["a", "b"]}, "q0 must be a list of 2 numbers"), ({"q0": 1.0}, "q0 must be a list"),
    ({"dq0": [INF, 0.0]}, "dq0 must be finite"), ({"dt": NAN}, "dt must be finite"), ({"dt": 0.0}, "dt must be > 0"),
    ({"dt": "1e-4"}, "dt must be a number"), ({"dt": True}, "dt must be a number"),
    ({"dt": 0.1}, "dt must be <= the horizon"), ({"t_final": INF}, "t_final must be finite"),
    ({"t0": 0.02}, "t_final must be > t0"), ({"t_final": 1e6}, "keep_every"), ({"dt": 1e-300}, "above the 2 GiB cap"),
    ({"control_period": 1.5e-4}, "control_period must be a positive multiple of dt"),
    ({"control_period": NAN}, "control_period must be finite"), ({"control_period": 1.0}, "control_period must be <="),
    ({"torque_limit": -1.0}, "torque_limit must be > 0"), ({"torque_limit": [1, 2, 3]}, "torque_limit must have 2"),
    ({"torque_limit": NAN}, "torque_limit must be finite"),
    ({"integrator": "dopri5", "rtol": 0.0}, "rtol must be > 0"), ({"integrator": "dopri5", "atol": -1.0}, "atol must be > 0"),
    ({"integrator": "dopri5", "max_steps": 0}, "max_steps must be an integer >= 1"),
    ({"rtol": 1e-6}, "rtol is used only by integrator 'dopri5'"), ({"integrator": "euler", "max_steps": 5}, "max_steps is used only"),
    ({"integrator": "dopri5", "control_period": 1e-4}, "control_period is not used by integrator 'dopri5'"),
    ({"integrator": "dopri5", "sensor": fxsmc.Sensor(encoder_bits=12)}, "sensor is not used by integrator 'dopri5'"),
    ({"sensor": fxsmc.Sensor(velocity_cutoff_hz=50.0)}, "velocity_cutoff_hz filters the differenced velocity"),
    ({"sensor": "exact"}, "sensor must be a fxsmc.Sensor"),
    ({"divergence_limit": NAN}, "divergence_limit must be finite"), ({"divergence_limit": 0.0}, "divergence_limit must be > 0"),
    ({"q0": [1e300, 1.5]}, "q0 must lie inside the divergence limit"),
    ({"settling_threshold": -1.0}, "settling_threshold must be > 0"), ({"keep_every": 0}, "keep_every must be an integer >= 1"),
    ({"keep_every": 1.5}, "keep_every must be an integer"), ({"integrator": "rk45"}, "integrator must be one of"),
    ({"t0": NAN}, "t0 must be finite"),
]


@pytest.mark.parametrize("changes, message", API_CASES, ids=[m for _, m in API_CASES])
def test_simulate_rejects_bad_arguments_by_name(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        simulate(PLANT, LAW, **{**RUN, **changes})


def test_simulate_and_scenario_give_the_same_message():
    with pytest.raises(ParameterError) as api:
        simulate(PLANT, LAW, **{**RUN, "dt": -1.0})
    with pytest.raises(ScenarioError) as scenario:
        build(merged({"simulation": {"dt": -1.0}}))
    assert str(api.value) == "dt must be > 0, got -1" and str(scenario.value) == "[simulation] dt must be > 0, got -1"


@pytest.mark.parametrize("reference, message", [
    (constant_reference([1.0, 2.0, 3.0]), "reference has 3 channels but the plant has 2 joints"),
    (constant_reference([NAN, 1.0]), "reference is not finite at t = 0 s"),
])
def test_simulate_rejects_bad_references(reference, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        simulate(PLANT, LAW, reference, **RUN)


def test_dopri5_defaults_apply_only_to_dopri5():
    r = simulate(PLANT, LAW, **RUN, integrator="dopri5")
    assert r.status == "ok" and r.info["rtol"] == 1e-8 and r.info["atol"] == 1e-10


# --- s^p's coefficients (eqs. 15-16) ------------------------------------------------------------


def test_sp_coefficients_are_finite_down_to_delta_min_and_refused_below():
    for p in (1e-6, 0.5, 1 - 1e-9):
        l1, l2, l3 = F.sp_coefficients(p, F.DELTA_MIN)
        assert np.isfinite([l1, l2, l3]).all()
        assert F.s_p(0.0, p, F.DELTA_MIN) == 0.0 and np.isfinite(F.f_p(0.0, p, F.DELTA_MIN))
    law = FCFSMC(delta=F.DELTA_MIN)
    out = law.compute(0.0, [0.2, 2.0], [0.0, 0.0], [0.2, 2.0], [0.0, 0.0], [0.0, 0.0])  # e = 0
    assert np.isfinite(out.tau).all()
    with pytest.raises(ParameterError, match=r"delta must satisfy 1e-100 <= delta <= 1 \(eqs. 15-16\)"):
        F.s_p(0.0, 0.5, 1e-200)
    with pytest.raises(ScenarioError, match=r"\[controller\] delta must satisfy 1e-100 <= delta"):
        build(merged({"controller": {"delta": 1e-200}}))


# --- files, output folders, markup ---------------------------------------------------------------


def test_scenario_file_errors_name_the_file(tmp_path):
    with pytest.raises(ScenarioError, match="scenario path is a directory"):
        load(tmp_path)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"[simulation]\n# r\xe9glage\n")
    with pytest.raises(ScenarioError, match=re.escape(f"{bad}: not UTF-8 text: byte 16 (line 2) is 0xe9")):
        load(bad)
    bad.write_bytes(b"[simulation]\ndt = 1e-4\ndt = 2e-4\n")
    with pytest.raises(ScenarioError, match=re.escape(f"{bad}: not valid TOML") + ".*line 3"):
        load(bad)


def test_out_is_checked_before_the_run(tmp_path):
    scen = write_scenario(tmp_path / "s.toml", {})
    afile = tmp_path / "afile"
    afile.write_text("mine")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    for out, message in ((afile, "is an existing file"), (afile / "sub", "which is a file, not a folder"),
                         (foreign, "a folder of files that fxsmc did not write")):
        res = run_cli(["simulate", scen, "--out", out])
        assert res.exit_code == 2 and message in res.output and str(out) in res.output
    assert afile.read_text() == "mine" and [p.name for p in foreign.iterdir()] == ["notes.txt"]


def test_out_in_a_read_only_folder(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if os.geteuid() == 0:  # root may write anywhere: make the permission check see what a user would
        import fxsmc._io

        monkeypatch.setattr(fxsmc._io.os, "access", lambda path, mode: Path(path) != ro)
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", {}), "--out", ro / "out"])
    assert res.exit_code == 2 and f"cannot write in {ro} (no write permission)" in res.output


def test_a_new_set_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "out"
    with output_set(out) as tmp:
        (tmp / "a.txt").write_text("1")
        (tmp / "stale.txt").write_text("1")
    with output_set(out) as tmp:
        (tmp / "a.txt").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt"] and (out / "a.txt").read_text() == "2"
    with output_set(out, keep_others=True) as tmp:
        (tmp / "b.txt").write_text("3")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt", "b.txt"]
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.") and not p.name.endswith(".lock")]
    assert leftovers == []


def test_an_interrupted_set_leaves_the_old_one(tmp_path):
    out = tmp_path / "out"
    with output_set(out) as tmp:
        (tmp / "a.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with output_set(out) as tmp:
            (tmp / "a.txt").write_text("new")
            (tmp / "b.txt").write_text("new")
            raise KeyboardInterrupt
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt"] and (out / "a.txt").read_text() == "old"


def test_concurrent_sets_never_mix(tmp_path):
    out = tmp_path / "out"
    barrier = threading.Barrier(4)
    errors = []

    def writer(tag):
        try:
            with output_set(out) as tmp:
                for i in range(5):
                    (tmp / f"f{i}.txt").write_text(tag)
                    if i == 2:
                        barrier.wait(timeout=10)  # every writer is mid-set before any commits
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(f"run{k}",)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    tags = {(out / f"f{i}.txt").read_text() for i in range(5)}
    assert len(tags) == 1


def test_output_set_refuses_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is an existing file"):
        with output_set(tmp_path / "f"):
            pass


@pytest.mark.parametrize("value", ["[/red]", "[bold]fcfsmc", "[red]x[/red]", ":smile:"])
def test_errors_print_values_literally_with_their_table(tmp_path, value):
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", {"controller": {"type": value}}), "--out", tmp_path / "o"])
    assert res.exit_code == 2
    assert f"[controller] type must be one of" in res.output and repr(value) in res.output


def test_reproduce_and_bound_inputs(tmp_path):
    res = run_cli(["reproduce", "[/red]", "--out", tmp_path / "o"])
    assert res.exit_code == 2 and "'[/red]'" in res.output
    res = run_cli(["reproduce", "functions", "--m0", "[bold]x", "--out", tmp_path / "o"])
    assert res.exit_code == 2 and "'[bold]x'" in res.output
    (tmp_path / "f").write_text("x")
    res = run_cli(["reproduce", "functions", "--out", tmp_path / "f"])
    assert res.exit_code == 2 and "is an existing file" in res.output
    for option, value in (("--k", "nan"), ("--p", "2"), ("--n", "0"), ("--r", "inf")):
        res = run_cli(["bound", option, value])
        assert res.exit_code == 2 and f"{option[2:]} must" in res.output


# --- API guards (python-control's self-tests) ----------------------------------------------------

#: parameters whose docstrings live in files this test does not own yet; the list may only shrink
KNOWN_UNDOCUMENTED: dict[str, set] = {}
GUARDED = ["simulate", "simulate_batch", "Sensor", "FCFSMC", "FixedTSMC", "SFSMC", "NFTSMC", "PDGravity", "TwoLinkArm",
           "UserPlant"]


@pytest.mark.parametrize("name", GUARDED)
def test_every_public_parameter_is_documented(name):
    obj = getattr(fxsmc, name)
    assert name in fxsmc.__all__
    docs = " ".join(c.__doc__ or "" for c in (obj.__mro__ if inspect.isclass(obj) else [obj]))
    params = inspect.signature(obj).parameters
    missing = {p for p in params if not re.search(rf"(?<![\w.]){re.escape(p)}(?!\w)", docs)}
    assert missing <= KNOWN_UNDOCUMENTED.get(name, set()), f"{name}: undocumented {sorted(missing)}"
    assert all(p.kind is not p.VAR_KEYWORD for p in params.values()), f"{name} swallows keywords"


def test_parameter_error_is_exported():
    assert "ParameterError" in fxsmc.__all__ and issubclass(ScenarioError, fxsmc.ParameterError)
    assert issubclass(OutputError, fxsmc.ParameterError)
