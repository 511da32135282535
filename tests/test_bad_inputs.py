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
from fxsmc.report import SCENARIO_FOLDER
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
                                                                 "torque.png", "report.html", "scenario.toml", MARKER,
                                                                 SCENARIO_FOLDER}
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
    assert "[controller] type must be one of" in res.output and repr(value) in res.output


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
#: what a user calls with parameters: every public name but the errors and the result types it returns
RESULTS = {"BatchResult", "SimulationResult", "Metrics", "SettlingTimeBound"}
GUARDED = [n for n in fxsmc.__all__ if n not in RESULTS
           and not (inspect.isclass(getattr(fxsmc, n)) and issubclass(getattr(fxsmc, n), BaseException))]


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


# --- issue 18: one scenario reader, URDF, compare, bounds, output folders, signals, export-c -----

SLIDER = (Path(__file__).parent / "test_export_finite.py").read_text().split('SLIDER_URDF = """', 1)[1].split('"""', 1)[0]


def test_a_utf8_byte_order_mark_is_read(tmp_path):
    plain, bom = tmp_path / "plain.toml", tmp_path / "bom.toml"
    text = '[simulation]\nt_final = 0.5\n[controller]\ntype = "sfsmc"\n'
    plain.write_text(text, encoding="utf-8")
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert load(bom).simulation == load(plain).simulation and load(bom).controller == load(plain).controller


def test_the_run_arguments_are_kept_with_their_defaults():
    sim = build({}).simulation
    assert sim == dict(t0=0.0, t_final=5.0, dt=1e-5, integrator="rk4", q0=[1.0, 1.5], dq0=[0.0, 0.0],
                       control_period=1e-5, torque_limit=None, settling_threshold=1e-4, divergence_limit=1e6)
    sim = build({"simulation": {"integrator": "dopri5", "t_final": 1.0}}).simulation
    assert sim["control_period"] is None and sim["rtol"] > 0 and sim["atol"] > 0 and sim["max_steps"] >= 1


