"""The measurement model of the loop: encoder grid and velocity by differencing."""

import math

import numpy as np
import pytest

from fxsmc import FCFSMC, Sensor, simulate
from fxsmc._validation import ParameterError
from fxsmc.simulation import _loop


def measure_config(sensor: Sensor, period: float) -> np.ndarray:
    cfg = np.zeros(_loop.CFG_SIZE)
    cfg[_loop.CFG_DT] = period
    cfg[_loop.CFG_CTRL_EVERY] = 1
    cfg[_loop.CFG_QUANTUM] = sensor.quantum
    cfg[_loop.CFG_VEL_MODE] = _loop.VEL_DIFFERENCE if sensor.velocity == "difference" else _loop.VEL_TRUE
    cfg[_loop.CFG_VEL_ALPHA] = sensor.filter_alpha(period)
    return cfg


def test_quantised_positions_lie_on_the_encoder_grid(rng):
    sensor = Sensor(encoder_bits=17)
    cfg = measure_config(sensor, 5e-3)
    H = np.zeros((_loop.H_ROWS, 2))
    qm, dqm = np.empty(2), np.empty(2)
    quantum = 2 * math.pi / 2**17
    for q in rng.uniform(-3, 3, (200, 2)):
        _loop._measure(cfg, 0, q, np.zeros(2), H, qm, dqm)
        steps = qm / quantum
        assert steps == pytest.approx(np.round(steps), abs=1e-6)
        assert np.all(np.abs(qm - q) <= quantum / 2 + 1e-15)


def test_differenced_velocity_of_a_known_motion(rng):
    period, bits = 5e-3, 17
    quantum = 2 * math.pi / 2**bits
    cfg = measure_config(Sensor(encoder_bits=bits, velocity="difference"), period)
    H = np.zeros((_loop.H_ROWS, 2))
    qm, dqm = np.empty(2), np.empty(2)
    v = np.array([0.3, -1.1])
    for k in range(100):
        q = 0.2 + v * k * period
        _loop._measure(cfg, k, q, v, H, qm, dqm)
        if k > 0:
            # one quantum of error at each end of the difference, divided by the period
            assert np.all(np.abs(dqm - v) <= quantum / period + 1e-12)


def test_filtered_velocity_converges_to_a_constant_rate():
    period = 1e-3
    cfg = measure_config(Sensor(velocity="difference", velocity_cutoff_hz=20.0), period)
    H = np.zeros((_loop.H_ROWS, 1))
    qm, dqm = np.empty(1), np.empty(1)
    for k in range(400):
        _loop._measure(cfg, k, np.array([0.5 * k * period]), np.array([0.0]), H, qm, dqm)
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
