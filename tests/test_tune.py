"""fxsmc tune: the [tune] table, the search, its constraints, its study and its outputs.

Small budgets (a few trials of a few short runs) keep this under a minute; the worked cases and
the timings are in docs/tuning.md and benchmarks/bench_tune.py.
"""

import hashlib
import json
import tomllib

import numpy as np
import pytest
import tomli_w
from typer.testing import CliRunner

from fxsmc.cli import app
from fxsmc.scenario import build
from fxsmc.simulation import simulate_batch
from fxsmc.tune import OBJECTIVES, PLANT_BOUNDS, TuneError, parse_tune, plan
from fxsmc.tune.choose import choose
from fxsmc.tune.objectives import aggregate, constraints
from fxsmc.tune.problem import law_parameters
from fxsmc.tune.study import pareto_indices

LIMIT = [60.0, 40.0]  # tight enough that part of the space leaves it


def scenario(**tune):
    """The Section 5 stand-in, shortened: 2 s, 0.5 ms RK4 step, 5 ms loop, 17-bit encoder."""
    return {
        "plant": {"model": "cobot"},
        "controller": {"type": "fcfsmc", "b0": 18.0, "b1": 5.0, "b2": 8.0, "m1": 1.3, "m2": 2.1,
                       "K0": 1.2, "K1": 1.2, "K2": 1.2, "k": 1.0},
        "reference": {"type": "experiment"},
        "simulation": {"t_final": 2.0, "dt": 5e-4, "integrator": "rk4", "control_period": 5e-3,
                       "torque_limit": [157.0, 54.0], "settling_threshold": 1e-2},
        "sensor": {"encoder_bits": 17, "velocity": "difference"},
        "tune": {"trials": 10, "seed": 3, "starts": 20, "torque_limit": LIMIT, "q0": [[-0.3, 0.3], [-0.3, 0.3]],
                 "dq0": [[-0.3, 0.3], [-0.3, 0.3]],
                 "space": {"s0": [0.05, 2.0, "log"], "K0": [0.5, 40.0, "log"], "K1": [0.5, 5.0]}, **tune},
    }


def write(path, data):
    path.write_text(tomli_w.dumps(data))
    return path


def cli(*args):
    return CliRunner().invoke(app, ["tune", *map(str, args)])


def said(res) -> str:
    """The command's output with Rich's line wrapping undone."""
    return " ".join(res.output.split())


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    root = tmp_path_factory.mktemp("tune")
    path = write(root / "sc.toml", scenario())
    res = cli(path, "--out", root / "out")
    assert res.exit_code == 0, res.output
    return path, root / "out", json.loads((root / "out" / "tune.json").read_text())


def test_outputs_and_public_keys(tuned):
    _, out, report = tuned
    assert {"trials", "feasible", "pareto", "chosen", "held_out"} <= report.keys()
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == {"tune.json", "pareto.png", "best.toml", "study.db",
                                                                                "report.html", "scenario.toml"}
    assert report["trials"] == 10 and 0 < report["feasible"] < 10  # the limit bites: not a vacuous constraint
    assert report["chosen"]["params"] in [p["params"] for p in report["pareto"]]
    assert set(report["chosen"]["objectives"]) == {"settling_time", "chattering"}


def test_feasibility_constraint_honoured_on_held_out_starts(tuned):
    _, _, report = tuned
    assert report["pareto"]
    for point in report["pareto"]:
        assert point["constraints"]["torque"] <= 0 and point["constraints"]["unsettled"] == 0
        assert point["held_out"]["constraints"]["torque"] <= 0  # per joint: |tau_i| <= limit_i
        assert point["held_out"]["peak_torque"] <= max(LIMIT)


def test_front_is_non_dominated_and_chosen_is_the_knee(tuned):
    _, _, report = tuned
    pts = np.array([[p["objectives"][k] for k in ("settling_time", "chattering")] for p in report["pareto"]])
    for i, a in enumerate(pts):
        assert not any(np.all(b <= a) and np.any(b < a) for j, b in enumerate(pts) if j != i)
    k = choose(pts, ("settling_time", "chattering"))
    assert report["pareto"][k]["params"] == report["chosen"]["params"]