def test_a_relative_reference_table_resolves_from_any_folder(tmp_path, monkeypatch):
    """[reference] type = "table", file = "ref.csv" next to the scenario: simulate, verify (whose
    workers rebuild the scenario from its mapping) and tune read it from another working folder."""
    from fxsmc.verify.command import read_scenario

    folder = tmp_path / "case"
    folder.mkdir()
    ts = np.linspace(0.0, 1.0, 101)
    (folder / "ref.csv").write_text("t,q1,q2\n" + "".join(f"{t},{np.sin(t)},{1 + 0.5 * t}\n" for t in ts))
    (folder / "s.toml").write_text('[reference]\ntype = "table"\nfile = "ref.csv"\n[simulation]\nt_final = 0.2\n'
                                   "dt = 1e-3\ntorque_limit = [50.0, 50.0]\n[verify]\nstarts = 4\nseed = 1\nq0 = [[0.0, 0.5], [0.5, 1.5]]\n"
                                   "dq0 = [[0.0, 0.0], [0.0, 0.0]]\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    path = Path("..") / "case" / "s.toml"
    assert load(path).reference.n == 2
    data, table = read_scenario(path)
    assert table["starts"] == 4 and build(data).reference.n == 2  # what each verify worker builds
    assert Path(data["reference"]["file"]).is_absolute()
    res = run_cli(["verify", path, "--out", tmp_path / "v"])
    assert res.exit_code == 0, res.output
    pytest.importorskip("optuna", reason="tune needs the tune extra")
    from fxsmc.tune.command import plan

    plan(path, tmp_path / "t")  # builds the scenario and its problems: the table is found


def test_unknown_tables_are_refused_and_command_tables_declared():
    from fxsmc.scenario import COMMAND_TABLES, command_table

    with pytest.raises(ScenarioError, match=r"unknown table \[identify2\]; valid tables: .*verify, tune"):
        build({"identify2": {}})
    assert {"controllers", "verify", "tune"} <= set(COMMAND_TABLES)
    assert command_table("controllers").check is not None  # fxsmc.compare declares [controllers.NAME]
    # [verify] and [tune] are declared like every table: their keys are checked on reading (tests/test_scenario_tables.py)
    assert command_table("verify").keys and command_table("tune").keys


def test_mujoco_engine_accepts_its_own_integrator():
    pytest.importorskip("mujoco")
    pytest.importorskip("pinocchio")
    robot = {"model": "robot", "robot": "double_pendulum"}
    sc = build({"plant": robot, "simulation": {"engine": "mujoco", "integrator": "rk4", "t_final": 0.1}})
    assert sc.engine == "mujoco"
    with pytest.raises(ScenarioError, match=r"engine 'mujoco' integrates with RK4.*remove integrator"):
        build({"plant": robot, "simulation": {"engine": "mujoco", "integrator": "euler"}})


URDF_MUTATIONS = [
    ("mass that does not parse", ('<mass value="2.0"/>', '<mass value="heavy"/>'), "link 'l1' <inertial><mass> value='heavy'"),
    ("inertia that does not parse", ('ixx="0.01"', 'ixx="abc"'), "link 'l2' <inertial><inertia> ixx='abc'"),
    ("negative mass", ('<mass value="1.5"/>', '<mass value="-1.5"/>'), "link 'l2' <inertial><mass> value='-1.5': must be >= 0"),
    ("mimic joint", ('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0.6 0.8"/><mimic joint="j1"/>'), "joint 'j3' has <mimic joint='j1'>"),
    ("lower above upper", ('lower="-2" upper="2"', 'lower="2" upper="-2"'), "joint 'j3' <limit lower='2' upper='-2'>: needs lower <= upper"),
    ("zero axis", ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'), "joint 'j1' <axis xyz='0 0 0'>: a revolute joint needs a nonzero axis"),
    ("axis that does not parse", ('<axis xyz="1 0 0"/>', '<axis xyz="1 0"/>'), "joint 'j2' <axis> xyz='1 0': must be 3 finite numbers"),
    ("zero-inertia leaf", ('<mass value="0.8"/>', '<mass value="0"/>'), "joint 'j3' moves link(s) 'l3' with zero inertia"),
    ("origin with nan", ('<origin xyz="0 0 0.1"/>', '<origin xyz="0 nan 0.1"/>'), "joint 'j1' <origin> xyz='0 nan 0.1'"),
    ("not XML", ("</robot>", ""), "does not parse as a URDF (not well-formed XML"),
    ("negative effort", ('effort="50"', 'effort="-50"'), "joint 'j3' <limit effort='-50'>: must be >= 0"),
]


def _slider(tmp_path, old_new=None, name="arm.urdf"):
    text = SLIDER if old_new is None else SLIDER.replace(*old_new, 1)
    assert old_new is None or text != SLIDER
    if old_new and old_new[0] == '<mass value="0.8"/>':  # a leaf with no inertia at all
        text = text.replace('ixx="0.004" iyy="0.005" izz="0.003" ixy="0" ixz="0" iyz="0.0005"',
                            'ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"')
    (tmp_path / name).write_text(text)
    return {"plant": {"model": "robot", "urdf": name}, "reference": {"type": "constant", "value": [0.1, 0.1, 0.2]},
            "simulation": {"q0": [0.0, 0.0, 0.0], "t_final": 0.01, "dt": 1e-3}}


@pytest.mark.parametrize("name, old_new, expect", URDF_MUTATIONS, ids=[c[0] for c in URDF_MUTATIONS])
def test_a_urdf_that_pinocchio_would_accept_silently_is_refused_naming_the_link_or_joint(tmp_path, name, old_new,
                                                                                         expect):
    pytest.importorskip("pinocchio")
    doc = _slider(tmp_path, old_new)
    with pytest.raises(ScenarioError, match=re.escape(expect)):
        build(doc, base_dir=tmp_path)
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", doc), "--out", tmp_path / "out"])
    assert res.exit_code == 2 and expect in res.output and "arm.urdf" in res.output, res.output


def test_the_urdf_checks_let_valid_arms_through(tmp_path):
    pytest.importorskip("pinocchio")
    assert build(_slider(tmp_path), base_dir=tmp_path).plant.n == 3
    leaf = _slider(tmp_path, ('<mass value="0.8"/>', '<mass value="0"/>'))
    leaf["plant"]["armature"] = 0.05  # armature keeps M(q) regular: the zero-inertia leaf is allowed
    assert build(leaf, base_dir=tmp_path).plant.n == 3
    mimic = _slider(tmp_path, ('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0.6 0.8"/><mimic joint="j1"/>'))
    mimic["plant"]["locked_joints"] = {"j3": 0.0}  # a locked mimic joint is fixed: allowed (the Panda's fingers)
    mimic["reference"]["value"], mimic["simulation"]["q0"] = [0.1, 0.1], [0.0, 0.0]
    assert build(mimic, base_dir=tmp_path).plant.n == 2


COMPARE_CASES = [
    (["--controllers", ""], {}, "--controllers must be a comma-separated list"),
    (["--controllers", ",,"], {}, "--controllers must be a comma-separated list"),
    (["--controllers", " "], {}, "--controllers must be a comma-separated list"),
    (["--controllers", "fcfsmc,sfsmc,"], {}, "without empty entries"),
    (["--controllers", "fcfsmc, fcfsmc"], {}, "--controllers names 'fcfsmc' more than once"),
    (["--controllers", "fcfsmc,pdgravity"], {}, "--controllers: unknown law(s) ['pdgravity']"),
    ([], {"controllers": {"fcfsmc": {"type": "pd-gravity"}}}, "[controllers.fcfsmc] type: the law of this table is its name"),
    ([], {"controllers": {"nftsmc": {"bogus": 1.0}}}, "[controllers.nftsmc] unknown key 'bogus' for nftsmc"),
    ([], {"controllers": {"nftsmc": {"s0": "big"}}}, "[controllers.nftsmc] s0 must be a number"),
    ([], {"controllers": {"nftsmc": {"Gamma1": [1.0, 2.0, 3.0]}}}, "[controllers.nftsmc] Gamma1 must have 2 entries"),
    ([], {"controllers": {"super": {}}}, "[controllers.super] is not a law"),
    ([], {"controllers": {"sfsmc": 3}}, "[controllers.sfsmc] must be a table"),
]


@pytest.mark.parametrize("args, doc, expect", COMPARE_CASES, ids=[str(c[0] or c[1]) for c in COMPARE_CASES])
def test_compare_refuses_bad_law_lists_and_tables(tmp_path, args, doc, expect):
    """Each is refused before any run, unused [controllers.X] tables included."""
    res = run_cli(["compare", write_scenario(tmp_path / "s.toml", doc), "--controllers", "fcfsmc", *args,
                   "--out", tmp_path / "out"])
    assert res.exit_code == 2 and expect in res.output, res.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option, value, expect", [
    ("--margin", "nan", "--margin must be a finite number >= 0"), ("--margin", "-0.5", "--margin must be a finite number >= 0"),
    ("--margin", "inf", "--margin must be a finite number >= 0"), ("--seed", "-1", "--seed must be an integer in [0, 2^63)"),
    ("--samples", str(10**12), "--samples must be an integer in [50, 1,000,000]"), ("--samples", "3", "--samples must"),
    ("--m0", "diagonal", "--m0 must be one of 'nominal', 'scalar'"),
])
def test_bounds_options_are_checked(tmp_path, option, value, expect):
    res = run_cli(["bounds", write_scenario(tmp_path / "s.toml", {}), option, value])
    assert res.exit_code == 2 and expect in res.output, res.output


