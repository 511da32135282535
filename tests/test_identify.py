"""fxsmc identify: exact recovery, stated uncertainty, physical consistency, URDF round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from fxsmc.identify.consistent import is_consistent, pseudo_inertia, theta_from_xi, xi_from_theta  # noqa: E402
from fxsmc.identify.options import IdentifyOptions  # noqa: E402
from fxsmc.identify.preprocess import Samples  # noqa: E402
from fxsmc.identify.regressor import full_regressor, inertial_parameters, inertial_regressor  # noqa: E402
from fxsmc.identify.solve import ExcitationError, identify_samples, weighted_least_squares  # noqa: E402
from fxsmc.plants.robot import RobotArm  # noqa: E402

from _identify_cases import torques, trajectory, true_arm, write_arm3, write_log  # noqa: E402


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    return write_arm3(tmp_path_factory.mktemp("arm3"))


@pytest.fixture(scope="module")
def arm(urdf):
    return RobotArm.from_urdf(urdf)


@pytest.fixture(scope="module")
def plant(urdf):
    return true_arm(urdf)


def true_x(plant) -> np.ndarray:
    """The true standard parameters [θ, φ] (friction offset 0)."""
    fv, fc = plant.friction_viscous, plant.friction_coulomb
    return np.r_[inertial_parameters(plant.pinocchio_model()), np.c_[fv, fc, np.zeros(3)].ravel()]


def exact_samples(plant, seconds=6.0, dt=2e-3, seed=0, still=()):
    t = np.arange(0.0, seconds, dt)
    q, dq, ddq = trajectory(t, plant.n, seed, still=still)
    return Samples(t, q, dq, ddq, torques(plant, q, dq, ddq))


def test_log_cholesky_round_trip_and_consistency():
    rng = np.random.default_rng(3)
    for _ in range(20):
        xi = rng.normal(size=10)
        theta = theta_from_xi(xi)
        assert is_consistent(theta)
        assert np.allclose(xi_from_theta(theta), xi, atol=1e-10)
    # an inconsistent body (inertia violating the triangle inequality) is refused
    bad = np.array([1.0, 0, 0, 0, 0.1, 0, 0.01, 0, 0, 0.01])
    assert not is_consistent(bad) and np.linalg.eigvalsh(pseudo_inertia(bad))[0] < 0


def test_noise_free_log_recovers_base_parameters(arm, plant):
    s = exact_samples(plant)
    ident = identify_samples(arm.model, s, IdentifyOptions(), **_limits(arm))
    beta_true = ident.base.K @ true_x(plant)
    assert np.linalg.norm(ident.beta - beta_true) <= 1e-8 * np.linalg.norm(beta_true)
    assert np.max(np.abs(ident.beta - beta_true) / np.maximum(np.abs(beta_true), 1e-3 * np.abs(beta_true).max())) < 1e-8
    # the consistent fit keeps them (the true robot is consistent, so nothing pulls it away)
    assert np.linalg.norm(ident.base.K @ ident.x - beta_true) <= 1e-6 * np.linalg.norm(beta_true)
    assert ident.physically_consistent
    # and predicts the torques: the regressor with the identified θ, φ is the plant's RNEA + friction
    tau = ident.predict(arm.model, s)
    assert np.max(np.abs(tau - s.tau)) < 1e-6 * np.max(np.abs(s.tau))


def test_base_parameters_group_what_the_torques_cannot_separate(arm, plant):
    s = exact_samples(plant, seconds=2.0)
    ident = identify_samples(arm.model, s, IdentifyOptions(), **_limits(arm))
    W = full_regressor(arm.model, s.q, s.dq, s.ddq, 1e-2)
    # W x = W_b K x for any x: the grouping is an identity of the regressor
    x = np.random.default_rng(0).normal(size=W.shape[1])
    assert np.allclose(W @ x, W[:, ident.base.independent] @ (ident.base.K @ x), rtol=1e-9, atol=1e-9 * np.abs(W @ x).max())
    names = ident.base.labels()
    assert "m1" not in " ".join(names).split()  # the first body's mass never moves a torque
    assert any(name.startswith("Izz1") for name in names)  # Izz1 regroups with the outer bodies'
    assert ident.base.count < W.shape[1]


def test_noisy_estimates_fall_within_their_stated_deviations(arm, plant):
    """With white torque noise, (β̂ - β)/std is standard normal: over 200 seeds x 24 parameters
    about 95 % fall within 2 std and the mean square is about 1."""
    s = exact_samples(plant, seconds=4.0, dt=4e-3)
    base = identify_samples(arm.model, s, IdentifyOptions(), **_limits(arm)).base
    W = full_regressor(arm.model, s.q, s.dq, s.ddq, 1e-2)[:, base.independent]
    beta_true = base.K @ true_x(plant)
    sigma = np.array([0.2, 0.1, 0.05])
    z = []
    for seed in range(200):
        noise = np.random.default_rng(100 + seed).normal(size=s.tau.shape) * sigma
        beta, cov, est_sigma, *_ = weighted_least_squares(W, (s.tau + noise).reshape(-1), 3)
        assert np.allclose(est_sigma, sigma, rtol=0.1)
        z.append((beta - beta_true) / np.sqrt(np.diag(cov)))
    z = np.concatenate(z)
    assert 0.93 <= np.mean(np.abs(z) < 2) <= 0.97
    assert 0.85 <= np.mean(z**2) <= 1.15


def test_rank_deficient_log_is_refused_naming_parameters_or_regularised(arm, plant):
    s = exact_samples(plant, seconds=3.0, still=(2,))  # joint 3 never moves
    with pytest.raises(ExcitationError) as err:
        identify_samples(arm.model, s, IdentifyOptions(), **_limits(arm))
    assert "fv3" in str(err.value) and "rank_deficient" in str(err.value)
    ident = identify_samples(arm.model, s, IdentifyOptions(rank_deficient="regularize"), **_limits(arm))
    assert ident.unexcited and ident.physically_consistent
    # the pseudo-inverse's covariance is 0 along what the log never saw (fv3, fc3: measured 4e-25 and 0),
    # which is no measurement: those parameters are marked free, the others are not
    labels = ident.base.labels()
    assert sorted(np.array(labels)[ident.beta_undetermined]) == sorted(ident.unexcited) == ["fc3", "fv3"]
    for j in range(3):
        assert is_consistent(ident.theta[10 * j : 10 * j + 10])
    # what the log does see is still fitted
    assert np.sqrt(np.mean((ident.predict(arm.model, s) - s.tau) ** 2)) < 1e-3 * np.sqrt(np.mean(s.tau**2))


def test_identified_urdf_round_trips_through_pinocchio(tmp_path, urdf, arm, plant):
    from fxsmc.identify.run import identify
    from fxsmc.identify.outputs import write_outputs

    t = np.arange(0.0, 8.0, 2e-3)
    q, dq, ddq = trajectory(t, 3, seed=1)
    log = write_log(tmp_path / "log.csv", t, q, dq, torques(plant, q, dq, ddq))
    result = identify(log, arm, IdentifyOptions(cutoff_hz=15.0))
    write_outputs(result, tmp_path / "out")
    model = pin.buildModelFromUrdf(str(tmp_path / "out" / "identified.urdf"))
    assert model.nv == 3
    rng = np.random.default_rng(5)
    data = model.createData()
    for _ in range(10):
        qr, vr, ar = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)
        Y = inertial_regressor(arm.model, qr[None], vr[None], ar[None])
        assert np.allclose(pin.rnea(model, data, qr, vr, ar), Y @ result.identification.theta, rtol=1e-9, atol=1e-9)
    again = RobotArm.from_urdf(tmp_path / "out" / "identified.urdf")
    assert np.allclose(inertial_parameters(again.model), result.identification.theta, atol=1e-9)
    summary = json.loads((tmp_path / "out" / "identify.json").read_text())
    assert summary["physically_consistent"] is True
    # held out: the identified model beats the URDF on every joint
    assert all(i < u for i, u in zip(summary["rms_identified"]["test"], summary["rms_urdf"]["test"]))


def _limits(arm):
    lo, hi = arm.position_limits
    return dict(lower=lo, upper=hi, velocity=arm.velocity_limits)


def test_panda_payload_urdf_round_trip_with_locked_fingers(tmp_path):
    """The Panda's last body merges link 7, the hand and the two locked fingers: the written URDF,
    loaded with the same fingers locked, has exactly the identified bodies."""
    from fxsmc.identify.urdf import write_identified_urdf

    arm = RobotArm.example("panda")
    plant = RobotArm.example("panda", payload_mass=1.5, payload_com=(0.0, 0.0, 0.1))
    t = np.arange(0.0, 3.0, 2e-3)
    q, dq, ddq = trajectory(t, 7, seed=4, amplitude=0.6)
    q = q + np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    model = plant.pinocchio_model()
    data = model.createData()
    s = Samples(t, q, dq, ddq, np.array([pin.rnea(model, data, *x) for x in zip(q, dq, ddq)]))
    ident = identify_samples(arm.model, s, IdentifyOptions(payload=True), **_limits(arm))
    assert ident.payload[0] == pytest.approx(1.5, rel=1e-6)
    assert np.allclose(ident.payload[1:4] / ident.payload[0], [0.0, 0.0, 0.1], atol=1e-6)
    path = write_identified_urdf(arm.urdf, dict(arm.locked_joints), ident.theta, tmp_path / "identified.urdf")
    again = RobotArm.from_urdf(path, locked_joints=dict(arm.locked_joints))
    assert np.allclose(inertial_parameters(again.model), ident.theta, rtol=1e-9, atol=1e-9)
    assert np.allclose(inertial_parameters(again.model), inertial_parameters(plant.pinocchio_model()), atol=1e-5)
