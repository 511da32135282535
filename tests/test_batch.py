"""The batch engine: each run equals ``simulate``, results do not depend on the thread count."""

import numpy as np
import pytest

from fxsmc import FCFSMC, NFTSMC, FixedTSMC, ParameterError, TwoLinkArm, paper_disturbance, paper_reference, simulate, simulate_batch

ARM = TwoLinkArm.paper_true()


@pytest.fixture(scope="module")
def starts():
    rng = np.random.default_rng(1)
    return rng.uniform(-2, 2, (12, 2)), rng.uniform(-3, 3, (12, 2))


def test_each_run_equals_simulate_and_threads_do_not_change_a_bit(starts):
    q0s, dq0s = starts
    kw = dict(t_final=0.5, dt=1e-4, settling_threshold=1e-2)
    one = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, threads=1, keep=[5], **kw)
    two = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, threads=2, chunk=5, fast=False, **kw)
    assert one.info["path"] == two.info["path"] == "generic"
    for name in ("settling_time", "torque_min", "torque_max", "total_variation", "mae", "energy_sum", "chattering"):
        assert np.array_equal(getattr(one, name), getattr(two, name), equal_nan=True), name
    r = simulate(ARM, FCFSMC(), paper_reference(), q0=q0s[5], dq0=dq0s[5], **kw)
    assert np.array_equal(one.trajectories[5].q, r.q)
    assert one.total_variation[5] == r.metrics.total_variation
    assert [np.nan if v is None else v for v in r.metrics.settling_time] == pytest.approx(one.settling_time[5], nan_ok=True)


def test_per_run_plant_parameters_and_disturbance_scale(starts):
    q0s = np.repeat(starts[0][:1], 3, axis=0)
    heavy = ARM.replace(m2=3.0)
    pars = np.stack([ARM.params(), heavy.params(), ARM.params()])
    b = simulate_batch(ARM, FCFSMC(), paper_reference(), paper_disturbance(), q0s=q0s, plant_params=pars,
                       disturbance_scale=[1.0, 1.0, 0.0], t_final=0.3, dt=1e-4)
    assert b.info["path"] == "generic"  # a disturbance scale per run is not a lane-path case
    ref = simulate(heavy, FCFSMC(), paper_reference(), paper_disturbance(), q0=q0s[1], t_final=0.3, dt=1e-4)
    assert b.mae[1] == ref.metrics.mae
    calm = simulate(ARM, FCFSMC(), paper_reference(), q0=q0s[2], t_final=0.3, dt=1e-4)
    assert b.total_variation[2] == pytest.approx(calm.metrics.total_variation, rel=1e-12)
    assert b.total_variation[0] != b.total_variation[2]


def test_diverging_runs_are_counted_not_dropped():
    q0s = np.array([[1.0, 1.5], [1.0, 1.5]])
    b = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=[[0.0, 0.0], [1e7, 0.0]], t_final=0.05, dt=1e-4)
    assert list(b.status) == ["ok", "diverged"]
    assert "divergence limit" in b.message[1]


def test_bad_batch_input_names_the_argument():
    with pytest.raises(ParameterError, match="dq0s must have the shape"):
        simulate_batch(ARM, FCFSMC(), q0s=np.zeros((3, 2)), dq0s=np.zeros((2, 2)), t_final=0.1, dt=1e-3)
    with pytest.raises(ParameterError, match="plant_params must have shape"):
        simulate_batch(ARM, FCFSMC(), q0s=np.zeros((3, 2)), plant_params=np.zeros((3, 2)), t_final=0.1, dt=1e-3)
    with pytest.raises(ParameterError, match="continuous law"):
        simulate_batch(ARM, FCFSMC(s0=0.0), q0s=np.zeros((3, 2)), t_final=0.1, dt=1e-3, integrator="dopri5")


def test_adaptive_batch_each_run_its_own_step_control_equals_simulate(starts):
    q0s, dq0s = starts
    kw = dict(t_final=0.4, dt=1e-3, integrator="dopri5", rtol=1e-7, atol=1e-9, settling_threshold=1e-2)
    one = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, threads=1, keep=[3], **kw)
    two = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, threads=2, chunk=7, **kw)
    assert np.array_equal(one.total_variation, two.total_variation)
    assert np.array_equal(one.info["accepted_steps"], two.info["accepted_steps"])
    assert len(set(one.info["accepted_steps"].tolist())) > 1  # step control differs between starts
    for r in (3, 10):
        ref = simulate(ARM, FCFSMC(), paper_reference(), q0=q0s[r], dq0=dq0s[r], **kw)
        assert one.info["accepted_steps"][r] == ref.info["accepted_steps"]
        assert one.mae[r] == ref.metrics.mae and one.total_variation[r] == ref.metrics.total_variation
    assert np.array_equal(one.trajectories[3].q, simulate(ARM, FCFSMC(), paper_reference(), q0=q0s[3], dq0=dq0s[3], **kw).q)


