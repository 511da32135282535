"""fxsmc identify on the command line: its outputs, and every bad log refused with exit 2, nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from typer.testing import CliRunner  # noqa: E402

from fxsmc.cli import app  # noqa: E402

from _identify_cases import HEADER, torques, trajectory, true_arm, write_arm3, write_log  # noqa: E402


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    root = tmp_path_factory.mktemp("identify_cli")
    urdf = write_arm3(root)
    plant = true_arm(urdf, mass_scale=1.0)  # the URDF is right but for the payload and friction
    t = np.arange(0.0, 8.0, 2e-3)
    q, dq, ddq = trajectory(t, 3, seed=2)
    tau = torques(plant, q, dq, ddq)
    return root, urdf, t, q, dq, tau


def run(*args):
    return CliRunner().invoke(app, ["identify", *map(str, args)])


def test_identify_writes_the_set_with_the_issue_keys(case, tmp_path):
    root, urdf, t, q, dq, tau = case
    # irregular sampling, no velocity columns, an extra column: all handled
    keep = np.sort(np.r_[0, np.random.default_rng(0).choice(np.arange(1, t.size), t.size // 2, replace=False)])
    log = write_log(tmp_path / "log.csv", t[keep], q[keep], dq[keep], tau[keep], with_dq=False)
    res = run(log, "--urdf", urdf, "--out", tmp_path / "out", "--payload")
    assert res.exit_code == 0, res.output
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} >= {"identified.urdf", "identify.json", "residuals.png"}
    data = json.loads((out / "identify.json").read_text())
    for key in ("samples", "train", "test", "base_parameters", "condition_number", "rms_urdf", "rms_identified",
                "max_abs_identified_test", "bodies", "friction", "friction_smoothing", "payload", "physically_consistent"):
        assert key in data
    assert set(data["rms_urdf"]) == {"train", "test"} and len(data["rms_urdf"]["test"]) == 3
    assert set(data["friction"][0]) >= {"viscous", "coulomb", "offset"}
    assert set(data["payload"]) == {"mass", "com", "inertia"}
    assert data["train"] + data["test"] == data["samples"]
    assert abs(data["test"] / data["samples"] - 0.3) < 0.01
    assert data["physically_consistent"] is True
    # the 1.2 kg payload at (0.05, 0.01, 0.02) m, through resampling and filtering
    assert data["payload"]["mass"] == pytest.approx(1.2, rel=0.01)
    assert np.allclose(data["payload"]["com"], [0.05, 0.01, 0.02], atol=5e-3)  # the issue asks 1 cm
    assert all(i < u for i, u in zip(data["rms_identified"]["test"], data["rms_urdf"]["test"]))


def test_config_table_sets_the_options(case, tmp_path):
    root, urdf, t, q, dq, tau = case
    log = write_log(tmp_path / "log.csv", t, q, dq, tau)
    (tmp_path / "id.toml").write_text("[identify]\ntest_fraction = 0.5\ncutoff_hz = 8.0\n")
    res = run(log, "--urdf", urdf, "--out", tmp_path / "out", "--config", tmp_path / "id.toml")
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "out" / "identify.json").read_text())
    assert abs(data["test"] / data["samples"] - 0.5) < 0.01
    (tmp_path / "bad.toml").write_text("[identify]\ncutof_hz = 8.0\n")
    res = run(log, "--urdf", urdf, "--out", tmp_path / "out2", "--config", tmp_path / "bad.toml")
    assert res.exit_code == 2 and "cutof_hz" in res.output and not (tmp_path / "out2").exists()


def _csv(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.12g}" for v in r) for r in rows) + "\n")
    return path


BAD = {
    "missing torque column": lambda t, q, dq, tau: (HEADER(3).replace(",tau3", ""), np.c_[t, q, dq, tau[:, :2]], "tau3"),
    "misnamed positions": lambda t, q, dq, tau: (HEADER(3).replace("q1,q2,q3", "pos1,pos2,pos3").replace("dpos", "dq"),
                                                 np.c_[t, q, dq, tau], "pos1"),
    "no time column": lambda t, q, dq, tau: (HEADER(3).replace("t,", "time,", 1), np.c_[t, q, dq, tau], "'t'"),
    "time not increasing": lambda t, q, dq, tau: (HEADER(3), np.c_[np.r_[t[:100], t[99], t[101:]], q, dq, tau], "row 102"),
    "too few samples": lambda t, q, dq, tau: (HEADER(3), np.c_[t, q, dq, tau][:12], "parameters"),
    "robot at rest": lambda t, q, dq, tau: (HEADER(3), np.c_[t, 0 * q + 0.2, 0 * dq, 0 * tau + tau[0]], "does not excite"),
    "degrees": lambda t, q, dq, tau: (HEADER(3), np.c_[t, np.rad2deg(q), np.rad2deg(dq), tau], "degrees"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_log_exits_2_naming_the_problem_and_writes_nothing(case, tmp_path, name):
    root, urdf, t, q, dq, tau = case
    header, rows, needle = BAD[name](t, q, dq, tau)
    log = _csv(tmp_path / "log.csv", header, rows)
    res = run(log, "--urdf", urdf, "--out", tmp_path / "out")
    assert res.exit_code == 2, res.output
    assert needle in res.output
    assert not (tmp_path / "out").exists()


def test_nan_row_and_joint_count_are_named(case, tmp_path):
    root, urdf, t, q, dq, tau = case
    rows = np.c_[t, q, dq, tau]
    rows[40, 5] = np.nan
    res = run(_csv(tmp_path / "nan.csv", HEADER(3), rows), "--urdf", urdf, "--out", tmp_path / "out")
    assert res.exit_code == 2 and "row 42" in res.output and "'dq2'" in res.output
    res = run(_csv(tmp_path / "two.csv", HEADER(2), np.c_[t, q[:, :2], dq[:, :2], tau[:, :2]]), "--urdf", urdf,
              "--out", tmp_path / "out")
    assert res.exit_code == 2 and "2 joints" in res.output and "robot has 3" in res.output
    res = run(tmp_path / "none.csv", "--urdf", urdf, "--out", tmp_path / "out")
    assert res.exit_code == 2 and "not found" in res.output
    res = run(tmp_path / "two.csv", "--out", tmp_path / "out")
    assert res.exit_code == 2 and "--robot" in res.output
    assert not (tmp_path / "out").exists()


def test_scenario_nominal_is_the_identified_model(case, tmp_path):
    from fxsmc.scenario import ScenarioError, load

    root, urdf, t, q, dq, tau = case
    log = write_log(tmp_path / "log.csv", t, q, dq, tau)
    assert run(log, "--urdf", urdf, "--out", tmp_path / "id").exit_code == 0
    text = f"""[plant]
