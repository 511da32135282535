"""A Pinocchio model of a fixed-base arm packed into one flat float64 array ``par``.

The layout is declared once, below, as a header and a per-joint record; every offset used by the
compiled kernels (:mod:`fxsmc.plants.rigid_body`) is generated from that declaration, so the
packer and the kernels cannot drift apart. Joint i (0-based, in Pinocchio's order, parents before
children) occupies ``par[HEADER_SIZE + i * JOINT_STRIDE : HEADER_SIZE + (i + 1) * JOINT_STRIDE]``.

Conventions are Pinocchio's: joint placements map the joint frame into its parent's frame at
q = 0 (x_parent = R x_joint + p), the body inertia of joint i is expressed in its joint frame
(mass, centre of mass c, rotational inertia about c), gravity is a base-frame vector.
"""

from __future__ import annotations

import numpy as np

from .._layout import Block, Blocks
from .._validation import ParameterError

REVOLUTE, PRISMATIC = 0.0, 1.0


#: header of ``par``, before the joint records
HEADER = Blocks(
    Block("n", 1, "number of joints"),
    Block("gravity", 3, "gravity vector in the base frame (m/s^2)"),
    Block("friction_smoothing", 1, "width eps (rad/s or m/s) of the Coulomb term fc tanh(q̇/eps)"),
)
#: one record per joint
JOINT = Blocks(
    Block("parent", 1, "index of the parent joint, -1 for the base"),
    Block("type", 1, "REVOLUTE (0) or PRISMATIC (1)"),
    Block("axis", 3, "unit joint axis in the joint frame"),
    Block("rotation", 9, "rotation of the joint placement, row-major (joint frame to parent frame)"),
    Block("translation", 3, "translation of the joint placement, in the parent frame (m)"),
    Block("mass", 1, "mass of the body moved by the joint (kg)"),
    Block("com", 3, "centre of mass of the body in the joint frame (m)"),
    Block("inertia", 9, "rotational inertia of the body about its centre of mass, row-major (kg m^2)"),
    Block("armature", 1, "rotor inertia reflected through the gearbox (kg m^2 or kg)"),
    Block("friction_viscous", 1, "viscous friction coefficient fv (N m s/rad or N s/m)"),
    Block("friction_coulomb", 1, "Coulomb friction level fc (N m or N)"),
)


HEADER_OFFSETS, HEADER_SIZE = HEADER.offsets, HEADER.size
JOINT_OFFSETS, JOINT_STRIDE = JOINT.offsets, JOINT.size

# the constants the kernels read, generated from the declaration above
H_N = HEADER_OFFSETS["n"]
H_GRAVITY = HEADER_OFFSETS["gravity"]
H_EPS = HEADER_OFFSETS["friction_smoothing"]
J_PARENT = JOINT_OFFSETS["parent"]
J_TYPE = JOINT_OFFSETS["type"]
J_AXIS = JOINT_OFFSETS["axis"]
J_ROT = JOINT_OFFSETS["rotation"]
J_TRANS = JOINT_OFFSETS["translation"]
J_MASS = JOINT_OFFSETS["mass"]
J_COM = JOINT_OFFSETS["com"]
J_INERTIA = JOINT_OFFSETS["inertia"]
J_ARMATURE = JOINT_OFFSETS["armature"]
J_FV = JOINT_OFFSETS["friction_viscous"]
J_FC = JOINT_OFFSETS["friction_coulomb"]


def packed_size(n: int) -> int:
    return HEADER_SIZE + n * JOINT_STRIDE


def block_view(par: np.ndarray, name: str, joint: int | None = None) -> np.ndarray:
    """The values of block ``name`` (of the header, or of joint ``joint``'s record)."""
    if joint is None:
        return HEADER.view(par, name)
    return JOINT.view(par, name, HEADER_SIZE + joint * JOINT_STRIDE)


