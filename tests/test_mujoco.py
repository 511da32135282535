"""MuJoCo, reading the same URDF, against the compiled RobotArm kernels: M(q), the bias forces,
and a closed loop."""

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")
pytest.importorskip("mujoco")

from fxsmc import FCFSMC, Actuator, Sensor, simulate  # noqa: E402
from fxsmc.engines.mujoco import mujoco_model, simulate_mujoco  # noqa: E402
from fxsmc.plants.robot import RobotArm  # noqa: E402
from fxsmc.references import constant_reference  # noqa: E402
from fxsmc.signals import SeriesSignal, Term  # noqa: E402

# measured: 2e-15 for the URDF as it is; 1.5e-12 with the payload, whose point mass MuJoCo
# needs to give a 1e-12 kg m^2 rotational inertia
TOL = 1e-10
UNCERTAIN = dict(armature=0.1, payload_mass=1.5, payload_com=(0.01, -0.02, 0.1), mass_scale=1.2)


@pytest.mark.parametrize("options", [{}, UNCERTAIN], ids=["urdf", "uncertain"])
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_mass_matrix_and_bias_agree_with_mujoco(name, options):
    robot = RobotArm.example(name, **options)
    mj = mujoco_model(robot)
    rng = np.random.default_rng(11)
    lo, hi = robot.position_limits
    for _ in range(20):
        q, dq = rng.uniform(lo, hi), rng.normal(0, 2, robot.n)
        M, cq, g = robot.terms(q, dq)
        M_mj, bias_mj = mj.terms(q, dq)
        assert np.abs(M - M_mj).max() < TOL * np.abs(M).max()
        assert np.abs(cq + g - bias_mj).max() < TOL * np.abs(cq + g).max()


@pytest.mark.parametrize("name, locked", [("ur5", {"wrist_3_joint": 0.7, "elbow_joint": -1.1}),
                                          ("panda", {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03, "panda_joint7": 0.4})])
def test_joints_locked_at_values_agree_with_mujoco(name, locked):
    robot = RobotArm.example(name, locked_joints=locked, payload_mass=0.5)
    mj = mujoco_model(robot)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, dq = rng.uniform(-1, 1, robot.n), rng.normal(0, 2, robot.n)
        M, cq, g = robot.terms(q, dq)
        M_mj, bias_mj = mj.terms(q, dq)
        assert np.abs(M - M_mj).max() < TOL * np.abs(M).max()
        assert np.abs(cq + g - bias_mj).max() < TOL * np.abs(cq + g).max()


def GravityPD(model, kp=200.0, kd=20.0):
    """τ = G0(q) - Kp e - Kd ė on the nominal model (eq. 75, stabilising sign): the engine runs
    fxsmc's compiled control instant, so the law is a compiled one."""
    from fxsmc import PDGravity

    return PDGravity(model=model, kp=kp, kd=kd)


