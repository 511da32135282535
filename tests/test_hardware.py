"""The hardware blocks between the law and the joint: transport delay, torque-loop bandwidth,
torque and sensor noise (fxsmc.Actuator, fxsmc.Sensor noise_q / noise_dq / seed), in every path."""

import dataclasses
import math

import numpy as np
import pytest

from fxsmc import FCFSMC, Actuator, ParameterError, Sensor, TwoLinkArm, paper_reference, simulate, simulate_batch
from fxsmc.controllers.open_loop import OpenLoop
from fxsmc.metrics import new_accumulator
from fxsmc.plugins import IN
from fxsmc.scenario import build
from fxsmc.simulation import _loop
from fxsmc.simulation._noise import CHANNEL_TAU, draw, gaussian, stream_key
from fxsmc.simulation._system import HELD, new_workspace, record_width
from fxsmc.simulation.simulate import prepare_run

from _c_build import needs_cc, run_example

HD = HELD.index
RUN = dict(q0=[1.0, 1.5], t_final=0.3, dt=1e-4, control_period=1e-3, integrator="rk4")


def _law():
    return FCFSMC(p=0.5, M0="nominal", s0=5e-3)


def _advance(plant, controller, samples, **kw):
    """Run the compiled fixed-step loop through samples 0 .. samples - 1; the state x (rows q, q̇[, τa])
    after them: at sample ``samples``, or at the last sample of the run (which is not stepped)."""
    prep = prepare_run(plant, controller, paper_reference(), **kw)
    x = prep.x0.copy()
    ws = new_workspace(plant.n, controller.model.workspace_size(), plant.workspace_size(), prep.cfg.delay)
    out = np.zeros((prep.n_samples + 1, record_width(plant.n)))
    code, done = _loop.fixed_step_loop(x.shape[0])(prep.system, prep.cfg, 0, samples, prep.n_samples - 1, x, ws,
                                                   new_accumulator(plant.n), out)
    assert code == 0 and done == samples
    return x


# -- delay ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_delay_shifts_a_known_torque_sequence_by_exactly_k_periods(delay):
    """The actuator's input at instant j is the command of instant j - k, zero before."""
    prep = prepare_run(TwoLinkArm.paper_true(), _law(), actuator=Actuator(delay=delay), **RUN)
    ws = new_workspace(2, 1, 1, delay)
    commands = np.arange(1.0, 21.0)[:, None] * np.array([1.0, -10.0])
    applied = []
    for j, tau in enumerate(commands):
        ws.held[HD.tau] = tau
        _loop._actuate(prep.cfg, np.uint64(1), j, ws)
        applied.append(ws.held[HD.tau_in].copy())
    expected = np.vstack([np.zeros((delay, 2)), commands[: len(commands) - delay]])
    assert np.array_equal(np.array(applied), expected)


def test_a_delayed_loop_swings_free_until_the_first_torque_arrives():
    """With k periods of delay the plant gets zero torque for k control periods: bitwise the
    free swing there, and a different trajectory afterwards."""
    plant, k, every = TwoLinkArm.paper_true(), 3, 10
    free = simulate(plant, OpenLoop(torque=0.0), **RUN)
    delayed = simulate(plant, _law(), actuator=Actuator(delay=k), **RUN)
    prompt = simulate(plant, _law(), **RUN)
    arrival = k * every  # the sample at which the first command reaches the joint
    assert np.array_equal(delayed.q[: arrival + 1], free.q[: arrival + 1])
    assert not np.array_equal(delayed.q[arrival + 2], free.q[arrival + 2])
    assert not np.array_equal(prompt.q[arrival], free.q[arrival])
    # the command itself (what the metrics and the record hold) is the law's, not the delayed one
    assert np.all(delayed.tau[0] != 0.0)


# -- torque-loop bandwidth ------------------------------------------------------------------------


