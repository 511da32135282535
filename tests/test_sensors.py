"""The measurement model of the loop: encoder grid and velocity by differencing."""

import math

import numpy as np
import pytest

from fxsmc import FCFSMC, Sensor, simulate
from fxsmc._validation import ParameterError
from fxsmc._kinds import INTEGRATOR_RK4, VELOCITY_DIFFERENCE, VELOCITY_TRUE
from fxsmc.plugins import IN
from fxsmc.simulation import _loop
from fxsmc.simulation._system import Config, new_workspace


def measure_config(sensor: Sensor, period: float) -> Config:
    return Config(t0=0.0, dt=period, ctrl_every=1, quantum=sensor.quantum,
                  velocity=VELOCITY_DIFFERENCE if sensor.velocity == "difference" else VELOCITY_TRUE,
                  velocity_alpha=sensor.filter_alpha(period), threshold=1e-4, divergence_limit=1e6, keep_every=1,
                  integrator=INTEGRATOR_RK4, rtol=1e-8, atol=1e-10, t_final=1.0, max_steps=1, delay=0, lag_rate=0.0,
                  torque_noise=0.0, noise_q=float(sensor.noise_q), noise_dq=float(sensor.noise_dq), seed=sensor.seed)


def measure(cfg, k, q, dq, ws):
    """The loop's sensor step; returns the measured (q, q̇) it hands the law."""
    _loop._measure(cfg, np.uint64(0), k, k, np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float),
                   ws)
    return ws.x_law[IN.q], ws.x_law[IN.dq]


def test_quantised_positions_lie_on_the_encoder_grid(rng):
    sensor = Sensor(encoder_bits=17)
    cfg = measure_config(sensor, 5e-3)
    ws = new_workspace(2, 1, 1, 0)
    quantum = 2 * math.pi / 2**17
    for q in rng.uniform(-3, 3, (200, 2)):
        qm, dqm = measure(cfg, 0, q, np.zeros(2), ws)
        steps = qm / quantum
        assert steps == pytest.approx(np.round(steps), abs=1e-6)
        assert np.all(np.abs(qm - q) <= quantum / 2 + 1e-15)


def test_differenced_velocity_of_a_known_motion(rng):
    period, bits = 5e-3, 17
    quantum = 2 * math.pi / 2**bits
    cfg = measure_config(Sensor(encoder_bits=bits, velocity="difference"), period)
    ws = new_workspace(2, 1, 1, 0)
    v = np.array([0.3, -1.1])
    for k in range(100):
        q = 0.2 + v * k * period
        qm, dqm = measure(cfg, k, q, v, ws)
        if k > 0:
            # one quantum of error at each end of the difference, divided by the period
            assert np.all(np.abs(dqm - v) <= quantum / period + 1e-12)


def test_filtered_velocity_converges_to_a_constant_rate():
    period = 1e-3
    cfg = measure_config(Sensor(velocity="difference", velocity_cutoff_hz=20.0), period)
    ws = new_workspace(1, 1, 1, 0)
    for k in range(400):
        qm, dqm = measure(cfg, k, [0.5 * k * period], [0.0], ws)
    assert dqm[0] == pytest.approx(0.5, rel=1e-6)


def test_sampled_loop_with_encoder_and_differencing_still_converges(arm):
    r = simulate(arm, FCFSMC(), q0=[1.0, 1.5], t_final=3.0, dt=1e-4, control_period=5e-3,
                 sensor=Sensor(encoder_bits=17, velocity="difference"), keep_every=50)
    # Table 1's gains were tuned for continuous time; sampled at 5 ms with a 17-bit encoder the
    # loop stays bounded and the error small, but the torque chatters by about 100 Nm per period
    assert r.status == "ok" and np.all(np.abs(r.e[-1]) < 1e-2)
    assert max(r.metrics.max_torque_jump) > 10.0


def test_sensor_validation():
    with pytest.raises(ParameterError, match="encoder_bits must be an integer"):
        Sensor(encoder_bits=0)
    with pytest.raises(ParameterError, match="velocity must be one of"):
        Sensor(velocity="observer")
