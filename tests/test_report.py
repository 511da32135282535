"""report.html and replay.html without a browser: what the pages hold, read back from their HTML,
and the replay's poses against independent kinematics (the closed form of the two-link arm,
Pinocchio on the plant's own model for the Panda). The browser tests are test_report_browser.py."""

from __future__ import annotations

import json
import math
import re
import shutil
from html.parser import HTMLParser

import _report_sets
import numpy as np
import pytest
from typer.testing import CliRunner

from fxsmc.report import REPORT, ReportError, rebuild, write_report
from fxsmc.report.replay import MAX_FRAMES, frame_indices
from fxsmc.report.tables import fmt, lookup


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    return _report_sets.sets(tmp_path_factory.getbasetemp() / "report-sets")


class Cells(HTMLParser):
    """The numeric cells (data-src, data-path, text) and every URL-bearing attribute of a page."""

    def __init__(self):
        super().__init__()
        self.cells, self.urls, self._open = [], [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a:
                self.urls.append(a[key])
        if tag == "td" and "data-src" in a:
            self._open = [a["data-src"], a["data-path"], ""]

    def handle_data(self, data):
        if self._open is not None:
            self._open[2] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._open is not None:
            self.cells.append(tuple(self._open))
            self._open = None


def parse(path) -> Cells:
    p = Cells()
    p.feed(path.read_text())
    return p


@pytest.mark.parametrize("kind", list(_report_sets.WRITERS))
def test_every_command_writes_a_self_contained_report(sets, kind):
    folder = sets[kind]
    page = parse(folder / REPORT)
    assert page.cells, "no table of numbers"
    for src, path, text in page.cells:
        value = lookup(json.loads((folder / src).read_text()), path)
        assert text == fmt(value), (src, path)
    # nothing but data URLs, anchors and the files of the set
    for url in page.urls:
        assert url.startswith(("data:image/png;base64,", "#")) or (folder / url).is_file(), url
    html = (folder / REPORT).read_text()
    assert "fxsmc " in html and re.search(r"source [0-9a-f]{16}", html)
    assert not re.search(r"https?://", html.replace("http-equiv", ""))


def test_simulate_report_has_every_joint_and_the_scenario_as_written(sets):
    folder = sets["panda"]
    cells = {(s, p) for s, p, _ in parse(folder / REPORT).cells}
    for i in range(7):
        for key in ("settling_time", "torque_min", "torque_max", "chattering", "mae_per_joint"):
            assert ("metrics.json", f"{key}/{i}") in cells
    html = (folder / REPORT).read_text()
    scenario = (folder / "scenario.toml").read_text()
    assert 'robot = "panda"' in scenario and 'robot = &quot;panda&quot;' not in html and 'robot = "panda"' in html
    assert "URDF effort limits" in html  # the Panda's limits, against which the torque range is shown
    assert (folder / "replay.html").is_file() and 'href="replay.html"' in html


def test_compare_report_has_every_law(sets):
    folder = sets["compare"]
    data = json.loads((folder / "compare.json").read_text())
    cells = {(s, p) for s, p, _ in parse(folder / REPORT).cells}
    for law, m in data["controllers"].items():
        assert ("compare.json", f"controllers/{law}/total_variation") in cells
        for i in range(len(m["settling_time"])):
            assert ("compare.json", f"controllers/{law}/torque_max/{i}") in cells


def test_verify_and_tune_reports_hold_their_headlines(sets):
    v = parse(sets["verify"] / REPORT).cells
    assert ("verify.json", "bound/T_max") in {(s, p) for s, p, _ in v}
    assert ("verify.json", "settling_time/p99") in {(s, p) for s, p, _ in v}
    t = json.loads((sets["tune"] / "tune.json").read_text())
    html = (sets["tune"] / REPORT).read_text()
    cells = {(s, p) for s, p, _ in parse(sets["tune"] / REPORT).cells}
    assert len([p for s, p in cells if re.fullmatch(r"pareto/\d+/trial", p)]) == len(t["pareto"])
    if t["chosen"] is not None:
        assert html.count('<tr class="chosen">') == 1


def test_text_from_the_scenario_is_escaped(sets, tmp_path):
    src = sets["simulate"]
    scenario = tmp_path / "s.toml"
    scenario.write_text((src / "scenario.toml").read_text() + '\n# </pre><script>window.bad = 1</script> & "q"\n')
    out = tmp_path / "set"
    shutil.copytree(src, out)
    write_report(out, scenario=scenario)
    html = (out / REPORT).read_text()
    assert "<script>window.bad" not in html and "&lt;/pre&gt;&lt;script&gt;window.bad = 1&lt;/script&gt; &amp;" in html


def test_fxsmc_report_rebuilds_a_set_and_keeps_its_files(sets, tmp_path):
    from fxsmc.cli import app

    out = tmp_path / "set"
    shutil.copytree(sets["simulate"], out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.name not in ("report.html", "replay.html")}
    (out / "report.html").unlink()
    (out / "replay.html").unlink()
    res = CliRunner().invoke(app, ["report", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "report.html").is_file() and (out / "replay.html").is_file()
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in before} == before
    assert parse(out / REPORT).cells


def test_fxsmc_report_refuses_what_is_not_an_output_set(tmp_path):
    from fxsmc.cli import app

    res = CliRunner().invoke(app, ["report", str(tmp_path / "missing")])
    assert res.exit_code == 2 and "FOLDER" in res.output and "no such folder" in res.output
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "metrics.json").write_text("{}")
    res = CliRunner().invoke(app, ["report", str(tmp_path / "plain")])
    assert res.exit_code == 2 and "not an fxsmc output set" in res.output
    with pytest.raises(ReportError, match="no output set files"):
        marker = tmp_path / "empty"
        marker.mkdir()
        (marker / ".fxsmc-output").write_text("")
        rebuild(marker)


