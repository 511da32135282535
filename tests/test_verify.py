"""fxsmc verify: sampling, validation, outputs consistent with the rows, dask == local, resume."""

from __future__ import annotations

import json
import shutil
import textwrap

import numpy as np
import pytest

from fxsmc import FCFSMC, TwoLinkArm, paper_reference, simulate
from fxsmc.cli import app
from fxsmc.verify import VerifyError, parse, sample, verify
from fxsmc.verify.batch_rows import plant_parameters
from fxsmc.verify.sweep import journal_path

BOX = dict(starts=48, seed=3, q0=[[-2.0, 2.0], [0.5, 2.5]], dq0=[[-1.0, 1.0], [-2.0, 0.0]])
SCENARIO = """
[controller]
type = "fcfsmc"
[simulation]
t_final = 0.6
dt = 5e-4
integrator = "rk4"
settling_threshold = 1e-2
[verify]
starts = 48
seed = 3
q0 = [[-2.0, 2.0], [0.5, 2.5]]
dq0 = [[-1.0, 1.0], [-2.0, 0.0]]
chunk = 10
"""


@pytest.fixture
def scenario(tmp_path):
    def write(extra: str = "", body: str = SCENARIO):
        path = tmp_path / "sc.toml"
        path.write_text(textwrap.dedent(body) + textwrap.dedent(extra))
        return path
    return write


def test_sampled_starts_lie_in_their_box_and_are_reproducible():
    for sampler in ("sobol", "uniform"):
        cfg = parse(dict(BOX, sampler=sampler, mass_scale=[0.8, 1.2]), 2)
        a, b = sample(cfg), sample(cfg)
        for name, lo, hi in cfg.dimensions:
            assert np.all((a[name] >= lo) & (a[name] <= hi)), name
            assert np.array_equal(a[name], b[name])
            assert np.ptp(a[name]) > 0.5 * (hi - lo)  # the box is covered, not one corner
        other = sample(parse(dict(BOX, sampler=sampler, seed=4), 2))
        assert not np.array_equal(a["q0_1"], other["q0_1"])
    # scrambled Sobol: every one of 16 strata of q0_1 holds exactly 3 of the 48 points
    cfg = parse(dict(BOX, starts=48), 2)
    counts = np.bincount(((sample(cfg)["q0_1"] + 2.0) / 4.0 * 16).astype(int), minlength=16)
    assert counts.tolist() == [3] * 16


@pytest.mark.parametrize("change, words", [
    ({"q0": [[2.0, -2.0], [0.0, 1.0]]}, "q0[0] = [2.0, -2.0]: low must be <= high"),
    ({"q0": [[0.0, 1.0]]}, "q0 must be a list of 2 ranges"),
    ({"dq0": [[0.0, 1.0], [0.0]]}, "dq0[1] must be a range"),
    ({"starts": 0}, "starts must be >= 1"),
    ({"starts": 10**7}, "pass --yes"),
    ({"sampler": "halton"}, "sampler must be one of"),
    ({"seeds": 1}, "unknown key(s) ['seeds']"),
    ({"mass_scale": [0.0, 1.0]}, "mass_scale = [0.0, 1.0]: values must be > 0"),
    ({"payload_mass": [-1.0, 1.0]}, "payload_mass"),
    ({"disturbance_scale": [2.0, 1.0]}, "disturbance_scale = [2.0, 1.0]: low must be <= high"),
])
def test_bad_verify_tables_name_the_key(change, words):
    with pytest.raises(VerifyError) as err:
        parse(dict(BOX, **change), 2)
    assert words in str(err.value)
    assert parse(dict(BOX, starts=10**7), 2, yes=True).starts == 10**7


def test_mass_scale_and_payload_make_the_plant_of_each_run():
    arm = TwoLinkArm.paper_true()
    pars = plant_parameters(arm, {"mass_scale": np.array([1.1, 0.9]), "payload_mass": np.array([0.0, 2.0])}, 2)
    assert np.array_equal(pars[0], arm.scaled(1.1).params())
    assert np.array_equal(pars[1], arm.scaled(0.9).replace(m2=0.9 * arm.m2 + 2.0).params())


