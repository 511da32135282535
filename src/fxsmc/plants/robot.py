"""Any fixed-base serial (or tree) arm from a URDF, through Pinocchio, as a compiled plant.

The nominal model (the controller's, eq. 11) is the URDF with its joints locked as asked and the
armature, which is known. The true plant adds what the robot really is and the controller does not
know: a payload (a point mass on the last arm joint's body), a mass scale on every link, and joint
friction. In the compiled loop the dynamics run in straight-line kernels generated for the robot
(:mod:`fxsmc.plants.straight_kernels`), or in the generic ones of :mod:`fxsmc.plants.rigid_body`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._validation import ParameterError, check_finite, check_greater, check_nonnegative
from .base import Plant
from .rigid_body import robot_forward, robot_inverse, robot_terms, robot_workspace_size
from .robot_model import joint_kind, pack_model
from .urdf_check import check_urdf

from .._kinds import PLANT_ROBOT as ROBOT

#: robots shipped offline by example-robot-data: loader class and the joints locked at 0
EXAMPLES: dict[str, tuple[str, tuple[str, ...]]] = {
    "panda": ("PandaLoader", ("panda_finger_joint1", "panda_finger_joint2")),
    "ur3": ("UR3Loader", ()),
    "ur5": ("UR5Loader", ()),
    "ur10": ("UR10Loader", ()),
    "kinova": ("KinovaLoader", ()),  # continuous joints, mapped to revolute
    "xarm7": ("xArm7Loader", ()),
    "z1": ("Z1Loader", ("jointGripper",)),
    "double_pendulum": ("DoublePendulumLoader", ()),
}

_UNBOUNDED = {"JointModelRUBX": "RX", "JointModelRUBY": "RY", "JointModelRUBZ": "RZ",
              "JointModelRevoluteUnboundedUnaligned": "RevoluteUnaligned"}
_BIG = 1e300  # Pinocchio writes "no limit" as the largest double
#: how the compiled loop evaluates a robot (RobotArm.dynamics)
DYNAMICS = ("straight", "generic")


def _pinocchio():
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError("RobotArm needs Pinocchio: pip install 'fxsmc[robots]'") from exc
    return pinocchio


def example_urdf(name: str) -> tuple[str, tuple[str, ...]]:
    """Path of the URDF of an example-robot-data robot and the joints it locks."""
    if name not in EXAMPLES:
        raise ParameterError(f"robot must be one of {', '.join(repr(k) for k in EXAMPLES)}, got {name!r}")
    try:
        import example_robot_data
        from example_robot_data import robots_loader
    except ImportError as exc:
        raise ImportError("RobotArm.example needs example-robot-data: pip install 'fxsmc[robots]'") from exc
    loader = getattr(robots_loader, EXAMPLES[name][0])
    rel = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.join(example_robot_data.getModelPath(rel), rel), EXAMPLES[name][1]


def load_urdf(path) -> Any:
    """The Pinocchio model of a URDF file, without meshes."""
    pin = _pinocchio()
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ParameterError(f"urdf: no such file {path!r}")
    try:
        return pin.buildModelFromUrdf(path)
    except Exception as exc:  # Pinocchio raises ValueError or RuntimeError with the parser's text
        raise ParameterError(f"urdf: {path!r} does not parse as a URDF ({exc})") from None


def lock_joints(model, locked) -> tuple[Any, tuple[tuple[str, float], ...]]:
    """``model`` with the named joints fixed (``locked``: names, locked at 0, or name -> value),
    by ``pinocchio.buildReducedModel``; returns the model and the (name, value) pairs."""
    pin = _pinocchio()
    pairs = tuple((str(k), float(v)) for k, v in locked.items()) if isinstance(locked, Mapping) else tuple((str(k), 0.0) for k in locked)
    if not pairs:
        return model, ()
    names = list(model.names)[1:]
    q_ref = pin.neutral(model)
    ids = []
    for name, value in pairs:
        if name not in names:
            raise ParameterError(f"locked_joints: no joint {name!r} in the model; its joints are {', '.join(names)}")
        jid = model.getJointId(name)
        joint = model.joints[jid]
        check_finite(f"locked_joints[{name!r}]", value, "joint value")
        if joint.nq == 2 and joint.nv == 1:  # continuous joint, configured by (cos, sin)
            q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        elif joint.nq == 1:
            q_ref[joint.idx_q] = value
        else:
            raise ParameterError(f"locked_joints: joint {name!r} has {joint.nq} coordinates; only 1-DOF joints can be locked at a value")
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref), pairs


def canonical_model(model) -> Any:
    """``model`` with every continuous (unbounded revolute) joint replaced by a revolute joint
    about the same axis, so that q_i is the angle (one coordinate per joint) and the position
    limits are ±inf. Any joint other than revolute, continuous or prismatic is refused."""
    pin = _pinocchio()
    shorts = [model.joints[i].shortname() for i in range(1, model.njoints)]
    for i, short in enumerate(shorts, start=1):
        if short not in _UNBOUNDED:
            joint_kind(model, i)  # raises, naming the joint, for a floating base, spherical, ...
    if not any(s in _UNBOUNDED for s in shorts):
        return model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    lower, upper, effort, velocity = [], [], [], []
    for i, short in enumerate(shorts, start=1):
        old = model.joints[i]
        if short in _UNBOUNDED:
            axis = np.asarray(data.joints[i].S).reshape(6)[3:]
            jm = pin.JointModelRevoluteUnaligned(*axis) if _UNBOUNDED[short] == "RevoluteUnaligned" else getattr(pin, "JointModel" + _UNBOUNDED[short])()
            lower.append(-np.inf)
            upper.append(np.inf)
        else:
            jm = old
            lower.append(model.lowerPositionLimit[old.idx_q])
            upper.append(model.upperPositionLimit[old.idx_q])
        effort.append(model.effortLimit[old.idx_v])
        velocity.append(model.velocityLimit[old.idx_v])
        jid = new.addJoint(model.parents[i], jm, model.jointPlacements[i], model.names[i])
        new.appendBodyToJoint(jid, model.inertias[i], pin.SE3.Identity())
    new.lowerPositionLimit = np.array(lower)
    new.upperPositionLimit = np.array(upper)
    new.effortLimit = np.array(effort)
    new.velocityLimit = np.array(velocity)
    return new


def _per_joint(name: str, value, n: int, unit: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.size not in (1, n):
        raise ParameterError(f"{name} must be a scalar or a list of {n} values, one per joint ({unit}), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ParameterError(f"{name} must be finite and >= 0 ({unit}), got {arr.tolist()}")
    return np.broadcast_to(arr, (n,)).copy()


def _limit(x: float) -> float:
    return math.inf if x > _BIG else -math.inf if x < -_BIG else float(x)


@dataclass(frozen=True, eq=False)
class RobotArm(Plant):
    """A fixed-base arm: M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇) = τ + τ_d (eq. 9).

    ``model`` is the nominal Pinocchio model (URDF, locked joints, continuous joints as revolute,
    armature in ``model.armature``). The true-plant uncertainty:

    * ``payload_mass`` (kg) at ``payload_com`` (m, in the frame of the last arm joint): a point
      mass added to that joint's body;
    * ``mass_scale``: every link's mass and rotational inertia times the factor (the armature is
      not scaled: it is the rotors');
    * ``friction_viscous`` fv (N m s/rad) and ``friction_coulomb`` fc (N m), per joint or scalar:
      τ_f,i = fv q̇_i + fc tanh(q̇_i / ``friction_smoothing``), a smooth Coulomb term that reaches
      76 % of fc at |q̇| = eps (rad/s) and 99.9 % at 4 eps.

    ``dynamics`` is how the compiled loop evaluates the model: ``"straight"`` (the default) runs
    this robot's own straight-line CRBA and RNEA (:mod:`fxsmc.plants.straight_kernels`, generated
    and compiled once per robot, cached on disk), ``"generic"`` the generic kernel of
    :mod:`fxsmc.plants.rigid_body` (which also serves a model too large to unroll); either comes
    through the plant function pointer of :mod:`fxsmc.plugins`, q̈ by a Cholesky solve of M.
    The NumPy methods below (``forward_dynamics`` by ABA, ...) run the generic kernels.

    Build it with :meth:`from_urdf` or :meth:`example`; :meth:`nominal` drops the uncertainty.
    """

    model: Any
    name: str = "robot"
    urdf: str | None = None
    locked_joints: tuple = ()
    payload_mass: float = 0.0
    payload_com: tuple = (0.0, 0.0, 0.0)
    mass_scale: float = 1.0
    friction_viscous: Any = 0.0
    friction_coulomb: Any = 0.0
    friction_smoothing: float = 1e-2
    dynamics: str = "straight"

    kind: ClassVar[int] = ROBOT

    def __post_init__(self):
        pin = _pinocchio()
        model = self.model
        n = model.njoints - 1
        check_nonnegative("payload_mass", self.payload_mass, "kg")
        if n == 0:
            what = "a payload needs a joint to carry it" if self.payload_mass > 0 else "nothing to simulate"
            raise ParameterError(f"the model {self.name!r} has no movable joints ({what})")
        for i in range(1, model.njoints):
            joint_kind(model, i)
        com = np.asarray(self.payload_com, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ParameterError(f"payload_com must be 3 finite numbers (m, in the frame of the last arm joint), got {self.payload_com!r}")
        check_greater("mass_scale", self.mass_scale, 0.0, "link masses and inertias times the factor")
        check_greater("friction_smoothing", self.friction_smoothing, 0.0, "eps of fc tanh(q̇/eps)")
        if self.dynamics not in DYNAMICS:
            raise ParameterError(f"dynamics must be one of {', '.join(repr(d) for d in DYNAMICS)}, got {self.dynamics!r}")
        arm = np.asarray(model.armature, dtype=float)
        if np.any(arm < 0) or not np.all(np.isfinite(arm)):
            raise ParameterError(f"armature must be finite and >= 0 (kg m^2), got {arm.tolist()}")
        for i in range(1, model.njoints):
            if not model.inertias[i].mass >= 0:
                raise ParameterError(f"the body of joint {model.names[i]!r} has a negative mass {model.inertias[i].mass:g} kg")
        fv = _per_joint("friction_viscous", self.friction_viscous, n, "N m s/rad")
        fc = _per_joint("friction_coulomb", self.friction_coulomb, n, "N m")
        object.__setattr__(self, "payload_com", tuple(com.tolist()))
        true = pin.Model(model)
        for i in range(1, true.njoints):
            body = true.inertias[i]
            true.inertias[i] = pin.Inertia(body.mass * self.mass_scale, body.lever, body.inertia * self.mass_scale)
        if self.payload_mass > 0:
            true.inertias[n] = true.inertias[n] + pin.Inertia(self.payload_mass, com, np.zeros((3, 3)))
        object.__setattr__(self, "_true_model", true)
        object.__setattr__(self, "_par", pack_model(true, fv, fc, self.friction_smoothing))

    # --- constructors -------------------------------------------------------------------
    @classmethod
    def from_urdf(cls, path, locked_joints=(), armature=0.0, payload_mass: float = 0.0, payload_com=(0.0, 0.0, 0.0),
                  mass_scale: float = 1.0, friction_viscous=0.0, friction_coulomb=0.0,
                  friction_smoothing: float = 1e-2, name: str | None = None, dynamics: str = "straight") -> "RobotArm":
        """An arm from a URDF file; ``locked_joints`` are names (fixed at 0) or name -> value."""
        check_urdf(path, locked_joints, armature)  # what Pinocchio accepts silently, named (fxsmc.plants.urdf_check)
        model = load_urdf(path)
        model, pairs = lock_joints(model, locked_joints)
        model = canonical_model(model)
        n = model.nv
        if n > 0:
            model.armature = _per_joint("armature", armature, n, "kg m^2")
        return cls(model=model, name=name or os.path.splitext(os.path.basename(os.fspath(path)))[0], urdf=os.path.abspath(path),
                   locked_joints=pairs, payload_mass=payload_mass, payload_com=payload_com,
                   mass_scale=mass_scale, friction_viscous=friction_viscous, friction_coulomb=friction_coulomb,
                   friction_smoothing=friction_smoothing, dynamics=dynamics)

    @classmethod
    def example(cls, name: str, **options) -> "RobotArm":
        """A robot of example-robot-data (offline): one of :data:`EXAMPLES`. The Panda's two
        finger joints are locked at 0 (7 arm joints). ``options`` are those of :meth:`from_urdf`."""
        path, locked = example_urdf(name)
        options.setdefault("locked_joints", locked)
        return cls.from_urdf(path, name=name, **options)

    def nominal(self) -> "RobotArm":
        """The controller's model: the URDF with the armature, without payload, mass scale or friction."""
        return dataclasses.replace(self, payload_mass=0.0, payload_com=(0.0, 0.0, 0.0), mass_scale=1.0,
                                   friction_viscous=0.0, friction_coulomb=0.0)

    # --- the model ------------------------------------------------------------------------
    @property
    def n(self) -> int:  # type: ignore[override]
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        return list(self.model.names)[1:]

    @property
    def armature(self) -> np.ndarray:
        return np.asarray(self.model.armature, dtype=float).copy()

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) from the URDF (rad or m); ±inf for a continuous joint."""
        lo = np.array([_limit(x) for x in self.model.lowerPositionLimit])
        hi = np.array([_limit(x) for x in self.model.upperPositionLimit])
        return lo, hi

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([_limit(x) for x in self.model.velocityLimit])

    @property
    def effort_limits(self) -> np.ndarray:
        return np.array([_limit(x) for x in self.model.effortLimit])

    def pinocchio_model(self):
        """The true plant as a Pinocchio model (payload and mass scale applied; friction is not
        part of Pinocchio's algorithms and is left out)."""
        return self._true_model

    def params(self) -> np.ndarray:
        return self._par

    def straight_kernels(self):
        """This robot's straight-line kernels (:class:`~fxsmc.plants.straight_kernels.StraightKernels`),
        or None where they do not apply (``dynamics = "generic"``, a model too large to unroll,
        ``FXSMC_STRAIGHT=off``). Generated and compiled on first use, then cached on disk."""
        if self.dynamics != "straight":
            return None
        from .straight_kernels import straight_kernels

        return straight_kernels(self._par)

    def _terms_kernel(self):
        kernels = self.straight_kernels()
        return robot_terms if kernels is None else kernels.terms

    def terms_function(self):
        """``f(q, dq, M, cq, g, work)`` filling M, C q̇ + τ_f and G: the straight-line terms where
        they apply, else the generic kernel (the real-time controller and ``fxsmc bounds`` call it
        per state)."""
        par, fn = self._par, self._terms_kernel()
        return lambda q, dq, M, cq, g, work: fn(par, q, dq, M, cq, g, work)

    def compiled(self):
        """The plant as the compiled loop takes it: its terms function (the straight-line one, else
        the generic kernel) through the plant function pointer, as a user's plant
        (:mod:`fxsmc.plugins`), q̈ by a Cholesky solve. The loop is compiled once for every robot
        and holds no robot kernel of its own: measured with an empty cache, compiling the generic
        ABA and terms into the loop took 23 s of its 38 s for every scenario, two-link ones included."""
        from .._kinds import PLANT_USER
        from ..plugins import as_plant_terms
        from ._dispatch import PlantData

        kernels = self.straight_kernels()
        return PlantData(PLANT_USER, self._par, *(as_plant_terms(robot_terms) if kernels is None else kernels.functions))

    # --- dynamics (the compiled kernels) --------------------------------------------------------
    def workspace_size(self) -> int:
        return robot_workspace_size(self.n)

    def _work(self) -> np.ndarray:
        return np.empty(robot_workspace_size(self.n))

    def _vec(self, x) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ParameterError(f"expected {self.n} values, one per joint of {self.name!r}, got shape {x.shape}")
        return x

    def terms(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), C(q, q̇) q̇ + τ_f(q̇) (friction in the bias) and G(q)."""
        n = self.n
        M, cq, g = np.empty((n, n)), np.empty(n), np.empty(n)
        robot_terms(self._par, self._vec(q), self._vec(dq), M, cq, g, self._work())
        return M, cq, g

    def forward_dynamics(self, q, dq, tau, tau_d=None) -> np.ndarray:
        """q̈ by the articulated-body algorithm, eq. (9)."""
        f = self._vec(tau).copy()
        if tau_d is not None:
            f += self._vec(tau_d)
        ddq = np.empty(self.n)
        if not robot_forward(self._par, self._vec(q), self._vec(dq), f, ddq, self._work()):
            raise ParameterError(f"the joint-space inertia of {self.name!r} is not positive definite at q = {list(q)}")
        return ddq

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """τ by the recursive Newton-Euler algorithm, friction included."""
        tau = np.empty(self.n)
        robot_inverse(self._par, self._vec(q), self._vec(dq), self._vec(ddq), tau, self._work())
        return tau

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, q̇) of Pinocchio's ``computeCoriolisMatrix`` (the factorisation with Ṁ - 2C skew
        symmetric), for the true plant; friction is not in it."""
        pin = _pinocchio()
        return np.array(pin.computeCoriolisMatrix(self._true_model, self._true_model.createData(), self._vec(q), self._vec(dq)))

    def inverse_mass_eigenvalue_range(self, samples: int = 64) -> tuple[float, float]:
        """Extreme eigenvalues of M(q)^-1 over ``samples`` random configurations within the
        position limits (a continuous joint is sampled over [-π, π]); the m1, m2 of eq. (36)."""
        rng = np.random.default_rng(0)
        lo, hi = self.position_limits
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        ev_lo, ev_hi = np.inf, -np.inf
        for _ in range(samples):
            ev = 1.0 / np.linalg.eigvalsh(self.mass_matrix(rng.uniform(lo, hi)))
            ev_lo, ev_hi = min(ev_lo, ev.min()), max(ev_hi, ev.max())
        return float(ev_lo), float(ev_hi)


__all__ = ["RobotArm", "ROBOT", "DYNAMICS", "EXAMPLES", "load_urdf", "lock_joints", "canonical_model", "example_urdf"]