def test_a_margin_that_rounds_gamma_to_one_is_refused(tmp_path):
    """With M0 = "scalar", --margin widens m1, m2 (eq. 41); past m1/m2 ~ 1e-16, gamma of eq. (35)
    rounds to 1 and the printed law's u (eq. 34) is inf: found by the command fuzzer."""
    res = run_cli(["bounds", write_scenario(tmp_path / "s.toml", {}), "--m0", "scalar", "--margin", "1e16",
                   "--samples", "50"])
    assert res.exit_code == 2 and "--margin" in res.output and "gamma of eq. (35) rounds to 1" in res.output, res.output


def test_bounds_do_not_call_rounding_a_violation(tmp_path):
    """The paper's nominal model is 1.2 x the true one: r = 0 up to rounding, b = 0 is right, and
    the held-out check must not report rounding-level residuals as violations."""
    res = run_cli(["bounds", "examples/fcfsmc_paper.toml", "--samples", "200"])
    assert res.exit_code == 0 and "0 + 0 violations on 200 states" in res.output, res.output
    assert "raise the margin" not in res.output


def _chattr(path, flag) -> bool:
    import shutil
    import subprocess

    return bool(shutil.which("chattr")) and subprocess.run(["chattr", flag, str(path)], capture_output=True).returncode == 0