def rk4_reference(robot, controller, reference, disturbance, q0, t_final, dt, every=1, limit=np.inf):
    """The same loop integrated by the compiled kernels: RK4, the law saturated at ``limit``
    and held over ``every`` steps."""
    rt = controller.realtime()
    q, dq = np.array(q0, float), np.zeros(robot.n)
    for k in range(int(round(t_final / dt))):
        t = k * dt
        if k % every == 0:
            q_d, dq_d, ddq_d = reference.evaluate(t)
            tau = np.clip(rt(t, q, dq, q_d, dq_d, ddq_d), -limit, limit)

        def f(ts, x, v):
            return v, robot.forward_dynamics(x, v, tau, disturbance.evaluate(ts)[0])

        k1 = f(t, q, dq)
        k2 = f(t + dt / 2, q + dt / 2 * k1[0], dq + dt / 2 * k1[1])
        k3 = f(t + dt / 2, q + dt / 2 * k2[0], dq + dt / 2 * k2[1])
        k4 = f(t + dt, q + dt * k3[0], dq + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dq = dq + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q, dq


def test_closed_loop_agrees_with_the_compiled_plant():
    robot = RobotArm.example("ur5", **UNCERTAIN, friction_viscous=0.5, friction_coulomb=0.8, friction_smoothing=0.05)
    controller = GravityPD(robot.nominal())
    q0 = [0.3, -1.2, 1.4, -0.5, 0.8, 0.1]
    reference = constant_reference([0.0, -1.0, 1.2, -0.3, 0.6, 0.0])
    disturbance = SeriesSignal(offset=(0.0,) * 6, terms=(Term(1, "sin", 2.0, 30.0),))
    t_final, dt = 0.1, 1e-3
    result = simulate_mujoco(robot, controller, reference, disturbance, q0=q0, t_final=t_final, dt=dt)
    q, dq = rk4_reference(robot, controller, reference, disturbance, q0, t_final, dt)
    assert result.t[-1] == pytest.approx(t_final)
    assert np.abs(result.q[-1] - q).max() < 1e-10  # measured 1.3e-14
    assert np.abs(result.dq[-1] - dq).max() < 1e-9  # measured 8.6e-13
    assert np.abs(result.q[-1] - result.q[0]).max() > 1e-2  # the arm did move
    assert result.metrics.samples == 101


def test_held_saturated_law_and_kept_samples():
    robot = RobotArm.example("panda", armature=0.1, payload_mass=1.0, friction_viscous=0.3)
    controller = GravityPD(robot.nominal(), kp=400.0, kd=40.0)
    q0 = [0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7]
    reference = constant_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    disturbance = SeriesSignal(offset=(0.0,) * 7, terms=(Term(3, "sin", 1.0, 20.0),))
    result = simulate_mujoco(robot, controller, reference, disturbance, q0=q0, t_final=0.05, dt=5e-4,
                             control_period=2.5e-3, torque_limit=10.0, keep_every=10)
    q, _ = rk4_reference(robot, controller, reference, disturbance, q0, 0.05, 5e-4, every=5, limit=10.0)
    assert np.abs(result.q[-1] - q).max() < 1e-10
    assert result.t == pytest.approx(np.arange(11) * 5e-3)
    assert result.metrics.samples == 101
    assert np.abs(result.tau).max() == pytest.approx(10.0)
    assert max(result.metrics.saturated_fraction) > 0
    full = simulate_mujoco(robot, controller, reference, disturbance, q0=q0, t_final=0.05, dt=5e-4,
                           control_period=2.5e-3, torque_limit=10.0)
    assert np.array_equal(full.q[::10], result.q)
    blocks = full.tau[:100].reshape(20, 5, 7)  # the law is held over each 5-step control period
    assert np.array_equal(blocks, np.repeat(blocks[:, :1], 5, axis=1))
    assert np.any(blocks[1:, 0] != blocks[:-1, 0])  # and changes between periods


def test_bad_input_is_refused():
    from fxsmc._validation import ParameterError

    robot = RobotArm.example("ur5")
    controller = GravityPD(robot.nominal())
    reference = constant_reference([0.0] * 6)
    with pytest.raises(ParameterError, match="q0 must have 6 finite entries"):
        simulate_mujoco(robot, controller, reference, q0=[0.0] * 7, t_final=0.01, dt=1e-3)
    with pytest.raises(ParameterError, match="control_period must be a positive multiple of dt"):
        simulate_mujoco(robot, controller, reference, q0=[0.0] * 6, t_final=0.01, dt=1e-3, control_period=1.5e-3)
    with pytest.raises(ParameterError, match="reference has 2 channels but the plant has 6 joints"):
        simulate_mujoco(robot, controller, constant_reference([0.0, 0.0]), q0=[0.0] * 6, t_final=0.01, dt=1e-3)
    with pytest.raises(ParameterError, match="integrator must be 'rk4' with the MuJoCo engine"):
        simulate_mujoco(robot, controller, reference, q0=[0.0] * 6, t_final=0.01, dt=1e-3, integrator="euler")
    with pytest.raises(ParameterError, match="controller must be an fxsmc Controller"):
        simulate_mujoco(robot, object(), reference, q0=[0.0] * 6, t_final=0.01, dt=1e-3)
    with pytest.raises(ParameterError, match="one noise stream"):
        simulate_mujoco(robot, controller, reference, q0=[0.0] * 6, t_final=0.01, dt=1e-3, seed=3,
                        sensor=Sensor(noise_q=1e-4, seed=4))


def test_hardware_blocks_agree_with_the_compiled_loop():
    """Delay, a 100 Hz torque loop (MuJoCo's own filter actuator, integrated by its RK4) and torque
    noise (the same draws): MuJoCo and the compiled loop run the same closed loop."""
    robot = RobotArm.example("ur5", **UNCERTAIN)
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1, s0=0.01)
    reference = constant_reference([0.0, -1.0, 1.2, -0.3, 0.6, 0.0])
    kw = dict(q0=[0.3, -1.2, 1.4, -0.5, 0.8, 0.1], t_final=0.1, dt=1e-4, control_period=1e-3, keep_every=100)
    actuator = Actuator(delay=2, bandwidth_hz=100.0, torque_noise=0.2)
    ours = simulate(robot, law, reference, actuator=actuator, **kw)
    theirs = simulate_mujoco(robot, law, reference, actuator=actuator, **kw)
    ideal = simulate_mujoco(robot, law, reference, **kw)
    assert np.abs(ours.q[-1] - theirs.q[-1]).max() < 1e-8
    assert np.abs(ours.dq[-1] - theirs.dq[-1]).max() < 1e-6
    assert np.abs(ideal.q[-1] - theirs.q[-1]).max() > 1e-4  # the blocks act