# Pinocchio joint models accepted: 1-DOF revolute and prismatic, axis-aligned or not; the
# unbounded revolute ("continuous" in URDF, configured by cos/sin) is mapped to a plain revolute
# by :func:`fxsmc.plants.robot._canonical_model` before packing.
_REVOLUTE_NAMES = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC_NAMES = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_WHY_NOT = {
    "JointModelFreeFlyer": "a floating base (free flyer): only fixed-base arms are supported",
    "JointModelPlanar": "a planar joint (3 DOF)",
    "JointModelSpherical": "a spherical joint (3 DOF)",
    "JointModelSphericalZYX": "a spherical joint (3 DOF)",
    "JointModelTranslation": "a translation joint (3 DOF)",
}


def joint_kind(model, index: int) -> float:
    """REVOLUTE or PRISMATIC for joint ``index`` (1-based, as in Pinocchio) of ``model``;
    ParameterError naming the joint for anything else."""
    short = model.joints[index].shortname()
    if short in _REVOLUTE_NAMES:
        return REVOLUTE
    if short in _PRISMATIC_NAMES:
        return PRISMATIC
    why = _WHY_NOT.get(short, f"a joint of type {short}")
    raise ParameterError(f"joint {model.names[index]!r} is {why}; only revolute, continuous and prismatic joints are supported")


def joint_axes(model) -> np.ndarray:
    """Unit axis of every joint in its own frame, read from the motion subspace S at q = 0."""
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    axes = np.empty((model.njoints - 1, 3))
    for i in range(1, model.njoints):
        S = np.asarray(data.joints[i].S).reshape(6)
        axes[i - 1] = S[3:] if joint_kind(model, i) == REVOLUTE else S[:3]
    return axes


def pack_model(model, friction_viscous=None, friction_coulomb=None, friction_smoothing: float = 1e-2) -> np.ndarray:
    """``par`` of a Pinocchio model whose joints are all 1-DOF revolute or prismatic.

    Armature is read from ``model.armature``; friction (per joint, N m s/rad and N m) is not a
    part of Pinocchio's algorithms and is passed here.
    """
    n = model.njoints - 1
    if model.nv != n or model.nq != n:
        raise ParameterError(f"the model must have one coordinate per joint (nq = nv = {n}), got nq = {model.nq}, nv = {model.nv}")
    fv = np.zeros(n) if friction_viscous is None else np.broadcast_to(np.asarray(friction_viscous, float), (n,))
    fc = np.zeros(n) if friction_coulomb is None else np.broadcast_to(np.asarray(friction_coulomb, float), (n,))
    axes = joint_axes(model)
    par = np.zeros(packed_size(n))
    par[H_N] = n
    par[H_GRAVITY : H_GRAVITY + 3] = np.asarray(model.gravity.linear)
    par[H_EPS] = friction_smoothing
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        placement = model.jointPlacements[i + 1]
        inertia = model.inertias[i + 1]
        par[b + J_PARENT] = model.parents[i + 1] - 1
        par[b + J_TYPE] = joint_kind(model, i + 1)
        par[b + J_AXIS : b + J_AXIS + 3] = axes[i]
        par[b + J_ROT : b + J_ROT + 9] = np.asarray(placement.rotation).ravel()
        par[b + J_TRANS : b + J_TRANS + 3] = np.asarray(placement.translation)
        par[b + J_MASS] = inertia.mass
        par[b + J_COM : b + J_COM + 3] = np.asarray(inertia.lever)
        par[b + J_INERTIA : b + J_INERTIA + 9] = np.asarray(inertia.inertia).ravel()
        par[b + J_ARMATURE] = model.armature[model.joints[i + 1].idx_v]
        par[b + J_FV] = fv[i]
        par[b + J_FC] = fc[i]
    return par


__all__ = ["HEADER", "JOINT", "HEADER_SIZE", "JOINT_STRIDE", "REVOLUTE", "PRISMATIC", "pack_model", "packed_size", "block_view"]