def test_an_immutable_parent_or_old_set_is_named_before_the_run(tmp_path):
    scen = write_scenario(tmp_path / "s.toml", {"simulation": {"t_final": 0.01, "dt": 1e-3}})
    parent = tmp_path / "locked"
    parent.mkdir()
    if not _chattr(parent, "+i"):
        pytest.skip("chattr +i is not permitted here")
    try:
        res = run_cli(["simulate", scen, "--out", parent / "out"])
        assert res.exit_code == 2 and "--out" in res.output and str(parent) in res.output, res.output
    finally:
        _chattr(parent, "-i")
    old = tmp_path / "old"
    res = run_cli(["simulate", scen, "--out", old])
    assert res.exit_code == 0, res.output
    _chattr(old, "+i")
    try:
        res = run_cli(["simulate", scen, "--out", old])
        assert res.exit_code == 2 and f"--out {old} exists and cannot be replaced" in res.output, res.output
    finally:
        _chattr(old, "-i")


def test_a_full_disk_is_an_output_error_naming_out(tmp_path, monkeypatch):
    import errno

    import fxsmc._io

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(fxsmc._io, "write_json", full)
    out = tmp_path / "out"
    res = run_cli(["simulate", write_scenario(tmp_path / "s.toml", {"simulation": {"t_final": 0.01, "dt": 1e-3}}),
                   "--out", out])
    assert res.exit_code == 2 and f"--out {out}: cannot write the output set" in res.output, res.output
    assert "No space left on device (free some space)" in res.output and not out.exists()
    assert [p.name for p in tmp_path.iterdir() if ".tmp" in p.name] == []