@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_the_lag_step_response_is_one_minus_exp(integrator):
    """τa(t) = τc (1 - exp(-2πf t)) for a constant command from t = 0 (τa(0) = 0), to 1e-9."""
    f, tau_c = 50.0, np.array([2.0, -3.0])
    plant, law = TwoLinkArm.paper_true(), OpenLoop(torque=tuple(tau_c))
    t_end = 0.02
    kw = dict(q0=[0.1, 0.2], t_final=t_end, integrator=integrator, actuator=Actuator(bandwidth_hz=f))
    if integrator == "rk4":
        x = _advance(plant, law, int(round(t_end / 2e-5)) + 1, dt=2e-5, **kw)
    else:
        prep = prepare_run(plant, law, paper_reference(), dt=1e-3, rtol=1e-11, atol=1e-13, **kw)
        x = prep.x0.copy()
        ws = new_workspace(2, 1, 1, 0)
        out = np.zeros((prep.n_samples + 1, record_width(2)))
        code, _ = _loop.run_dopri5(prep.system, prep.cfg, x, ws, new_accumulator(2), out, np.zeros((7, 3, 2)),
                                   np.zeros((4, 3, 2)), np.zeros(4, dtype=np.int64))
        assert code == 0
    assert x.shape == (3, 2)
    np.testing.assert_allclose(x[2], tau_c * (1.0 - math.exp(-2.0 * math.pi * f * t_end)), rtol=0, atol=1e-9)


def test_a_delayed_lag_starts_rising_when_the_command_arrives():
    f, k, period, dt = 100.0, 2, 1e-3, 1e-5
    law = OpenLoop(torque=1.0)
    kw = dict(q0=[0.1, 0.2], t_final=0.02, dt=dt, control_period=period, actuator=Actuator(delay=k, bandwidth_hz=f))
    for t in (0.5 * k * period, 0.01):
        x = _advance(TwoLinkArm.paper_true(), law, int(round(t / dt)), **kw)
        expected = 0.0 if t < k * period else 1.0 - math.exp(-2.0 * math.pi * f * (t - k * period))
        np.testing.assert_allclose(x[2], expected, atol=1e-9)


def test_a_fast_torque_loop_tends_to_the_ideal_actuator():
    """As f grows the plant's trajectory converges to the ideal actuator's (first order in 1/f)."""
    plant, ideal = TwoLinkArm.paper_true(), simulate(TwoLinkArm.paper_true(), _law(), **RUN)
    gaps = [np.abs(simulate(plant, _law(), actuator=Actuator(bandwidth_hz=f), **RUN).q - ideal.q).max()
            for f in (50.0, 200.0)]
    assert gaps[1] < gaps[0] / 2.5


# -- noise ----------------------------------------------------------------------------------------


def test_gaussian_draws_have_standard_normal_statistics():
    """Mean, variance and kurtosis of 200,000 draws within 5 standard errors; successive draws and
    two streams uncorrelated within 5 standard errors."""
    m = 200_000
    key, other = np.uint64(stream_key(7, 0)), np.uint64(stream_key(7, 1))
    z = np.array([gaussian(key, c) for c in range(m)])
    w = np.array([gaussian(other, c) for c in range(m)])
    se = 1.0 / math.sqrt(m)
    assert abs(z.mean()) < 5 * se
    assert abs(z.var() - 1.0) < 5 * math.sqrt(2.0) * se
    assert abs(np.mean(z**4) - 3.0) < 5 * math.sqrt(96.0) * se
    assert abs(np.corrcoef(z[1:], z[:-1])[0, 1]) < 5 * se
    assert abs(np.corrcoef(z, w)[0, 1]) < 5 * se
    assert abs(np.mean(np.abs(z) < 1.959964) - 0.95) < 5 * math.sqrt(0.95 * 0.05) * se


def test_position_noise_is_added_before_quantisation():
    sigma, bits = 1e-3, 17
    sensor = Sensor(encoder_bits=bits, noise_q=sigma, seed=3)
    prep = prepare_run(TwoLinkArm.paper_true(), _law(), sensor=sensor, **RUN)
    ws = new_workspace(2, 1, 1, 0)
    key = np.uint64(stream_key(3, 0))
    q = np.array([0.3, -0.2])
    quantum = 2 * math.pi / 2**bits
    errors = []
    for j in range(4000):
        _loop._measure(prep.cfg, key, j, j, q, np.zeros(2), ws)
        qm = ws.x_law[IN.q]
        assert np.allclose(qm / quantum, np.round(qm / quantum), atol=1e-6)  # on the encoder grid
        errors.append(qm - q)
    e = np.array(errors).ravel()
    se = sigma / math.sqrt(e.size)
    assert abs(e.mean()) < 5 * se
    # quantisation adds quantum²/12 of variance to σ²
    assert abs(e.var() - (sigma**2 + quantum**2 / 12)) < 5 * math.sqrt(2.0) * sigma**2 / math.sqrt(e.size)


