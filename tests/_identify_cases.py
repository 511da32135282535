"""A small 3-joint arm and synthetic logs for the identification tests."""

from __future__ import annotations

import numpy as np

ARM3_URDF = """<?xml version="1.0"?>
<robot name="arm3">
  <link name="base"><inertial><origin xyz="0 0 0.05"/><mass value="2.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0.01 0.02 0.12" rpy="0 0 0"/><mass value="3.0"/>
    <inertia ixx="0.03" ixy="0.001" ixz="0.002" iyy="0.028" iyz="-0.001" izz="0.012"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.15 0.005 0.01"/><mass value="2.2"/>
    <inertia ixx="0.006" ixy="0.0005" ixz="0.0002" iyy="0.03" iyz="0.0003" izz="0.031"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0.12 -0.01 0.0"/><mass value="1.1"/>
    <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.012" iyz="0.0001" izz="0.0125"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0.02 0 0"/><mass value="0.3"/>
    <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="80" velocity="2.5"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.25" rpy="1.5707963 0 0"/><axis xyz="0 0 1"/><limit lower="-2.0" upper="2.0" effort="80" velocity="2.5"/></joint>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="40" velocity="3.0"/></joint>
  <joint name="tool_fixed" type="fixed"><parent link="link3"/><child link="tool"/><origin xyz="0.25 0 0"/></joint>
</robot>
"""

HEADER = lambda n, dq=True: ",".join(["t"] + [f"q{i}" for i in range(1, n + 1)]  # noqa: E731
                                     + ([f"dq{i}" for i in range(1, n + 1)] if dq else [])
                                     + [f"tau{i}" for i in range(1, n + 1)])


def write_arm3(tmp_path):
    path = tmp_path / "arm3.urdf"
    path.write_text(ARM3_URDF)
    return path


def trajectory(t: np.ndarray, n: int, seed: int = 0, amplitude: float = 0.7, still=()):
    """A sum of three sines per joint, exact q, q̇, q̈; the joints in ``still`` stay at 0.3 rad."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 2.5, (3, n))
    a = rng.uniform(0.3, 1.0, (3, n)) * amplitude / 2
    ph = rng.uniform(0, 2 * np.pi, (3, n))
    q = sum(a[k] * np.sin(np.outer(t, w[k]) + ph[k]) for k in range(3))
    dq = sum(a[k] * w[k] * np.cos(np.outer(t, w[k]) + ph[k]) for k in range(3))
    ddq = sum(-a[k] * w[k] ** 2 * np.sin(np.outer(t, w[k]) + ph[k]) for k in range(3))
    for j in still:
        q[:, j], dq[:, j], ddq[:, j] = 0.3, 0.0, 0.0
    return q, dq, ddq


def true_arm(urdf, mass_scale=1.15, armature=0.0):
    """The 'real' robot: 1.2 kg payload, friction, links ``mass_scale`` heavier than the URDF says
    (and a known rotor ``armature``)."""
    from fxsmc.plants.robot import RobotArm

    return RobotArm.from_urdf(urdf, armature=armature, payload_mass=1.2, payload_com=(0.05, 0.01, 0.02), mass_scale=mass_scale,
                              friction_viscous=[0.4, 0.3, 0.2], friction_coulomb=[0.8, 0.6, 0.3], friction_smoothing=1e-2)


def torques(arm, q, dq, ddq) -> np.ndarray:
    return np.array([arm.inverse_dynamics(q[k], dq[k], ddq[k]) for k in range(q.shape[0])])


def write_log(path, t, q, dq, tau, with_dq=True):
    n = q.shape[1]
    cols = [t[:, None], q] + ([dq] if with_dq else []) + [tau]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=HEADER(n, with_dq), comments="", fmt="%.12g")
    return path