model = "robot"
urdf = "{urdf}"
payload_mass = 1.2
payload_com = [0.05, 0.01, 0.02]
friction_viscous = [0.4, 0.3, 0.2]
friction_coulomb = [0.8, 0.6, 0.3]
nominal = {{ urdf = "id/identified.urdf", identify = "id/identify.json" }}
[controller]
type = "fcfsmc"
[reference]
type = "constant"
value = [0.1, 0.2, 0.3]
[simulation]
t_final = 0.01
dt = 1e-3
"""
    (tmp_path / "s.toml").write_text(text)
    sc = load(tmp_path / "s.toml")
    nominal, plant = sc.controller.model, sc.plant
    summary = json.loads((tmp_path / "id" / "identify.json").read_text())
    assert np.allclose(nominal.friction_viscous, [f["viscous"] for f in summary["friction"]])
    # the identified model is the plant (payload and friction included) up to the fit's error;
    # the URDF's misses the payload and the friction
    rng = np.random.default_rng(0)
    for _ in range(5):
        qr, vr = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        M, h, g = plant.terms(qr, vr)
        M0, h0, g0 = nominal.terms(qr, vr)
        Mu, hu, gu = plant.nominal().terms(qr, vr)
        assert np.linalg.norm(g0 - g) < 0.05 * np.linalg.norm(gu - g)
        assert np.linalg.norm(M0 - M) < 0.1 * np.linalg.norm(Mu - M)
    # the issue's short form, the URDF alone: the friction comes from the identify.json of its set
    (tmp_path / "short.toml").write_text(text.replace(', identify = "id/identify.json"', ""))
    short = load(tmp_path / "short.toml").controller.model
    assert np.array_equal(short.friction_viscous, nominal.friction_viscous)
    assert np.array_equal(short.friction_coulomb, nominal.friction_coulomb)
    (tmp_path / "bad.toml").write_text(text.replace('identify = "id/identify.json"', 'identify = "id/none.json"'))
    with pytest.raises(ScenarioError, match=r"\[plant.nominal\] identify: file not found"):
        load(tmp_path / "bad.toml")
    (tmp_path / "bad2.toml").write_text(text.replace("nominal = {{", "nominal = {{").replace('urdf = "id/identified.urdf", ', ""))
    with pytest.raises(ScenarioError, match=r"\[plant.nominal\] urdf is required"):
        load(tmp_path / "bad2.toml")


def identified_scenario(urdf, plant: str = "") -> str:
    """A scenario of the 3-joint arm whose controller's model is the identification in ./id, with
    ``plant`` (TOML lines) added to its [plant] table, tracking a sine."""
    return f"""[plant]