def test_torque_noise_has_its_standard_deviation_per_period():
    sigma = 0.7
    prep = prepare_run(TwoLinkArm.paper_true(), _law(), actuator=Actuator(torque_noise=sigma), **RUN)
    ws = new_workspace(2, 1, 1, 0)
    key = np.uint64(stream_key(0, 0))
    samples = []
    for j in range(5000):
        ws.held[HD.tau] = [1.0, 2.0]
        _loop._actuate(prep.cfg, key, j, ws)
        samples.append(ws.held[HD.tau_in] - [1.0, 2.0])
        assert samples[-1][0] == pytest.approx(sigma * draw(key, j, CHANNEL_TAU, 0, 2), abs=1e-15)
    s = np.array(samples)
    assert np.abs(s.mean(axis=0)).max() < 5 * sigma / math.sqrt(len(s))
    assert np.abs(s.std(axis=0) / sigma - 1.0).max() < 5 / math.sqrt(2 * len(s))


def test_noise_is_bitwise_reproducible_from_its_seed():
    sensor, actuator = Sensor(noise_q=1e-4, noise_dq=1e-3, seed=11), Actuator(torque_noise=0.5)
    a = simulate(TwoLinkArm.paper_true(), _law(), sensor=sensor, actuator=actuator, **RUN)
    b = simulate(TwoLinkArm.paper_true(), _law(), sensor=sensor, actuator=actuator, **RUN)
    c = simulate(TwoLinkArm.paper_true(), _law(), sensor=Sensor(noise_q=1e-4, noise_dq=1e-3, seed=12),
                 actuator=actuator, **RUN)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(a.tau, c.tau)


def test_batch_noise_streams_are_per_run_and_independent_of_threads_and_chunks():
    """Run r draws from (seed, r): a batch gives the same bits whatever its threads and chunks,
    its run 0 is simulate's run, and two runs from the same start differ."""
    kw = dict(RUN, sensor=Sensor(noise_q=1e-4, seed=5), actuator=Actuator(delay=1, torque_noise=0.3, bandwidth_hz=200.0))
    kw.pop("q0")
    starts = np.array([[1.0, 1.5]] * 3 + [[0.5, 0.2]])
    plant = TwoLinkArm.paper_true()
    one = simulate_batch(plant, _law(), paper_reference(), q0s=starts, threads=1, keep=[0], **kw)
    two = simulate_batch(plant, _law(), paper_reference(), q0s=starts, threads=2, chunk=3, **kw)
    assert one.info["path"] == "generic"  # the lanes take no hardware block: the generic path runs
    assert np.array_equal(one.total_variation, two.total_variation)
    assert np.array_equal(one.mae, two.mae)
    assert len(set(one.total_variation[:3].tolist())) == 3  # same start, own streams
    single = simulate(plant, _law(), q0=starts[0], **kw)
    assert np.array_equal(one.trajectories[0].q, single.q)


def test_blocks_off_give_the_plain_loop_bitwise():
    """Delay 0, no bandwidth, no noise (a seed given or not): the very same run as without them."""
    plain = simulate(TwoLinkArm.paper_true(), _law(), **RUN)
    off = simulate(TwoLinkArm.paper_true(), _law(), sensor=Sensor(seed=99), actuator=Actuator(), **RUN)
    assert np.array_equal(plain.q, off.q) and np.array_equal(plain.tau, off.tau)
    assert plain.metrics == off.metrics
    starts = [[1.0, 1.5], [0.2, 0.4]]
    kw = {k: v for k, v in RUN.items() if k != "q0"}
    lanes = simulate_batch(TwoLinkArm.paper_true(), _law(), paper_reference(), q0s=starts, actuator=Actuator(), **kw)
    assert lanes.info["path"] == "lanes"  # the ideal actuator keeps the fast path


# -- validation -----------------------------------------------------------------------------------