def _rows(path):
    import csv

    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return rows


def test_verify_json_agrees_with_runs_csv_and_each_row_with_simulate(scenario, tmp_path):
    out = tmp_path / "out"
    s = verify(scenario(), out)
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert files == ["peak_torque_vs_error.png", "report.html", "runs.csv", "scenario.toml", "settling_histogram.png",
                     "settling_vs_error.png", "verify.json"]
    data = json.loads((out / "verify.json").read_text())
    for key in ("starts", "settled_fraction", "settling_time", "bound", "worst", "peak_torque",
                "throughput_traj_steps_per_s", "wall_time_s"):
        assert key in data
    rows = _rows(out / "runs.csv")
    assert len(rows) == data["starts"] == 48 and [int(r["run"]) for r in rows] == list(range(48))
    st = np.array([float(r["settling_time"]) for r in rows])
    settled = np.isfinite(st)
    assert data["settled_fraction"] == settled.mean()
    assert data["settling_time"]["max"] == st[settled].max()
    assert data["settling_time"]["p50"] == pytest.approx(np.median(st[settled]))
    assert data["worst"]["settling_time"] == data["settling_time"]["max"]
    assert data["peak_torque"]["max"] == max(float(r["peak_torque"]) for r in rows if r["status"] != "diverged")
    assert data["bound"]["applies"] and data["bound"]["T_max"] == pytest.approx(data["bound"]["T_r"] + data["bound"]["T_s"])
    assert sum(data["status_counts"].values()) == 48
    # the worst row is the closed loop simulate() runs from that start (the sweep runs the batch's
    # lane path, equal to the generic loop up to rounding: the same sample, or the next)
    w = data["worst"]
    r = simulate(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), q0=w["q0"], dq0=w["dq0"], t_final=0.6,
                 dt=5e-4, settling_threshold=1e-2)
    assert max(r.metrics.settling_time) == pytest.approx(w["settling_time"], abs=5e-4)
    assert not journal_path(out).exists()
    assert s["run"]["chunks"] == 5


def test_dask_equals_local_and_resume_equals_an_uninterrupted_run(scenario, tmp_path):
    path = scenario()
    verify(path, tmp_path / "local")
    verify(path, tmp_path / "dask", backend="dask")
    ref = (tmp_path / "local" / "runs.csv").read_text()
    assert (tmp_path / "dask" / "runs.csv").read_text() == ref
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        verify(path, tmp_path / "remote", backend="dask", scheduler=cluster.scheduler_address)
    assert (tmp_path / "remote" / "runs.csv").read_text() == ref

    class Stop(Exception):
        pass

    def interrupt(done, total, runs, seconds):
        if done >= 3:
            raise Stop

    out = tmp_path / "resumed"
    with pytest.raises(Stop):
        verify(path, out, progress=interrupt)
    assert not out.exists()  # nothing half-written: only the journal beside it
    assert journal_path(out).read_text().count("\n") == 2 + 30  # stamp, header, 3 chunks of 10
    with journal_path(out).open("a") as fh:
        fh.write("31,0.1,0.2")  # a torn line from the moment of the interruption
    s = verify(path, out, resume=True)
    assert s["run"]["resumed_chunks"] == 3
    assert (out / "runs.csv").read_text() == ref
    # a journal of another sweep is not continued
    shutil.rmtree(out)
    with pytest.raises(Stop):
        verify(path, out, progress=interrupt)
    with pytest.raises(VerifyError, match="other settings"):
        verify(scenario("", SCENARIO.replace("seed = 3", "seed = 4")), out, resume=True)