# The lane path (simulation._lanes) differs from the generic loop only by its sin/cos (within an
# ulp of libm) and the order in which 8 runs share a step. Rounding differences in a stable closed
# loop stay at rounding level: we allow 1e-9 relative on the accumulated metrics (measured: below
# 1e-10) and require the settling times, which are sample times, to be the same samples.
LANE_CASES = [
    (FCFSMC(), dict(dt=1e-4)),
    (FCFSMC(M0="scalar", p=0.6, q=1.4), dict(dt=1e-4, integrator="euler")),
    (FixedTSMC(p=0.2), dict(dt=1e-4, torque_limit=[150.0, 60.0], control_period=5e-4)),
]


@pytest.mark.parametrize("law, kw", LANE_CASES)
def test_lane_path_agrees_with_the_generic_loop(starts, law, kw):
    q0s = np.concatenate([starts[0], starts[0][:5] * 1.3])  # 17 runs: two full lane groups and a partial one
    dq0s = np.concatenate([starts[1], starts[1][:5]])
    pars = np.stack([ARM.scaled(f).params() for f in np.linspace(0.8, 1.2, 17)])
    run = dict(q0s=q0s, dq0s=dq0s, plant_params=pars, t_final=0.6, settling_threshold=1e-2, **kw)
    g = simulate_batch(ARM, law, paper_reference(), paper_disturbance(), fast=False, **run)
    f = simulate_batch(ARM, law, paper_reference(), paper_disturbance(), threads=1, **run)
    f2 = simulate_batch(ARM, law, paper_reference(), paper_disturbance(), threads=2, chunk=9, **run)
    assert f.info["path"] == "lanes" and g.info["path"] == "generic"
    for name in ("settling_time", "torque_min", "torque_max", "total_variation", "mae", "energy_sum", "chattering"):
        assert np.array_equal(getattr(f, name), getattr(f2, name), equal_nan=True), name  # threads: bitwise
    assert np.array_equal(f.settling_time, g.settling_time, equal_nan=True)
    assert np.array_equal(f.saturated_fraction, g.saturated_fraction)
    for name in ("torque_min", "torque_max", "max_torque_jump", "total_variation", "mae", "energy_sum",
                 "energy_integral", "chattering"):
        np.testing.assert_allclose(getattr(f, name), getattr(g, name), rtol=1e-9, atol=0, equal_nan=True, err_msg=name)
    assert list(f.status) == list(g.status)


def test_lane_path_stops_diverging_lanes_like_the_generic_loop():
    q0s = np.array([[1.0, 1.5]] * 9)
    dq0s = np.zeros((9, 2))
    dq0s[3] = [1e7, 0.0]  # beyond the divergence limit after one step
    g = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, t_final=0.05, dt=1e-4, fast=False)
    f = simulate_batch(ARM, FCFSMC(), paper_reference(), q0s=q0s, dq0s=dq0s, t_final=0.05, dt=1e-4)
    assert f.info["path"] == "lanes"
    assert list(f.status) == list(g.status) == ["ok"] * 3 + ["diverged"] + ["ok"] * 5
    assert f.message[3] == g.message[3] and f.torque_max[3].tolist() == g.torque_max[3].tolist()
    np.testing.assert_allclose(f.total_variation, g.total_variation, rtol=1e-12)


def test_lane_sincos_is_within_an_ulp_of_libm():
    from fxsmc.simulation._lanes import sincos

    x = np.concatenate([np.random.default_rng(0).uniform(-50, 50, 20000), [0.0, -0.0, np.pi / 4, 3 * np.pi / 2, 1e4]])
    s, c = zip(*(sincos(v) for v in x))
    assert np.max(np.abs(np.array(s) - np.sin(x)) / np.spacing(np.maximum(np.abs(np.sin(x)), 1e-300))) <= 1.0
    assert np.max(np.abs(np.array(c) - np.cos(x)) / np.spacing(np.maximum(np.abs(np.cos(x)), 1e-300))) <= 1.0


def test_fast_true_says_why_the_lane_path_does_not_apply():
    with pytest.raises(ParameterError, match="trajectories are kept"):
        simulate_batch(ARM, FCFSMC(), q0s=np.zeros((2, 2)), keep=[0], t_final=0.01, dt=1e-3, fast=True)
    b = simulate_batch(ARM, NFTSMC(), q0s=np.zeros((2, 2)), t_final=0.01, dt=1e-3)
    assert b.info["path"] == "generic"