def test_best_toml_simulates_to_the_reported_objectives(tuned):
    path, out, report = tuned
    best = tomllib.loads((out / "best.toml").read_text())
    assert "tune" not in best
    for k, v in report["chosen"]["params"].items():
        assert best["controller"][k] == v
    sc = build(best)
    p = plan(path, out)
    run = {k: v for k, v in sc.simulation.items() if k not in ("q0", "dq0")}
    batch = simulate_batch(sc.plant, sc.controller, sc.reference, sc.disturbance, q0s=p.starts[0], dq0s=p.starts[1],
                           sensor=sc.sensor, **run)
    got = aggregate(batch, 1.8)  # settled by 90 % of the 2 s horizon
    for k, v in report["chosen"]["objectives"].items():
        assert got[k] == pytest.approx(v, rel=1e-12)
    assert constraints(batch, np.array(LIMIT), 1.8)["torque"] <= 0
    res = CliRunner().invoke(app, ["simulate", str(out / "best.toml"), "--out", str(out.parent / "sim")])
    assert res.exit_code == 0, res.output


def test_resume_continues_the_same_study(tuned, tmp_path):
    import optuna

    path, out, report = tuned
    url = f"sqlite:///{out / 'study.db'}"
    before = [t.params for t in optuna.load_study(study_name="fxsmc-tune-fcfsmc", storage=url).trials]
    res = cli(path, "--out", out, "--resume", "--trials", 3)
    assert res.exit_code == 0, res.output
    after = json.loads((out / "tune.json").read_text())
    assert after["trials"] == report["trials"] + 3
    trials = optuna.load_study(study_name="fxsmc-tune-fcfsmc", storage=url).trials
    assert [t.params for t in trials[: len(before)]] == before and [t.number for t in trials] == list(range(len(trials)))


def test_study_of_another_scenario_is_refused_and_untouched(tuned, tmp_path):
    path, out, _ = tuned
    digest = hashlib.sha256((out / "study.db").read_bytes()).hexdigest()
    other = write(tmp_path / "other.toml", scenario(seed=4))
    res = cli(other, "--out", out, "--resume")
    assert res.exit_code == 2 and "made from another scenario" in said(res)
    res = cli(path, "--out", out)  # the same scenario without --resume: refused too
    assert res.exit_code == 2 and "--resume" in said(res)
    assert hashlib.sha256((out / "study.db").read_bytes()).hexdigest() == digest


@pytest.mark.parametrize("name", sorted(PLANT_BOUNDS))
def test_plant_bounds_are_not_tunable(name):
    with pytest.raises(TuneError, match=f"{name} is a bound of the plant .*not tuned"):
        parse_tune({"space": {name: [0.5, 1.0]}}, "fcfsmc" if name != "b2" else "nftsmc", 2, [157.0, 54.0])


@pytest.mark.parametrize(
    "change, message",
    [
        ({"space": {"s0": [0.5, 0.1]}}, "space.s0 is inverted"),
        ({"space": {"s0": [0.5, 0.5]}}, "space.s0 is empty"),
        ({"space": {"p": [0.2, 1.2]}}, "leaves the admissible range 0 < p < 1 (eq. 15)"),
        ({"space": {"K9": [1.0, 2.0]}}, "unknown gain 'K9' for fcfsmc; tunable gains: p, q, r, k, K0, K1, K2, s0, delta"),
        ({"objectives": ["speed"]}, "unknown objective 'speed'; valid: " + ", ".join(OBJECTIVES)),
        ({"torque_limit": [157.0, 54.0, 10.0]}, "torque_limit must have 2 entries"),
        ({"q0": [[0.5, -0.5], [0.0, 0.0]]}, "q0[0] is inverted"),
        ({"q0": [[], [0.0, 0.0]]}, "q0[0] must be a range [low, high]"),
        ({"trails": 10}, "unknown key 'trails'"),
    ],
)
def test_bad_tune_table_exits_2_and_writes_nothing(tmp_path, change, message):
    path = write(tmp_path / "bad.toml", scenario(**change))
    res = cli(path, "--out", tmp_path / "out")
    assert res.exit_code == 2 and message in said(res), res.output
    assert not (tmp_path / "out").exists()