@pytest.mark.parametrize("samples", [1, 2, 239, 240, 241, 50_001])
def test_frame_indices_keep_the_first_and_the_last_sample(samples):
    k = frame_indices(samples)
    assert k[0] == 0 and k[-1] == samples - 1 and len(k) <= MAX_FRAMES and np.all(np.diff(k) > 0)


def test_two_link_poses_follow_the_closed_form():
    from fxsmc import TwoLinkArm
    from fxsmc.report.arm import geometry

    arm = TwoLinkArm.paper_true()
    q = np.random.default_rng(3).uniform(-3, 3, (20, 2))
    poses, tip = geometry(arm).poses(q)
    elbow = arm.l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], 1)
    end = elbow + arm.l2 * np.stack([np.cos(q.sum(1)), np.sin(q.sum(1))], 1)
    np.testing.assert_allclose(tip[:, :2], end, atol=1e-5)
    np.testing.assert_allclose(poses[:, 0, :2], elbow / 2, atol=1e-5)  # link 1's box is centred on it
    np.testing.assert_allclose(poses[:, 1, :2], (elbow + end) / 2, atol=1e-5)
    angle = 2 * np.arctan2(poses[:, 1, 5], poses[:, 1, 6])  # rotation about z
    np.testing.assert_allclose(np.cos(angle), np.cos(q.sum(1)), atol=1e-5)


def test_panda_replay_uses_its_meshes_placed_as_pinocchio_places_them(tmp_path, monkeypatch):
    pin = pytest.importorskip("pinocchio")
    from fxsmc.plants import RobotArm
    from fxsmc.plants.robot import example_urdf
    from fxsmc.report import arm
    from fxsmc.report.arm import MAX_TRIANGLES, geometry

    monkeypatch.setenv("FXSMC_CACHE_DIR", str(tmp_path))
    panda = RobotArm.example("panda")
    geo = geometry(panda)
    cached = list((tmp_path / "replay").glob("*.npz"))
    assert len(cached) == 1
    again = geometry(panda)  # from the cache: the same shapes
    assert all(np.array_equal(a.positions, b.positions) and np.array_equal(a.indices, b.indices)
               for a, b in zip(geo.shapes, again.shapes))
    assert len(geo.shapes) == 11  # link0..link7, hand, two fingers: the URDF's visual meshes
    assert all(s.positions is not None and 0 < len(s.indices) <= MAX_TRIANGLES for s in geo.shapes)
    assert all(s.indices.max() < len(s.positions) for s in geo.shapes)
    # independently: the full URDF (fingers free, at 0) and Pinocchio's own geometry placements
    urdf, _ = example_urdf("panda")
    full = pin.buildModelFromUrdf(urdf)
    visual = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.VISUAL, package_dirs=arm._package_dirs(urdf))
    data, gdata = full.createData(), pin.GeometryData(visual)
    q = np.random.default_rng(4).uniform(-1, 1, (4, 7))
    poses, tool = geo.poses(q)
    for k in range(len(q)):
        config = pin.neutral(full)
        config[:7] = q[k]
        pin.forwardKinematics(full, data, config)
        pin.updateGeometryPlacements(full, data, visual, gdata)
        for j, placement in enumerate(gdata.oMg):
            np.testing.assert_allclose(poses[k, j, :3], placement.translation, atol=1e-5)
            quat = pin.Quaternion(placement.rotation).coeffs()
            assert abs(abs(float(np.dot(poses[k, j, 3:], quat))) - 1) < 1e-5  # the same rotation
        np.testing.assert_allclose(tool[k], data.oMi[7].translation, atol=1e-5)
    assert not np.allclose(poses[0], poses[1])


