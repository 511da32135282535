"""The compiled loop: integrator orders, zero-order hold, saturation, divergence, metrics."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fxsmc import FCFSMC, SFSMC, PDGravity, SimulationDiverged, TwoLinkArm, paper_reference, simulate
from fxsmc._kinds import INTEGRATOR_EULER, INTEGRATOR_RK4
from fxsmc._validation import ParameterError
from fxsmc.controllers import OpenLoop
from fxsmc.metrics import metrics_from_samples
from fxsmc.signals import ZeroSignal

Q0 = [1.0, 1.5]


def free_swing_reference(arm, tau, t_final):
    def f(t, x):
        return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], tau)])

    sol = solve_ivp(f, (0, t_final), [0.3, -0.4, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:, -1]


@pytest.mark.parametrize("integrator, order", [("rk4", 4), ("euler", 1)])
def test_convergence_order_on_smooth_dynamics(arm, integrator, order):
    tau = [1.0, -0.5]
    exact = free_swing_reference(arm, np.array(tau), 1.0)
    errors = []
    dts = [0.02, 0.01, 0.005] if integrator == "rk4" else [2e-3, 1e-3, 5e-4]
    for dt in dts:
        r = simulate(arm, OpenLoop(torque=tau), ZeroSignal(2), q0=[0.3, -0.4], t_final=1.0, dt=dt, integrator=integrator)
        errors.append(np.linalg.norm(np.concatenate([r.q[-1], r.dq[-1]]) - exact))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates == pytest.approx([order, order], abs=0.25)


def test_dopri5_matches_a_reference_solver_and_samples_on_its_grid(arm):
    tau = [1.0, -0.5]
    r = simulate(arm, OpenLoop(torque=tau), ZeroSignal(2), q0=[0.3, -0.4], t_final=1.0, dt=1e-3, integrator="dopri5",
                 rtol=1e-10, atol=1e-12)
    exact = free_swing_reference(arm, np.array(tau), 1.0)
    assert np.concatenate([r.q[-1], r.dq[-1]]) == pytest.approx(exact, abs=1e-8)
    assert r.t == pytest.approx(np.arange(1001) * 1e-3)
    assert r.info["accepted_steps"] < 200  # far fewer steps than grid points
    # dense output between steps is accurate too
    def f(t, x):
        return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], np.array(tau))])
    mid = solve_ivp(f, (0, 0.4567), [0.3, -0.4, 0, 0], method="DOP853", rtol=1e-13, atol=1e-13).y[:2, -1]
    r2 = simulate(arm, OpenLoop(torque=tau), ZeroSignal(2), q0=[0.3, -0.4], t_final=0.4567, dt=0.4567 / 7,
                  integrator="dopri5", rtol=1e-10, atol=1e-12)
    assert r2.q[-1] == pytest.approx(mid, abs=1e-8)


def test_paper_fcfsmc_settles_within_ten_percent_of_table3(arm):
    r = simulate(arm, FCFSMC(), paper_reference(), q0=Q0, t_final=2.0, dt=1e-5, keep_every=1000)
    for got, paper in zip(r.metrics.settling_time, [1.056, 0.908]):
        assert got == pytest.approx(paper, rel=0.10)


def test_adaptive_and_fixed_step_settling_times_agree(arm):
    fixed = simulate(arm, FCFSMC(), q0=Q0, t_final=2.0, dt=1e-5, keep_every=10_000)
    adaptive = simulate(arm, FCFSMC(), q0=Q0, t_final=2.0, dt=1e-5, integrator="dopri5", rtol=1e-8, keep_every=10_000)
    assert adaptive.metrics.settling_time == pytest.approx(fixed.metrics.settling_time, abs=1e-3)


def test_zero_order_hold_keeps_torque_constant_within_a_control_period(arm):
    r = simulate(arm, FCFSMC(), q0=Q0, t_final=0.05, dt=1e-4, control_period=1e-3)
    blocks = r.tau[:-1].reshape(-1, 10, 2)
    assert np.all(blocks == blocks[:, :1, :])
    assert not np.allclose(blocks[0, 0], blocks[1, 0])  # it does change between periods


def test_torque_saturation_is_respected_and_counted(arm):
    r = simulate(arm, SFSMC(), q0=Q0, t_final=0.5, dt=1e-4, torque_limit=[30.0, 20.0])
    assert np.all(np.abs(r.tau) <= np.array([30.0, 20.0]) + 1e-12)
    assert r.metrics.saturated_fraction[0] > 0.0
    assert np.abs(r.tau).max(axis=0) == pytest.approx([30.0, 20.0])


def test_divergence_stops_with_a_message_and_keeps_the_partial_result(arm):
    with pytest.raises(SimulationDiverged) as info:
        simulate(arm, PDGravity(sign="printed"), q0=Q0, t_final=20.0, dt=1e-4, divergence_limit=1e3)
    exc = info.value
    assert "diverged at t =" in str(exc)
    partial = exc.result
    assert partial.status == "diverged" and 0 < partial.t[-1] < 20.0
    assert np.all(np.isfinite(partial.q))
    kept = simulate(arm, PDGravity(sign="printed"), q0=Q0, t_final=20.0, dt=1e-4, divergence_limit=1e3,
                    raise_on_divergence=False)
    assert kept.status == "diverged" and kept.t[-1] == partial.t[-1]


def test_streaming_metrics_equal_metrics_of_the_recorded_samples(arm):
    r = simulate(arm, FCFSMC(), q0=Q0, t_final=0.3, dt=1e-4, settling_threshold=0.3)
    again = metrics_from_samples(r.t, r.e, r.tau, threshold=0.3)
    a, b = r.metrics.to_dict(), again.to_dict()
    a.pop("saturated_fraction"), b.pop("saturated_fraction")
    for key in a:
        if a[key] != b[key]:  # lists may hold None (never settled); compare numbers to rounding
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-12), key


def test_metrics_definitions_on_a_hand_made_signal():
    t = np.arange(5) * 0.1
    e = np.array([[1.0, 0.0], [0.5, 0.0], [1e-5, 0.2], [0.0, 1e-5], [0.0, 0.0]])
    tau = np.array([[1.0, 2.0], [3.0, 2.0], [2.0, 2.0], [2.0, -1.0], [2.0, -1.0]])
    m = metrics_from_samples(t, e, tau, threshold=1e-4)
    assert m.settling_time == pytest.approx([0.2, 0.3])
    assert m.total_variation == pytest.approx(2 + 1 + 3)  # eq. (73), summed over joints
    assert m.max_torque_jump == pytest.approx([2.0, 3.0]) and m.max_torque_jump_time == pytest.approx([0.1, 0.3])
    assert m.energy_sum == pytest.approx(float((tau**2).sum()))
    assert m.energy_integral == pytest.approx(float((tau[:-1] ** 2).sum()) * 0.1)
    assert m.mae == pytest.approx(np.abs(e).mean())
    assert m.torque_min == [1.0, -1.0] and m.torque_max == [3.0, 2.0]
    never = metrics_from_samples(t, np.ones((5, 1)), np.ones((5, 1)))
    assert never.settling_time == [None]


def test_result_decimation_and_csv(tmp_path, arm):
    r = simulate(arm, FCFSMC(), q0=Q0, t_final=0.01, dt=1e-4)
    d = r.decimate(10)
    assert d.t == pytest.approx(r.t[::10]) and d.metrics is r.metrics
    d.to_csv(tmp_path / "x.csv")
    lines = (tmp_path / "x.csv").read_text().splitlines()
    assert lines[0] == "t,q1,q2,dq1,dq2,qd1,qd2,e1,e2,tau1,tau2"
    assert len(lines) == 1 + len(d.t)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(dt=-1.0), "dt must be > 0, got -1"),
        (dict(integrator="rk45"), "integrator must be one of"),
        (dict(control_period=1.5e-5), "control_period must be a positive multiple of dt"),
        (dict(q0=[1.0]), "q0 must have 2 entries"),
        (dict(torque_limit=[1.0, -1.0]), "torque_limit must be > 0"),
        (dict(keep_every=0), "keep_every must be an integer >= 1"),
    ],
)
def test_simulate_rejects_bad_input(arm, kwargs, message):
    base = dict(q0=Q0, t_final=0.01, dt=1e-5)
    with pytest.raises(ParameterError, match=message):
        simulate(arm, FCFSMC(), **{**base, **kwargs})


def test_adaptive_refuses_discontinuous_laws(arm):
    with pytest.raises(ParameterError, match="needs a continuous law"):
        simulate(arm, SFSMC(), q0=Q0, t_final=0.1, integrator="dopri5")
    with pytest.raises(ParameterError, match="needs a continuous law"):
        simulate(arm, FCFSMC(s0=0.0), q0=Q0, t_final=0.1, integrator="dopri5")


def test_runs_with_other_parameters_reuse_the_compiled_loop(arm):
    """Gains, models and laws are runtime data: a sweep gives different results without recompiling."""
    from fxsmc import NFTSMC, FixedTSMC
    from fxsmc.simulation import _loop

    loops = tuple(_loop.fixed_step_loop(2, i, ("two_link", "two_link")) for i in (INTEGRATOR_RK4, INTEGRATOR_EULER))
    before = [len(loop.signatures) for loop in loops]
    a = simulate(arm, FCFSMC(K0=1.0), q0=Q0, t_final=0.02, dt=1e-4)
    b = simulate(TwoLinkArm(m2=2.0), FCFSMC(K0=3.0, M0="scalar"), q0=Q0, t_final=0.02, dt=1e-4, integrator="euler")
    assert not np.allclose(a.tau[-1], b.tau[-1])
    for law in (FixedTSMC(), SFSMC(), NFTSMC(), PDGravity(), OpenLoop(torque=1.0)):
        simulate(arm, law, q0=Q0, t_final=0.01, dt=1e-4)
    assert [len(loop.signatures) for loop in loops] == [max(b, 1) for b in before]


@pytest.mark.parametrize("integrator, hardware", [("rk4", {}), ("euler", {}),
                                                  ("rk4", {"actuator": {"bandwidth_hz": 200.0, "delay": 1}}),
                                                  ("euler", {"actuator": {"bandwidth_hz": 200.0}, "sensor": {}})])
def test_the_loop_of_the_two_link_forms_is_the_loop_of_every_plant_bit_for_bit(integrator, hardware):
    """simulate runs the loop compiled for the two-link arm's forms (its closed form, the whole law
    over its nominal model's terms), the generic loop (run_fixed, run_fixed_torque_loop) chooses
    them at run time: the same statements, so the same bits, with and without a torque loop."""
    from fxsmc import Actuator, Sensor
    from fxsmc.metrics import new_accumulator
    from fxsmc.simulation import _loop
    from fxsmc.simulation._system import RECORD, record_width, workspace
    from fxsmc.simulation.simulate import prepare_run

    arm, law = TwoLinkArm.paper_true(), FCFSMC(p=0.6, M0="nominal")
    kw = dict(q0=Q0, t_final=0.02, dt=1e-4, integrator=integrator, control_period=2e-4,
              actuator=Actuator(**hardware["actuator"]) if "actuator" in hardware else None,
              sensor=Sensor(encoder_bits=17, velocity="difference", noise_q=1e-6, seed=2) if "sensor" in hardware else None)
    r = simulate(arm, law, paper_reference(), **kw)
    prep = prepare_run(arm, law, paper_reference(), **kw)
    assert _loop.loop_forms(prep.system) == ("two_link", "two_link")
    x = prep.x0.copy()
    ws = workspace(2, law.model.workspace_size(), arm.workspace_size(), prep.cfg.delay)
    out = np.zeros((prep.n_samples + 1, record_width(2)))
    code, done = _loop.fixed_step_loop(x.shape[0])(prep.system, prep.cfg, 0, prep.n_samples, prep.n_samples - 1, x, ws,
                                                   new_accumulator(2), out)
    assert code == 0 and done == prep.n_samples
    assert np.array_equal(r.q[-1], x[0]) and np.array_equal(r.dq[-1], x[1])
    for name in ("q", "dq", "s", "tau"):
        block = RECORD.names.index(name)
        assert np.array_equal(getattr(r, name), out[:done, 1 + block * 2:1 + (block + 1) * 2]), name