def test_unopenable_storage_and_bad_options(tmp_path):
    path = write(tmp_path / "sc.toml", scenario())
    for args, message in [(["--storage", "sqlite:////no/such/dir/x.db"], "cannot be opened"),
                          (["--storage", "nosuchdb://x"], "cannot be opened"),
                          (["--prefer", "energy"], "not an objective of this study"),
                          (["--controllers", "fcfsmc,pd-gravity"], "tunable laws: fcfsmc, fixed-tsmc, sfsmc, nftsmc")]:
        res = cli(path, "--out", tmp_path / "out", *args)
        assert res.exit_code == 2 and message in said(res), res.output
        assert not (tmp_path / "out").exists()


def test_invalid_gain_combination_is_an_infeasible_trial(tmp_path):
    p = plan(write(tmp_path / "sc.toml", scenario(space={})), tmp_path / "out", controllers=["nftsmc"])
    ev = p.problems["nftsmc"].evaluate({"Gamma1": 1.2, "Gamma2": 1.5}, p.starts)  # Gamma1 > Gamma2 violated
    assert not ev.feasible and "Gamma1 must satisfy Gamma1 > Gamma2" in ev.message


def test_starts_are_relative_fresh_and_inside_the_ranges(tmp_path):
    p = plan(write(tmp_path / "sc.toml", scenario()), tmp_path / "out")
    q_d0, dq_d0, _ = build({k: v for k, v in scenario().items() if k != "tune"}).reference.evaluate(0.0)
    (q, dq), (hq, hdq) = p.starts, p.held_out
    for a, centre in ((q, q_d0), (dq, dq_d0), (hq, q_d0), (hdq, dq_d0)):
        assert a.shape == (20, 2) and np.all(np.abs(a - centre) <= 0.3 + 1e-12)
    corners = np.abs(np.hstack([q - q_d0, dq - dq_d0])[:16])  # the box's 16 vertices come first
    assert np.allclose(corners, 0.3) and len({tuple(np.sign(c)) for c in np.hstack([q - q_d0, dq - dq_d0])[:16]}) == 16
    assert not any(np.allclose(a, b) for a in np.hstack([q, dq]) for b in np.hstack([hq, hdq]))


def test_vertices_need_room():
    with pytest.raises(TuneError, match="vertices = true needs starts >= 16"):
        parse_tune({"starts": 8, "vertices": True, "q0": [[-1, 1]] * 2, "dq0": [[-1, 1]] * 2}, "fcfsmc", 2, 10.0)
    assert not parse_tune({"starts": 8, "q0": [[-1, 1]] * 2, "dq0": [[-1, 1]] * 2}, "fcfsmc", 2, 10.0).vertices


def test_pareto_indices_agree_with_a_sweep():
    rng = np.random.default_rng(0)
    pts = rng.random((200, 2))
    order = np.lexsort((pts[:, 1], pts[:, 0]))  # sweep by the first objective: keep strict new minima of the second
    sweep, best = [], np.inf
    for i in order:
        if pts[i, 1] < best:
            sweep.append(i)
            best = pts[i, 1]
    assert sorted(pareto_indices(pts)) == sorted(sweep)


def test_knee_and_prefer():
    pts = np.array([[0.0, 10.0], [0.3, 3.0], [1.0, 0.0]])
    assert choose(pts, ("a", "b")) == 1
    assert choose(pts, ("a", "b"), prefer="a") == 0 and choose(pts, ("a", "b"), prefer="b") == 2


def test_other_law_keeps_the_shared_parameters():
    table = scenario()["controller"]
    assert law_parameters(table, "sfsmc") == {"b0": 18.0, "b1": 5.0, "m1": 1.3, "m2": 2.1, "K1": 1.2, "K2": 1.2,
                                              "switching": "boundary-layer"}
    assert "K0" not in law_parameters(table, "nftsmc") and law_parameters(table, "nftsmc")["b2"] == 8.0


def test_comparison_tunes_each_law_on_the_same_held_out_starts(tmp_path):
    path = write(tmp_path / "sc.toml", scenario(trials=3, space={}))
    res = cli(path, "--out", tmp_path / "out", "--controllers", "fcfsmc,nftsmc")
    assert res.exit_code in (0, 1), res.output
    report = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert [r["law"] for r in report["comparison"]] == ["fcfsmc", "nftsmc"]
    nftsmc = report["laws"]["nftsmc"]
    assert nftsmc["trials"] == 3 and set(nftsmc["space"]) == {"Gamma1", "Gamma2", "M1", "M2", "s0"}
    table = (tmp_path / "out" / "compare_tuned.md").read_text()
    assert "| fcfsmc |" in table and "| nftsmc |" in table