def test_fmt_and_lookup():
    assert fmt(None) == "—" and fmt(0.000123456) == "0.0001235" and fmt(3) == "3" and fmt(True) == "yes"
    assert lookup({"a": [{"b": 2.5}]}, "a/0/b") == 2.5
    assert math.isclose(float(fmt(1234567.0)), 1234567.0, rel_tol=5e-4)


def test_identify_report_shows_the_identification_read_back_from_its_json(tmp_path):
    """fxsmc identify's set: torque errors per joint before and after, friction, every base
    parameter with its deviation, each number equal to identify.json's."""
    import _identify_cases as cases

    from fxsmc.identify.outputs import write_outputs
    from fxsmc.identify.run import identify
    from fxsmc.plants.robot import RobotArm

    urdf = cases.write_arm3(tmp_path)
    t = np.arange(0.0, 6.0, 2e-3)
    q, dq, ddq = cases.trajectory(t, 3, seed=4)
    log = cases.write_log(tmp_path / "log.csv", t, q, dq, cases.torques(cases.true_arm(urdf), q, dq, ddq))
    out = tmp_path / "ident"
    write_outputs(identify(log, RobotArm.from_urdf(urdf)), out)
    data = json.loads((out / "identify.json").read_text())
    page = parse(out / REPORT)
    for src, path, text in page.cells:
        assert src == "identify.json" and text == fmt(lookup(data, path)), path
    cells = {p for _, p, _ in page.cells}
    assert {f"rms_identified/test/{i}" for i in range(3)} | {f"rms_urdf/test/{i}" for i in range(3)} <= cells
    assert {f"friction/{i}/viscous" for i in range(3)} <= cells
    assert {f"base_parameters/std/{k}" for k in range(len(data["base_parameters"]["names"]))} <= cells
    assert not any(p.startswith("base_parameters/covariance") for p in cells)  # a matrix stays in the file


def test_a_set_of_json_lists_is_reported(tmp_path):
    """fxsmc reproduce writes table3.json as a list of rows: its report lists every row's numbers
    (the main job's set), while a JSON that is neither an object nor a list is refused by name."""
    from fxsmc._io import output_set, write_json

    rows = [{"row": "FCFSMC", "settling_time_1": 1.048, "settling_time_2": 0.887}, {"row": "NFTSMC", "settling_time_1": 2.5}]
    with output_set(tmp_path / "out", keep_others=True) as tmp:
        write_json(tmp / "table3.json", rows)
        write_report(tmp)
    page = parse(tmp_path / "out" / REPORT)
    assert {("table3.json", "0/settling_time_1"), ("table3.json", "1/settling_time_1")} <= {(s, p) for s, p, _ in page.cells}
    (tmp_path / "out" / "table3.json").write_text("3.5")
    from fxsmc import ParameterError

    with pytest.raises(ParameterError, match="table3.json"):
        rebuild(tmp_path / "out")


def test_fxsmc_report_resolves_the_scenarios_files_where_it_was_written(tmp_path, monkeypatch):
    # the set's scenario.toml names ref.csv relative to the scenario's folder, not to the set:
    # a rebuild from another working folder must still build the scenario (limits, replay)
    from fxsmc.cli import app

    folder = tmp_path / "project"
    folder.mkdir()
    ts = np.linspace(0.0, 1.0, 11)
    (folder / "ref.csv").write_text("t,q1,q2\n" + "".join(f"{t},{0.2 * t},{1 + 0.5 * t}\n" for t in ts))
    (folder / "s.toml").write_text('[reference]\ntype = "table"\nfile = "ref.csv"\n'
                                   '[simulation]\nt_final = 0.05\ndt = 1e-4\ntorque_limit = 40.0\n')
    out = tmp_path / "set"
    monkeypatch.chdir(folder)
    assert CliRunner().invoke(app, ["simulate", "s.toml", "--out", str(out)]).exit_code == 0
    (out / "report.html").unlink()
    (out / "replay.html").unlink()
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["report", "set"])
    assert res.exit_code == 0, res.output
    page = (out / "report.html").read_text()
    assert "does not build here" not in page
    assert "[simulation] torque_limit, applied" in page and (out / "replay.html").is_file()
    assert ".scenario-folder" not in page  # bookkeeping, not a data file