def test_a_mujoco_scenario_takes_rk4_and_the_actuator():
    from fxsmc._validation import ParameterError
    from fxsmc.scenario import build

    doc = {"plant": {"model": "robot", "robot": "ur5"}, "controller": {"type": "pd-gravity", "kp": 100.0, "kd": 20.0},
           "reference": {"type": "constant", "value": [0.0, -1.0, 1.2, -0.3, 0.6, 0.0]},
           "simulation": {"engine": "mujoco", "integrator": "rk4", "t_final": 0.02, "dt": 1e-3,
                          "q0": [0.3, -1.2, 1.4, -0.5, 0.8, 0.1]},
           "actuator": {"delay": 1}}
    result = build(doc).run()
    assert result.info["engine"] == "mujoco" and result.info["actuator_delay"] == 1
    doc["simulation"]["integrator"] = "euler"
    with pytest.raises(ParameterError, match="engine 'mujoco' integrates with RK4.*remove integrator"):
        build(doc)


def _sensor_runs(sensor, actuator=None):
    robot = RobotArm.example("ur5", **UNCERTAIN)
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1, s0=0.01)
    reference = constant_reference([0.0, -1.0, 1.2, -0.3, 0.6, 0.0])
    kw = dict(q0=[0.3, -1.2, 1.4, -0.5, 0.8, 0.1], t_final=0.1, dt=1e-4, control_period=1e-3, keep_every=10,
              sensor=sensor, actuator=actuator)
    return simulate(robot, law, reference, **kw), simulate_mujoco(robot, law, reference, **kw)


@pytest.mark.parametrize("sensor", [Sensor(encoder_bits=16, velocity="difference", velocity_cutoff_hz=200.0),
                                    Sensor(encoder_bits=16, velocity="difference", noise_q=2e-5, seed=7)],
                         ids=["difference-filter", "noise"])
def test_the_sensor_block_runs_in_mujoco_as_in_the_compiled_loop(sensor):
    """The same compiled control instant on both engines: while the states agree (to 1e-8 here),
    the encoder gives the same readings at the same instants, so the law, fed bitwise the same
    measured state and reference, gives bitwise the same sliding variable and torque."""
    ours, theirs = _sensor_runs(sensor)
    assert np.abs(ours.q - theirs.q).max() < 1e-8
    assert np.abs(ours.dq - theirs.dq).max() < 1e-6
    assert np.array_equal(ours.s, theirs.s)  # the samples kept are control instants: the measured state's
    assert np.array_equal(ours.tau, theirs.tau)
    for key in ("settling_time", "mae", "total_variation", "energy_integral", "saturated_fraction"):
        a, b = getattr(ours.metrics, key), getattr(theirs.metrics, key)
        assert np.allclose(np.array(a, dtype=float), np.array(b, dtype=float), rtol=1e-6, atol=1e-9, equal_nan=True), key
    exact, _ = _sensor_runs(None)
    assert np.abs(exact.q[-1] - ours.q[-1]).max() > 1e-6  # the sensor acts


def test_mujoco_draws_the_compiled_loops_noise_stream_of_its_seed():
    """Sensor and torque noise from the seed's stream, the compiled loop's run 0: the same position
    draws (bitwise the same readings, so the same law outputs) and the same torque draws (the
    states agree far inside what one draw of 0.3 N m moves them); another seed, other draws."""
    sensor, actuator = Sensor(encoder_bits=16, velocity="difference", noise_q=2e-5, seed=21), Actuator(torque_noise=0.3)
    ours, theirs = _sensor_runs(sensor, actuator)
    assert np.array_equal(ours.tau, theirs.tau) and np.array_equal(ours.s, theirs.s)
    assert np.abs(ours.q - theirs.q).max() < 1e-8
    _, other = _sensor_runs(Sensor(encoder_bits=16, velocity="difference", noise_q=2e-5, seed=22), actuator)
    assert not np.array_equal(other.s, theirs.s)
    assert np.abs(other.q[-1] - theirs.q[-1]).max() > 1e-6


def test_a_mujoco_scenario_takes_the_sensor():
    from fxsmc.scenario import build

    doc = {"plant": {"model": "robot", "robot": "ur5"}, "controller": {"type": "pd-gravity", "kp": 100.0, "kd": 20.0},
           "reference": {"type": "constant", "value": [0.0, -1.0, 1.2, -0.3, 0.6, 0.0]},
           "simulation": {"engine": "mujoco", "t_final": 0.02, "dt": 1e-3, "q0": [0.3, -1.2, 1.4, -0.5, 0.8, 0.1]},
           "sensor": {"encoder_bits": 12, "velocity": "difference"}}
    sc = build(doc)
    result = sc.run(keep_every=1)
    direct = simulate_mujoco(sc.plant, sc.controller, sc.reference, sc.disturbance, sensor=sc.sensor,
                             q0=doc["simulation"]["q0"], t_final=0.02, dt=1e-3)
    assert result.info["engine"] == "mujoco"
    assert np.array_equal(result.tau, direct.tau)
    ideal = simulate_mujoco(sc.plant, sc.controller, sc.reference, sc.disturbance, q0=doc["simulation"]["q0"],
                            t_final=0.02, dt=1e-3)
    assert not np.array_equal(result.tau, ideal.tau)  # 12 bits: the readings differ from the state
