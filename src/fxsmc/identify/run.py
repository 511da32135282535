"""The identification of one log against one robot: read, check, prepare, split, fit, evaluate."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validation import ParameterError
from .log import JointLog, check_radians, read_log
from .options import IdentifyOptions
from .preprocess import Samples, prepare, split
from .regressor import friction_regressor, inertial_regressor
from .solve import Identification, identify_samples


@dataclass(frozen=True)
class IdentifyResult:
    """An identification and its evaluation on the training and held-out parts."""

    arm: object  # the RobotArm whose URDF was identified
    identification: Identification
    train: Samples
    test: Samples
    samples: int  # after resampling and trimming
    tau_urdf_test: np.ndarray
    tau_identified_test: np.ndarray
    rms: dict  # {"urdf": {"train": [..], "test": [..]}, "identified": {...}}

    @property
    def max_abs_identified_test(self) -> list[float]:
        return np.max(np.abs(self.tau_identified_test - self.test.tau), axis=0).tolist()


def revolute_mask(model) -> np.ndarray:
    from ..plants.robot_model import REVOLUTE, joint_kind

    return np.array([joint_kind(model, i) == REVOLUTE for i in range(1, model.njoints)])


def identify(log: str | Path | JointLog, arm, options: IdentifyOptions = IdentifyOptions()) -> IdentifyResult:
    """Identify ``arm``'s (a :class:`~fxsmc.plants.RobotArm`) inertial and friction parameters from ``log``."""
    model = arm.model
    n = model.nv
    if not isinstance(log, JointLog):
        log = read_log(log, n)
    elif log.n != n:
        raise ParameterError(f"{log.source}: the log has {log.n} joints but the robot {arm.name!r} has {n}")
    if log.t.size * n <= 13 * n:
        raise ParameterError(f"{log.source}: {log.t.size} samples x {n} joints = {log.t.size * n} equations, no more than "
                             f"the {13 * n} parameters (10 per body, 3 friction per joint): log more samples")
    lower, upper = arm.position_limits
    check_radians(log, revolute_mask(model), lower, upper)
    options = IdentifyOptions(**{**options.__dict__, "armature": tuple(options.armature_for(n))}) \
        if np.all(options.armature_for(n) == 0) and np.any(arm.armature > 0) else options
    samples = prepare(log, options.filter)
    train, test = split(samples, options.test_fraction)
    if len(test) < 2:
        raise ParameterError(f"{log.source}: the held-out part has {len(test)} samples; raise test_fraction or log longer")
    ident = identify_samples(model, train, options, lower=lower, upper=upper, velocity=arm.velocity_limits)
    return evaluate(arm, ident, train, test, len(samples))


def evaluate(arm, ident: Identification, train: Samples, test: Samples, samples: int) -> IdentifyResult:
    model = arm.model
    theta0 = ident.theta_urdf
    rms, predicted = {"urdf": {}, "identified": {}}, {}
    for part, s in (("train", train), ("test", test)):
        Y = inertial_regressor(model, s.q, s.dq, s.ddq)  # once per part, for both models
        Yf = friction_regressor(s.dq, ident.options.friction_smoothing)
        for label, theta, phi in (("urdf", theta0, np.zeros_like(ident.phi)), ("identified", ident.theta, ident.phi)):
            tau = (Y @ theta + Yf @ phi).reshape(s.q.shape) + ident.armature * s.ddq
            rms[label][part] = np.sqrt(np.mean((tau - s.tau) ** 2, axis=0)).tolist()
            predicted[label, part] = tau
    return IdentifyResult(arm=arm, identification=ident, train=train, test=test, samples=samples,
                          tau_urdf_test=predicted["urdf", "test"], tau_identified_test=predicted["identified", "test"],
                          rms=rms)
