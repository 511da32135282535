r"""The linear-in-parameters model τ = Y(q, q̇, q̈) θ + Y_f(q̇) φ of a rigid arm with friction.

* Y is Pinocchio's joint-torque regressor (``pinocchio.computeJointTorqueRegressor``), one
  (n × 10n) block per sample; θ stacks, body by body in joint order, Pinocchio's dynamic
  parameters ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` (first moment and
  rotational inertia about the joint frame's origin, in the joint frame).
* Y_f: per joint i, τ_f,i = f_v,i q̇_i + f_c,i tanh(q̇_i / ε) + f_0,i (viscous, smoothed Coulomb,
  offset), the plant's friction model (:class:`fxsmc.plants.RobotArm`) plus a constant offset.
* The armature (rotor inertia) is known and enters as τ - diag(armature) q̈.

Samples are stacked sample-major: row ``k n + i`` is joint i at sample k.
"""

from __future__ import annotations

import numpy as np

#: Pinocchio's dynamic-parameter order for one body
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
FRICTION_PARAMETERS = ("fv", "fc", "f0")


def parameter_names(n: int) -> list[str]:
    """Names of θ (``m1``, ``mx1``, ..., ``Izz<n>``, joints numbered from 1) then φ (``fv1``,
    ``fc1``, ``f01``, ...)."""
    return ([f"{p}{j}" for j in range(1, n + 1) for p in BODY_PARAMETERS]
            + [f"{p}{j}" for j in range(1, n + 1) for p in FRICTION_PARAMETERS])


def inertial_parameters(model) -> np.ndarray:
    """θ of a Pinocchio model (10 per body, joint order)."""
    return np.concatenate([np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)])


def inertial_regressor(model, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """Stacked Y (N n × 10 n) at the N samples (rows of q, dq, ddq)."""
    import pinocchio as pin

    data = model.createData()
    N, n = q.shape
    Y = np.empty((N, n, 10 * n))
    for k in range(N):
        Y[k] = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
    return Y.reshape(N * n, 10 * n)


def friction_regressor(dq: np.ndarray, eps: float) -> np.ndarray:
    """Stacked Y_f (N n × 3 n): joint i's row holds [q̇_i, tanh(q̇_i/ε), 1] in its columns."""
    N, n = dq.shape
    Yf = np.zeros((N, n, 3 * n))
    idx = np.arange(n)
    Yf[:, idx, 3 * idx] = dq
    Yf[:, idx, 3 * idx + 1] = np.tanh(dq / eps)
    Yf[:, idx, 3 * idx + 2] = 1.0
    return Yf.reshape(N * n, 3 * n)


def full_regressor(model, q, dq, ddq, eps: float) -> np.ndarray:
    """[Y, Y_f] (N n × 13 n)."""
    return np.hstack([inertial_regressor(model, q, dq, ddq), friction_regressor(dq, eps)])
