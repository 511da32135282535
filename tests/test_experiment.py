"""Section 5 in simulation: the cobot model, the real loop, and the paper's observations as measured."""

import numpy as np
import pytest

from fxsmc import TwoLinkArm
from fxsmc.experiments import experiment, sampling
from fxsmc.scenario import load


def test_cobot_model_satisfies_the_experiment_bounds():
    arm = TwoLinkArm.cobot_true()
    lo, hi = arm.inverse_mass_eigenvalue_range()
    assert 1.3 <= lo < hi <= 2.1  # eq. (36) with Section 5's m1 = 1.3, m2 = 2.1
    assert TwoLinkArm.cobot_nominal().params() == pytest.approx(arm.scaled(1.2).params())
    # gravity stays well inside the torque limits [157, 54] Nm everywhere
    worst = max(np.abs(arm.gravity([a, b])).max() for a in np.linspace(-np.pi, np.pi, 13) for b in np.linspace(-np.pi, np.pi, 13))
    assert worst < 54.0


@pytest.fixture(scope="module")
def runs():
    return {name: experiment.run_loop(name) for name in experiment.CONTROLLERS}


def test_torque_within_limits_and_every_law_bounded_over_20s(runs):
    for name, r in runs.items():
        assert r.status == "ok" and r.t[-1] == pytest.approx(20.0)
        assert np.all(np.abs(r.tau) <= np.array([157.0, 54.0]) + 1e-9), name
        assert np.all(np.abs(r.e[r.t >= 10.0]) < 0.05), name


def test_torque_held_over_each_5ms_period(runs):
    # records are one per control period; the in-loop metrics see every 0.1 ms step, and the
    # largest per-step change equals the largest change between consecutive periods
    r = runs["fcfsmc"]
    assert np.diff(r.t)[:5] == pytest.approx([5e-3] * 5)
    assert max(np.abs(np.diff(r.tau, axis=0)).max(axis=0)) == pytest.approx(max(r.metrics.max_torque_jump))


def test_paper_observations_as_measured(runs):
    thr = experiment.LoopSettings().threshold
    conv = {name: experiment.convergence_time(r, thr) for name, r in runs.items()}
    # FCFSMC and Fixed TSMC converge in about the same time (here: equal to one sample)
    assert conv["fcfsmc"] == pytest.approx(conv["fixed-tsmc"], abs=0.01)
    # SFSMC is slower: 1.6x on joint 2 (q1); on joint 3 it does not stay within 1e-2 rad
    assert conv["sfsmc"][0] > 1.4 * conv["fcfsmc"][0] and conv["sfsmc"][1] is None
    # PD + gravity tracks markedly worse on joint 2 (q1)
    late = {name: np.abs(r.e[r.t >= 10.0]).max(axis=0) for name, r in runs.items()}
    assert late["pd-gravity"][0] > 3 * late["fcfsmc"][0]
    # not reproduced: the paper finds FCFSMC's torque smoother than Fixed TSMC's; in the 5 ms
    # loop its steeper f^p near e = 0 makes it chatter more (docs/experiment.md)
    assert runs["fcfsmc"].metrics.total_variation > runs["fixed-tsmc"].metrics.total_variation


def test_scenario_file_reproduces_the_experiment_run(runs):
    r = load("examples/experiment_fcfsmc.toml").run()
    assert r.metrics.total_variation == pytest.approx(runs["fcfsmc"].metrics.total_variation, rel=1e-12)


def test_sampling_study(tmp_path):
    res = sampling.run(tmp_path)
    rows = {(r["control_period"], r["encoder"], r["controller"]): r for r in res["rows"]}
    assert len(rows) == len(sampling.PERIODS) * len(sampling.ENCODERS) * len(sampling.LAWS)
    for law in sampling.LAWS:
        err = [max(rows[(p, "ideal", law)]["max_abs_error"]) for p in ("1 ms", "2 ms", "5 ms", "10 ms")]
        assert err == sorted(err)  # coarser sampling, larger error after convergence
        cont = rows[("continuous", "ideal", law)]
        assert all(cont["chattering"] < r["chattering"] for k, r in rows.items() if k[2] == law and k != ("continuous", "ideal", law))
    assert (tmp_path / "sampling.md").exists() and (tmp_path / "sampling.png").stat().st_size > 1000