model = "robot"
urdf = "{urdf}"
{plant}nominal = {{ urdf = "id/identified.urdf", identify = "id/identify.json" }}
[reference]
type = "sine"
offset = [0.0, 0.3, 0.2]
amplitude = [0.3, 0.3, 0.3]
omega = [1.0, 1.0, 1.0]
"""


def test_bounds_from_the_identification(case, tmp_path):
    """fxsmc bounds on an identified nominal model: γ from the covariance, b0 from the residuals,
    both far below the bounds the URDF needs against the same plant."""
    from fxsmc.identify.data_bounds import data_bounds, load_summary
    from fxsmc.model_bounds import estimate_bounds
    from fxsmc.scenario import load

    root, urdf, t, q, dq, tau = case
    # rotors (known armature 0.05 kg m^2) keep M(q) away from singular, as on a real arm
    # and a wide, long motion excites the inertias well enough for a small γ
    plant = true_arm(urdf, mass_scale=1.0, armature=0.05)
    t = np.arange(0.0, 20.0, 2e-3)
    q, dq, ddq = trajectory(t, 3, seed=3, amplitude=2.0)
    noisy = torques(plant, q, dq, ddq) + np.random.default_rng(1).normal(0, 0.05, (t.size, 3))
    log = write_log(tmp_path / "log.csv", t, q, dq, noisy)
    (tmp_path / "id.toml").write_text("[identify]\narmature = 0.05\n")
    assert run(log, "--urdf", urdf, "--out", tmp_path / "id", "--config", tmp_path / "id.toml").exit_code == 0
    (tmp_path / "s.toml").write_text(identified_scenario(urdf, """armature = 0.05
payload_mass = 1.2
payload_com = [0.05, 0.01, 0.02]
friction_viscous = [0.4, 0.3, 0.2]
friction_coulomb = [0.8, 0.6, 0.3]
""") + "[simulation]\nt_final = 2.0\ndt = 1e-3\n")
    res = CliRunner().invoke(app, ["bounds", str(tmp_path / "s.toml")])
    assert res.exit_code == 0, res.output
    assert "bounds from the identification" in res.output
    sc = load(tmp_path / "s.toml")
    summary = load_summary(tmp_path / "id" / "identify.json")
    b = data_bounds(sc.plant, sc.controller.model, summary, sc.reference, t_final=2.0)
    urdf_bounds = estimate_bounds(sc.plant, sc.plant.nominal(), sc.reference, t_final=2.0, samples=200, rounds=1)
    assert 0 < b.gamma < 0.2 * urdf_bounds.gamma
    assert np.linalg.norm(summary["max_abs_identified_test"]) <= b.b0 < urdf_bounds.b0
    # γ covers the true plant: ||I - M0 M^-1|| at random states stays below it
    rng = np.random.default_rng(2)
    for _ in range(20):
        qr = rng.uniform(-1.5, 1.5, 3)
        E = np.eye(3) - sc.controller.model.mass_matrix(qr) @ np.linalg.inv(sc.plant.mass_matrix(qr))
        assert np.linalg.norm(E, 2) <= b.gamma


def test_a_log_that_leaves_parameters_free_gives_null_deviations_and_no_data_bounds(case, tmp_path):
    root, urdf, t, _, _, _ = case
    plant = true_arm(urdf, mass_scale=1.0)
    q, dq, ddq = trajectory(t, 3, seed=2, still=(2,))  # joint 3 never moves: its friction is unseen
    log = write_log(tmp_path / "log.csv", t, q, dq, torques(plant, q, dq, ddq))
    (tmp_path / "id.toml").write_text('[identify]\nrank_deficient = "regularize"\n')
    res = run(log, "--urdf", urdf, "--out", tmp_path / "id", "--config", tmp_path / "id.toml")
    assert res.exit_code == 0, res.output
    base = json.loads((tmp_path / "id" / "identify.json").read_text())["base_parameters"]
    free = {name for name, s in zip(base["names"], base["std"]) if s is None}
    assert free == set(base["unexcited"]) == {"fv3", "fc3"}  # the pseudo-inverse said 4e-25 and 0
    k = base["names"].index("fv3")
    assert all(v is None for v in base["covariance"][k]) and all(row[k] is None for row in base["covariance"])
    (tmp_path / "s.toml").write_text(identified_scenario(urdf))
    res = CliRunner().invoke(app, ["bounds", str(tmp_path / "s.toml")])
    assert res.exit_code == 2 and "unexcited" in res.output and "fv3" in res.output, res.output