def test_fixed_time_law_settles_below_T_max_on_sampled_starts(tmp_path):
    """The paper's scenario box (|q0| <= 3 rad, |dq0| <= 5 rad/s), 64 Sobol starts, 3 s horizon."""
    path = tmp_path / "paper.toml"
    path.write_text(textwrap.dedent("""
        [controller]
        type = "fcfsmc"
        [simulation]
        t_final = 3.0
        dt = 1e-4
        [verify]
        starts = 64
        q0 = [[-3.0, 3.0], [-3.0, 3.0]]
        dq0 = [[-5.0, 5.0], [-5.0, 5.0]]
        """))
    s = verify(path, tmp_path / "out")
    assert s["settled_fraction"] == 1.0
    assert s["settling_time"]["max"] < s["bound"]["T_max"]
    assert s["above_T_max"] == 0


def test_search_reports_a_start_in_the_box_whose_settling_time_simulate_confirms(scenario, tmp_path):
    s = verify(scenario().parent / "sc.toml", tmp_path / "out", search=True, search_maxiter=3, search_popsize=3)
    f = s["search"]
    for x, (lo, hi) in zip(f["q0"] + f["dq0"], BOX["q0"] + BOX["dq0"]):
        assert lo <= x <= hi
    r = simulate(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), q0=f["q0"], dq0=f["dq0"], t_final=0.6, dt=5e-4,
                 settling_threshold=1e-2)
    if f["settled"]:
        assert max(r.metrics.settling_time) == pytest.approx(f["settling_time"], abs=5e-4)
        assert f["vs_sampled_worst"] == pytest.approx(f["settling_time"] - s["worst"]["settling_time"])
    else:  # the search found a start that does not settle within the horizon: simulate agrees
        assert None in r.metrics.settling_time and f["settling_time"] is None and f["status"] == "not-settled"
    assert json.loads((tmp_path / "out" / "verify.json").read_text())["search"]["evaluations"] == f["evaluations"]


def test_non_fcfsmc_law_says_the_bound_does_not_apply(scenario, tmp_path):
    s = verify(scenario(body=SCENARIO.replace('type = "fcfsmc"', 'type = "nftsmc"').replace("starts = 48", "starts = 4")),
               tmp_path / "out")
    assert s["bound"]["applies"] is False and s["bound"]["T_max"] is None and "FCFSMC only" in s["bound"]["note"]


@pytest.mark.parametrize("args, words", [
    (["--backend", "dask", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler tcp://127.0.0.1:9: no dask scheduler"),
    (["--backend", "spark"], "--backend must be"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler needs --backend dask"),
])
def test_cli_errors_exit_2_and_write_nothing(scenario, tmp_path, args, words):
    from typer.testing import CliRunner

    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["verify", str(scenario()), "--out", str(out), *args])
    assert res.exit_code == 2, res.output
    assert words in " ".join(res.output.split())
    assert not out.exists()
    bad = scenario(body=SCENARIO.replace("[-2.0, 2.0]", "[2.0, -2.0]"))
    res = CliRunner().invoke(app, ["verify", str(bad), "--out", str(out)])
    assert res.exit_code == 2 and "q0[0]" in res.output and not out.exists()


def test_fixed_time_study_flattens_for_the_fixed_time_laws_and_grows_for_nftsmc(tmp_path, monkeypatch):
    from fxsmc.experiments import fixed_time

    monkeypatch.setattr(fixed_time, "NORMS", np.array([1e-2, 1.0, 1e2]))
    r = fixed_time.run(tmp_path, t_final=6.0, dt=1e-4)
    st = {name: r["laws"][name]["settling_time"] for name in fixed_time.LAWS}
    for name in ("fcfsmc", "fixed-tsmc"):
        assert st[name][2] < 2.0 < r["bound"]["T_max"]  # 100 rad: still under 2 s
        assert st[name][2] < 2.0 * st[name][1]
    assert st["nftsmc"][2] > st["nftsmc"][1] + 2.0  # finite time: grows with the error
    assert r["laws"]["fcfsmc"]["peak_torque"][2] > 1e6  # and the torque a motor would need
    assert sorted(r["files"]) == ["fixed_time.json", "fixed_time_vs_error.png"]