def test_sets_left_by_a_killed_writer_are_removed_by_the_next_one(tmp_path):
    """A writer killed (-9) in its write phase leaves its temporary set; the next writer into the
    same folder removes it, but never one whose owner still runs or that another host owns."""
    import signal
    import subprocess
    import sys

    import fxsmc._io as fio

    out = tmp_path / "out"
    code = ("import sys, time\nfrom fxsmc._io import output_set\nwith output_set(sys.argv[1]) as tmp:\n"
            "    (tmp / 'big.bin').write_bytes(b'x' * 100000)\n    print('writing', flush=True)\n    time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    stale = [p for p in tmp_path.iterdir() if p.name.startswith(".out.tmp")]
    assert len(stale) == 1 and (stale[0] / "big.bin").is_file()
    alive = tmp_path / f".out.tmp~{fio._host()}~{os.getppid()}~{fio._start_time(os.getppid())}~abc"
    foreign = tmp_path / ".out.tmp~otherhost~1~1~abc"
    for folder in (alive, foreign):
        folder.mkdir()
    with output_set(out) as tmp:
        (tmp / "a.txt").write_text("new")
    assert not stale[0].exists() and alive.is_dir() and foreign.is_dir()
    assert (out / "a.txt").read_text() == "new"


def test_sigint_while_starting_gives_no_traceback(tmp_path):
    """Ctrl-C during the start-up imports (simulated deterministically: the import of rich.text
    raises KeyboardInterrupt) exits 130 with one line."""
    import subprocess
    import sys

    code = ("import sys\nclass Interrupt:\n    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'rich.text':\n            raise KeyboardInterrupt\n"
            "sys.meta_path.insert(0, Interrupt())\nsys.argv = ['fxsmc', 'simulate', 's.toml', '--out', 'o']\n"
            "from fxsmc.cli import app\napp()\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert res.returncode == 130 and "Traceback" not in res.stderr, res.stderr
    assert "interrupted while starting; nothing was written" in res.stderr


def test_sigint_message_says_whether_the_new_set_is_in_place(tmp_path, monkeypatch):
    import fxsmc.cli.simulate as cli_simulate
    import fxsmc.scenario

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    scen = write_scenario(tmp_path / "s.toml", {"simulation": {"t_final": 0.01, "dt": 1e-3}})
    monkeypatch.setattr(cli_simulate, "nonfinite", interrupt)  # runs after the set is in place
    res = run_cli(["simulate", scen, "--out", tmp_path / "out"])
    assert res.exit_code == 130 and "interrupted after the new output set was moved into place" in res.output
    assert str(tmp_path / "out") in res.output and (tmp_path / "out" / "metrics.json").is_file()
    monkeypatch.setattr(fxsmc.scenario, "load", interrupt)  # before anything is written
    res = run_cli(["simulate", scen, "--out", tmp_path / "out2"])
    assert res.exit_code == 130 and "the output folder was left as it was" in res.output and not (tmp_path / "out2").exists()


@pytest.mark.parametrize("prefix, expect", [
    ("Arm", "--prefix must be lower case: the macros are its capitals, so 'Arm' and 'arm' would both write ARM_N"),
    ("a" * 300, "--prefix must have at most 23 characters"),
])
def test_export_prefixes_that_collide_or_are_too_long(tmp_path, prefix, expect):
    res = run_cli(["export-c", "examples/fcfsmc_paper.toml", "--out", tmp_path / "c", "--prefix", prefix])
    assert res.exit_code == 2 and expect in res.output and "--out" not in res.output, res.output
    assert not (tmp_path / "c").exists()


def test_input_errors_are_parameter_errors_and_bugs_are_not():
    from fxsmc.export import ExportError
    from fxsmc.tune.config import TuneError
    from fxsmc.verify import VerifyError

    assert all(issubclass(e, ParameterError) for e in (ExportError, VerifyError, TuneError, ScenarioError, OutputError))
    with pytest.raises(ParameterError, match="K1 must be a number or a list of numbers"):
        FCFSMC(K1="abc")


def test_a_command_declares_its_table_in_one_place(tmp_path, monkeypatch):
    """One line in COMMAND_TABLES and the module's TABLE: its keys are checked by the reader
    (through ``check``) and its file names resolved against the scenario's folder."""
    import sys
    import types

    from fxsmc.scenario import COMMAND_TABLES, INTEGER, PATH, Key, Table, read_document

    def check(data, ctx):
        if data.get("samples", 1) > 100:
            raise ScenarioError("[calibrate] samples must be <= 100")

    module = types.ModuleType("fxsmc_test_calibrate")
    module.TABLE = Table(keys={"data": Key(PATH), "samples": Key(INTEGER)}, check=check)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(COMMAND_TABLES, "calibrate", module.__name__)
    (tmp_path / "s.toml").write_text('[calibrate]\ndata = "runs/log.csv"\nsamples = 3\n')
    data = read_document(tmp_path / "s.toml")
    assert data["calibrate"]["data"] == str(tmp_path / "runs" / "log.csv")
    assert load(tmp_path / "s.toml").tables["calibrate"]["samples"] == 3
    for text, message in (('samples = "many"', r"\[calibrate\] samples must be an integer, got str 'many'"),
                          ("samples = 101", r"\[calibrate\] samples must be <= 100"),
                          ("sample = 1", r"\[calibrate\] unknown key 'sample'; valid keys: data, samples")):
        (tmp_path / "s.toml").write_text(f"[calibrate]\n{text}\n")
        with pytest.raises(ScenarioError, match=message):
            load(tmp_path / "s.toml")