@pytest.mark.parametrize("table, key, value, words", [
    ("actuator", "delay", -1, "[actuator] delay must be an integer"),
    ("actuator", "delay", 1.5, "[actuator] delay must be an integer"),
    ("actuator", "bandwidth_hz", 0.0, "[actuator] bandwidth_hz must be a finite number > 0"),
    ("actuator", "bandwidth_hz", 1e6, "[actuator] bandwidth_hz = 1e+06 Hz needs a step"),
    ("actuator", "torque_noise", -0.1, "[actuator] torque_noise must be a finite number >= 0"),
    ("actuator", "lag", 1.0, "[actuator] unknown key 'lag'"),
    ("sensor", "noise_q", -1e-3, "[sensor] noise_q must be a finite number >= 0"),
    ("sensor", "seed", -1, "[sensor] seed must be an integer"),
])
def test_bad_hardware_keys_are_named(table, key, value, words):
    doc = {"simulation": {"t_final": 0.1, "dt": 1e-4}, table: {key: value}}
    with pytest.raises(ParameterError) as err:
        build(doc)
    assert words in str(err.value)


def test_noise_dq_needs_a_measured_velocity_and_dopri5_refuses_per_period_blocks():
    with pytest.raises(ParameterError, match="noise_dq is the noise of a measured velocity"):
        Sensor(velocity="difference", noise_dq=1e-3)
    with pytest.raises(ParameterError, match="delay and torque_noise act per control period"):
        simulate(TwoLinkArm.paper_true(), _law(), q0=[1.0, 1.5], t_final=0.1, dt=1e-3, integrator="dopri5",
                 actuator=Actuator(delay=1))


def test_a_scenario_carries_its_hardware_to_the_run():
    doc = {"controller": {"s0": 5e-3}, "simulation": {"t_final": 0.3, "dt": 1e-4, "control_period": 1e-3},
           "actuator": {"delay": 2, "bandwidth_hz": 100.0, "torque_noise": 0.1}, "sensor": {"noise_q": 1e-5, "seed": 4}}
    sc = build(doc)
    direct = simulate(sc.plant, sc.controller, sc.reference, q0=sc.simulation["q0"], t_final=0.3, dt=1e-4,
                      control_period=1e-3, sensor=Sensor(noise_q=1e-5, seed=4),
                      actuator=Actuator(delay=2, bandwidth_hz=100.0, torque_noise=0.1), keep_every=10)
    assert np.array_equal(sc.run().q, direct.q)


# -- the exported C loop --------------------------------------------------------------------------


@needs_cc
def test_example_loop_runs_the_hardware_blocks_like_simulate(tmp_path):
    doc = {"controller": {"s0": 5e-3}, "simulation": {"t_final": 1.0, "dt": 1e-4, "control_period": 1e-3},
           "actuator": {"delay": 2, "bandwidth_hz": 100.0, "torque_noise": 0.2},
           "sensor": {"encoder_bits": 17, "noise_q": 1e-5, "seed": 4}}
    scenario = build(doc)
    settle, q_final = run_example(scenario, tmp_path / "c")
    result = scenario.run(keep_every=1)
    plain = build({k: v for k, v in doc.items() if k not in ("actuator",)}).run(keep_every=1)
    assert q_final == pytest.approx(result.q[-1], abs=1e-9)
    assert abs(q_final - plain.q[-1]).max() > 1e-6  # the blocks changed the run


# -- the boundary-layer rule under delay and a torque loop (fxsmc.tune.rule, docs/hardware.md) ------


def _sampled_loop(g, actuator, T, kappa, velocity, x0, periods, substeps=400):
    """The loop of :func:`rule.loop_matrix` run directly: the law sampled every T, its command
    w_j = -κ ė_m - (g/T)(ė_m + κ e_j) delayed d periods, the torque loop and the error integrated
    by RK4 in small steps. Returns [ė, e] at each sample."""
    e, de, a, e_prev = x0["e"], x0["de"], 0.0, x0["e"] - x0["dif"]
    line = [0.0] * actuator.delay  # w_{j-1}, ..., w_{j-d}
    omega, h = actuator.lag_rate, T / substeps
    out = []
    for _ in range(periods):
        out.append((de, e))
        de_m = de if velocity == "true" else (e - e_prev) / T
        w = -kappa * de_m - (g / T) * (de_m + kappa * e)
        line = [w] + line
        c = line.pop()  # w_{j-d}

        def f(y):  # y = (e, ė, a): ë = a (or c without a torque loop), ȧ = ω (c - a)
            return np.array([y[1], y[2] if omega else c, omega * (c - y[2]) if omega else 0.0])

        y, e_prev = np.array([e, de, a]), e
        for _ in range(substeps):
            k1 = f(y)
            k2 = f(y + 0.5 * h * k1)
            k3 = f(y + 0.5 * h * k2)
            k4 = f(y + h * k3)
            y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        e, de, a = y
    return np.array(out)