def test_trials_zero_rewrites_the_outputs_of_the_study(tuned):
    path, out, _ = tuned
    n = json.loads((out / "tune.json").read_text())["trials"]
    res = cli(path, "--out", out, "--resume", "--trials", 0, "--prefer", "chattering")
    assert res.exit_code == 0, res.output
    report = json.loads((out / "tune.json").read_text())
    assert report["trials"] == n and report["chosen"]["rule"] == "prefer chattering"
    assert report["chosen"]["objectives"]["chattering"] == min(p["objectives"]["chattering"] for p in report["pareto"])
    assert report["chosen"]["s0_rule"] > 0
    # the layer's stability in the scenario's loop, per point, consistent with its own numbers
    for point in report["pareto"]:
        layer = point["layer_stability"]
        assert layer["applies"] and layer["stable"] == (layer["gain"] < layer["critical_gain"])
        assert layer["gain"] == pytest.approx(point["s0_rule"] / point["params"]["s0"], rel=1e-12)
    assert report["chosen"]["layer_stability"] in [p["layer_stability"] for p in report["pareto"]]


def test_boundary_layer_rule_is_t_lambda_u(tmp_path):
    from fxsmc.tune.rule import boundary_layer_rule, switching_gain_on_reference

    p = plan(write(tmp_path / "sc.toml", scenario()), tmp_path / "out")
    pr = p.problems["fcfsmc"]
    c = pr.controller({})
    u = switching_gain_on_reference(c, pr.reference, 2.0)
    # eq. (34) by hand at t = 0: q_d(0) = [pi/4 sin 0.1, 0], tau = G0 + M0 ddq_d there, gamma = 0.8/3.4
    assert (1.0 + 18.0) / (1 - 0.8 / 3.4) < u < (1.0 + 18.0 + 5.0 * 1.2 + 0.8 / 3.4 * 30.0) / (1 - 0.8 / 3.4)
    lam = pr.plant.inverse_mass_eigenvalue_range()[1]
    assert boundary_layer_rule(c, pr.plant, pr.reference, 5e-3, 2.0) == pytest.approx(5e-3 * lam * u, rel=1e-12)


def test_a_run_that_enters_the_band_at_the_end_has_not_settled():
    from types import SimpleNamespace

    from fxsmc.tune.objectives import deadline

    def batch(t_settle):
        st = np.array([[0.5, t_settle]])
        return SimpleNamespace(settling_time=st, settled=np.isfinite(st).all(axis=1) & True, status=np.array(["ok"]),
                               chattering=np.ones((1, 2)), total_variation=np.ones(1), peak_torque=np.ones(1),
                               energy_integral=np.ones(1), mae=np.ones(1), torque_min=-np.ones((1, 2)),
                               torque_max=np.ones((1, 2)), saturated_fraction=np.zeros((1, 2)))

    by = deadline(0.0, 10.0)
    assert by == pytest.approx(9.0)
    assert constraints(batch(8.9), np.array([5.0, 5.0]), by)["unsettled"] == 0.0
    assert aggregate(batch(8.9), by)["settling_time"] == 8.9
    assert constraints(batch(10.0), np.array([5.0, 5.0]), by)["unsettled"] == 1.0
    assert aggregate(batch(10.0), by)["settling_time"] == 1e12


def test_pareto_figure_of_a_study_with_nothing_to_plot_says_so(recwarn):
    from types import SimpleNamespace

    from fxsmc.tune.objectives import UNKNOWN
    from fxsmc.tune.outputs import pareto_figure

    names = ("settling_time", "chattering")
    lost = [SimpleNamespace(number=k, user_attrs={"objectives": dict.fromkeys(names, UNKNOWN), "feasible": False})
            for k in range(3)]
    fig = pareto_figure(lost, [], None, None, names)
    assert [t.get_text() for t in fig.axes[0].texts] == ["no trial has finite objectives (see tune.json)"]
    assert fig.axes[0].get_legend() is None and not [w for w in recwarn if "legend" in str(w.message)]