@pytest.mark.parametrize("delay, bandwidth_hz, velocity", [(0, None, "true"), (2, None, "difference"),
                                                           (1, 200.0, "true"), (3, 50.0, "difference")])
def test_the_rule_s_loop_matrix_is_the_sampled_loop_run_directly(delay, bandwidth_hz, velocity):
    """Powers of loop_matrix (exact over each period) against the same loop integrated by RK4."""
    from fxsmc.tune.rule import loop_matrix

    T, g, kappa = 5e-3, 0.3, 15.0
    act = Actuator(delay=delay, bandwidth_hz=bandwidth_hz)
    x0 = dict(e=0.01, de=-0.02, dif=-0.02 * T)
    direct = _sampled_loop(g, act, T, kappa, velocity, x0, periods=40)
    M = loop_matrix(g, act, T, kappa, velocity)
    names = ["de"] + (["dif"] if velocity == "difference" else []) + (["a"] if bandwidth_hz else [])
    names += [f"w{k}" for k in range(1, delay + 1)] + ["e"]
    x = np.array([x0.get(n, 0.0) for n in names])
    mapped = []
    for _ in range(40):
        mapped.append((x[0], x[-1]))
        x = M @ x
    np.testing.assert_allclose(np.array(mapped), direct, rtol=0, atol=1e-11)
    assert np.abs(direct).max() > 1e-3  # the run moved


def test_the_rule_s_critical_gain_is_the_closed_form_without_surface_or_torque_loop():
    """Bisection on the spectral radius against g_crit(d) = 2 sin(π / (2 (2d + 1))), and
    delay_margin against the delays that closed form allows."""
    from fxsmc.tune.rule import critical_gain, delay_margin

    closed = [2.0 * math.sin(math.pi / (2.0 * (2 * d + 1))) for d in range(40)]
    for d, g_crit in enumerate(closed[:8]):
        assert critical_gain(Actuator(delay=d), 1e-3) == pytest.approx(g_crit, rel=1e-9)
    for g in (0.15, 0.3, 0.5, 0.9, 1.5, 2.5):
        assert delay_margin(g, None, 1e-3) == sum(1 for x in closed if g < x) - 1
    # a very fast torque loop is the ideal actuator; the surface's slope lowers g_crit
    assert critical_gain(Actuator(delay=2, bandwidth_hz=1e6), 1e-3) == pytest.approx(closed[2], rel=1e-3)
    assert critical_gain(Actuator(delay=2), 5e-3, surface_slope=20.0) < closed[2]


def test_the_surface_slope_is_the_surface_s_derivative_at_zero_error():
    """κ of fxsmc.tune.rule against a central difference of eqs. (25) and (27) (fxsmc.surfaces)."""
    from fxsmc import FixedTSMC
    from fxsmc.surfaces import fcfsm_surface, fixed_tsm_surface
    from fxsmc.tune.rule import surface_slope

    h, q = 1e-7, 2.5  # q = 2.5: the K2 term's slope q h^(q-1) at the difference's step is negligible
    law = FCFSMC(p=0.6, q=q, delta=0.07, K1=2.8, K2=1.4)
    fd = (fcfsm_surface(h, 0.0, 2.8, 1.4, 0.6, q, 0.07) - fcfsm_surface(-h, 0.0, 2.8, 1.4, 0.6, q, 0.07)) / (2 * h)
    assert surface_slope(law) == pytest.approx(float(fd), rel=1e-6)
    tsm = FixedTSMC(p=0.5, q=q, delta1=0.02, K1=1.5, K2=1.4)
    fd = (fixed_tsm_surface(h, 0.0, 1.5, 1.4, 0.5, q, 0.02)
          - fixed_tsm_surface(-h, 0.0, 1.5, 1.4, 0.5, q, 0.02)) / (2 * h)
    assert surface_slope(tsm) == pytest.approx(float(fd), rel=1e-6)


def _chattering(scenario, controller, actuator):
    """Mean |Δτ| per control period over the last quarter of the scenario's run, worst joint."""
    sim = dict(scenario.simulation, keep_every=1)
    r = simulate(scenario.plant, controller, scenario.reference, scenario.disturbance, sensor=scenario.sensor,
                 actuator=actuator, raise_on_divergence=False, **sim)
    tau = r.tau[:: int(round(sim["control_period"] / sim["dt"]))]
    return float(np.abs(np.diff(tau[3 * len(tau) // 4:], axis=0)).mean(axis=0).max())


def test_the_rule_predicts_where_the_tuned_gains_lose_stability():
    """The gains tuned with a one-period delay and a 200 Hz torque loop (examples/tuned_hardware.toml,
    the Section 5 stand-in, differenced velocity): the rule says they hold their own actuator and
    first lose the layer at delay d*; the compiled loop is smooth one period before d* and chatters
    one period after. The s-only map (κ = 0, true velocity) puts d* later, where the loop chatters."""
    from pathlib import Path

    from fxsmc.scenario import load
    from fxsmc.tune.rule import layer_stability

    sc = load(Path(__file__).parents[1] / "examples" / "tuned_hardware.toml")
    T, t_final = sc.simulation["control_period"], sc.simulation["t_final"]
    rule = layer_stability(sc.controller, sc.plant, sc.reference, T, t_final, sc.actuator, sc.sensor)
    assert rule.stable and rule.delay_margin >= sc.actuator.delay
    s_only = layer_stability(sc.controller, sc.plant, sc.reference, T, t_final, sc.actuator, surface=False)
    first = rule.delay_margin + 1
    assert s_only.delay_margin + 1 > first + 1
    assert _chattering(sc, sc.controller, Actuator(delay=first - 1)) < 0.5  # the encoder's own, about 0.15
    assert _chattering(sc, sc.controller, Actuator(delay=first + 1)) > 5.0
    assert _chattering(sc, sc.controller, Actuator(delay=s_only.delay_margin)) > 5.0
    # Table 1's s0 = 5e-3 in the same loop: far outside, at any delay
    table1 = layer_stability(FCFSMC(), sc.plant, sc.reference, T, t_final, sc.actuator, sc.sensor)
    assert not table1.stable and table1.delay_margin == -1


def test_the_rule_with_the_surface_s_slope_predicts_the_stand_in_s_boundary_where_the_s_only_map_fails():
    """Table 1's gains on the Section 5 stand-in with one period of delay, s0 = s0*/g: smooth at
    g = 0.8 g_crit (the map with κ and the differenced velocity), chattering at g = 0.8, which the
    s-only map (g_crit = 1) calls stable."""
    from pathlib import Path

    from fxsmc.scenario import load
    from fxsmc.tune.rule import layer_stability

    sc = load(Path(__file__).parents[1] / "examples" / "experiment_fcfsmc.toml")
    sc = dataclasses.replace(sc, simulation=dict(sc.simulation, t_final=10.0))
    T, act = sc.simulation["control_period"], Actuator(delay=1)
    rule = layer_stability(sc.controller, sc.plant, sc.reference, T, 10.0, act, sc.sensor)
    s_only = layer_stability(sc.controller, sc.plant, sc.reference, T, 10.0, act, surface=False)
    assert s_only.critical_gain == pytest.approx(1.0, rel=1e-9) and rule.critical_gain < 0.8 < s_only.critical_gain
    smooth = dataclasses.replace(sc.controller, s0=rule.s0_star / (0.8 * rule.critical_gain))
    lost = dataclasses.replace(sc.controller, s0=rule.s0_star / 0.8)
    assert _chattering(sc, smooth, act) < 0.5
    assert _chattering(sc, lost, act) > 2.0


def test_the_rule_refuses_what_it_does_not_model():
    from fxsmc import SFSMC
    from fxsmc.tune.rule import critical_gain, layer_stability

    plant, ref = TwoLinkArm.paper_true(), paper_reference()
    with pytest.raises(ParameterError, match="s0 > 0"):
        layer_stability(FCFSMC(s0=0.0), plant, ref, 1e-3, 1.0)
    with pytest.raises(ParameterError, match="FCFSMC and Fixed TSMC"):
        layer_stability(SFSMC(), plant, ref, 1e-3, 1.0)
    with pytest.raises(ParameterError, match="velocity filter"):
        layer_stability(_law(), plant, ref, 1e-3, 1.0, sensor=Sensor(velocity="difference", velocity_cutoff_hz=50.0))
    with pytest.raises(ParameterError, match="control_period"):
        critical_gain(Actuator(), 0.0)
