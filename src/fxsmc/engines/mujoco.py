"""MuJoCo as an independent plant: the same URDF, parsed and integrated by someone else's code.

:func:`mujoco_model` builds the MuJoCo model of a :class:`~fxsmc.plants.robot.RobotArm` from
its URDF: meshes stripped (no visual or collision geometry), locked joints made fixed at their
values, the payload a welded body with the point mass at ``payload_com`` on the last arm joint's
link, link masses and inertias times ``mass_scale``, the armature as ``dof_armature``, viscous
friction as ``dof_damping``, the smoothed Coulomb friction fc tanh(q̇/eps) (and any disturbance)
as a passive force, every constraint off (contacts, joint limits, MuJoCo's own friction loss),
gravity the RobotArm's. :func:`simulate_mujoco` lets MuJoCo integrate it (RK4 at step dt)
while fxsmc's compiled control instant (:mod:`fxsmc.simulation.blocks`: sensor, reference, law,
saturation, actuator delay and noise) runs each control period and its output is held in
between (zero-order hold).

The stage blocks are MuJoCo's: its plant, the disturbance and friction as a passive force, and
the torque loop of finite bandwidth as MuJoCo's own first-order actuator dynamics (one joint
actuator per joint, ``dyntype = filter`` with time constant 1/(2πf), unit gain), whose state
MuJoCo's RK4 integrates with q and q̇.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .._kinds import STATUS_OK
from .._validation import ParameterError, check_greater
from ..controllers import Controller
from ..metrics import metrics_from_samples
from ..plants.robot import RobotArm
from ..plants.robot_model import PRISMATIC, block_view
from ..plugins import IN, OUT
from ..signals import signal_eval
from ..simulation._loop import control_instant_entry
from ..simulation._system import HELD, new_workspace
from ..simulation.actuator import Actuator
from ..simulation.result import SimulationDiverged, SimulationResult
from ..simulation.sensors import Sensor
from ..simulation.simulate import _STATUS, prepare_run

HD = HELD.index
PAYLOAD_BODY = "fxsmc_payload"
# MuJoCo needs a body with mass to have some rotational inertia; a point mass gets this much
# (kg m^2), far below what the agreement tests resolve
_POINT_INERTIA = 1e-12


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError("the MuJoCo engine needs MuJoCo: pip install 'fxsmc[mujoco]'") from exc
    return mujoco


@dataclass(frozen=True, eq=False)
class MujocoPlant:
    """A compiled MuJoCo model and the map from the RobotArm's joint order to MuJoCo's."""

    model: object
    qpos: np.ndarray  # qpos address of RobotArm joint i
    dof: np.ndarray  # dof address of RobotArm joint i
    actuators: np.ndarray | None = None  # ctrl address of joint i's torque loop (None: none)

    def state(self, data) -> tuple[np.ndarray, np.ndarray]:
        return data.qpos[self.qpos].copy(), data.qvel[self.dof].copy()

    def set_state(self, data, q, dq) -> None:
        data.qpos[self.qpos] = q
        data.qvel[self.dof] = dq

    def terms(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's M(q) (``mj_fullM``) and bias C(q, q̇) q̇ + G(q) (``qfrc_bias``), in the
        RobotArm's joint order."""
        mujoco = _mujoco()
        data = mujoco.MjData(self.model)
        self.set_state(data, q, dq)
        mujoco.mj_forward(self.model, data)
        M = np.zeros((self.model.nv, self.model.nv))
        if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(self.model, M, data.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(self.model, data, M)
        return M[np.ix_(self.dof, self.dof)], data.qfrc_bias[self.dof].copy()


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix_rpy(R) -> tuple[float, float, float]:
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])  # gimbal lock: roll folded into yaw


def _axis_rotation(axis, angle) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _floats(text, default):
    return np.array([float(x) for x in text.split()]) if text else np.array(default, float)


def urdf_for_mujoco(plant: RobotArm) -> str:
    """The plant's URDF as MuJoCo should read it (see the module docstring)."""
    if plant.urdf is None:
        raise ParameterError("the MuJoCo engine builds its model from the URDF; this RobotArm has none (build it with from_urdf or example)")
    root = ET.parse(plant.urdf).getroot()
    for parent in root.iter():
        for child in list(parent):
            if child.tag in ("visual", "collision", "transmission", "gazebo"):
                parent.remove(child)
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name, value in plant.locked_joints:
        joint = joints[name]
        kind = joint.get("type")
        joint.set("type", "fixed")
        if value == 0.0:
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        axis_el = joint.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, (1, 0, 0))
        R = _rpy_matrix(_floats(origin.get("rpy"), (0, 0, 0)))
        xyz = _floats(origin.get("xyz"), (0, 0, 0))
        if kind == "prismatic":
            xyz = xyz + R @ (axis / np.linalg.norm(axis) * value)
        else:
            R = R @ _axis_rotation(axis, value)
        origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
        origin.set("rpy", " ".join(repr(x) for x in _matrix_rpy(R)))
    if plant.payload_mass > 0:
        last = joints[plant.joint_names[-1]].find("child").get("link")
        c = plant.payload_com
        i = _POINT_INERTIA
        ET.SubElement(root, "link", name=PAYLOAD_BODY).append(ET.fromstring(
            f'<inertial><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}"/><mass value="{plant.payload_mass!r}"/>'
            f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>'))
        ET.SubElement(root, "joint", name=PAYLOAD_BODY, type="fixed").extend(
            [ET.fromstring(f'<parent link="{last}"/>'), ET.fromstring(f'<child link="{PAYLOAD_BODY}"/>')])
    ET.SubElement(root, "mujoco").append(ET.fromstring('<compiler discardvisual="true" fusestatic="false" balanceinertia="false"/>'))
    return ET.tostring(root, encoding="unicode")


def mujoco_model(plant: RobotArm, dt: float = 1e-3, bandwidth_hz: float | None = None) -> MujocoPlant:
    """The MuJoCo model of the true plant ``plant``, integrator RK4 at timestep ``dt``; with
    ``bandwidth_hz``, a first-order torque actuator dτa/dt = 2πf (u − τa) on every joint."""
    mujoco = _mujoco()
    try:
        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(plant))
        if bandwidth_hz is not None:
            for name in plant.joint_names:
                act = spec.add_actuator()
                act.name, act.target, act.trntype = f"fxsmc_torque_{name}", name, mujoco.mjtTrn.mjTRN_JOINT
                act.dyntype = mujoco.mjtDyn.mjDYN_FILTER  # act_dot = (ctrl - act) / dynprm[0]
                act.dynprm[0] = 1.0 / (2.0 * math.pi * float(bandwidth_hz))
                act.gaintype, act.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_NONE
                act.gainprm[0] = 1.0  # force = act
        model = spec.compile()
    except ValueError as exc:
        raise ParameterError(f"MuJoCo cannot read the URDF of {plant.name!r}: {exc}") from None
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in plant.joint_names]
    if min(ids) < 0 or model.njnt != plant.n:
        raise ParameterError(f"MuJoCo's joints {[model.joint(j).name for j in range(model.njnt)]} do not match the RobotArm's {plant.joint_names}")
    qpos = np.array([model.jnt_qposadr[j] for j in ids])
    dof = np.array([model.jnt_dofadr[j] for j in ids])
    par = plant.params()
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_BODY)
    for b in range(1, model.nbody):
        if b != payload:
            model.body_mass[b] *= plant.mass_scale
            model.body_inertia[b] *= plant.mass_scale
    for i in range(plant.n):
        model.dof_armature[dof[i]] = block_view(par, "armature", i)[0]
        model.dof_damping[dof[i]] = block_view(par, "friction_viscous", i)[0]
        model.dof_frictionloss[dof[i]] = 0.0
        if block_view(par, "type", i)[0] == PRISMATIC and model.jnt_type[ids[i]] != mujoco.mjtJoint.mjJNT_SLIDE:
            raise ParameterError(f"joint {plant.joint_names[i]!r} is prismatic in Pinocchio but not in MuJoCo")
    model.opt.gravity[:] = block_view(par, "gravity")
    model.opt.timestep = dt
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    actuators = None
    if bandwidth_hz is not None:
        actuators = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"fxsmc_torque_{name}")
                              for name in plant.joint_names])
    return MujocoPlant(model, qpos, dof, actuators)


def simulate_mujoco(plant: RobotArm, controller, reference, disturbance=None, *, q0, dq0=None, t_final: float, dt: float,
                    control_period: float | None = None, torque_limit=None, settling_threshold: float = 1e-4,
                    keep_every: int = 1, raise_on_divergence: bool = True, integrator: str = "rk4",
                    actuator: Actuator | None = None, sensor: Sensor | None = None, seed: int = 0) -> SimulationResult:
    """Closed loop with MuJoCo integrating the true ``plant`` (RK4, step ``dt``).

    At t = k·``control_period`` the compiled control instant of :mod:`fxsmc.simulation.blocks`
    runs on MuJoCo's state, the same kernel as :func:`~fxsmc.simulate`'s loop with the run packed
    by the same driver (:func:`~fxsmc.simulation.simulate.prepare_run`): the ``sensor`` (encoder,
    velocity by differencing or filter, noise), the reference, the law (any
    :class:`~fxsmc.controllers.Controller`, a plugin law included), the saturation to
    ``torque_limit`` and the ``actuator``'s delay line and torque noise; the actuator input is
    held as ``qfrc_applied`` (or as the torque loop's ``ctrl``) until the next instant. The
    disturbance τ_d(t) is evaluated at each RK4 stage, as in fxsmc's compiled loop. Samples are
    taken at every step, the error against the reference of the last control instant (as the
    compiled loop); metrics use all of them, the result keeps every ``keep_every``-th. A diverging
    run raises :class:`~fxsmc.simulation.result.SimulationDiverged` carrying the partial result,
    or with ``raise_on_divergence=False`` returns it with ``status="diverged"``. ``integrator``
    may only be "rk4", MuJoCo's integrator here. The noise draws from the stream of
    ``sensor.seed`` (or ``seed`` without a sensor): the compiled loop's run 0 of that seed.
    """
    mujoco = _mujoco()
    if integrator != "rk4":
        raise ParameterError(f"integrator must be 'rk4' with the MuJoCo engine (MuJoCo integrates with "
                             f"RK4 at dt), got {integrator!r}")
    if not isinstance(controller, Controller):
        raise ParameterError(f"the MuJoCo engine runs fxsmc's compiled control instant: controller must be an fxsmc "
                             f"Controller (a registered law or a plugin law, fxsmc.plugins), got {type(controller).__name__}")
    n = plant.n
    q0 = np.asarray(q0, dtype=float)
    dq0 = np.zeros(n) if dq0 is None else np.asarray(dq0, dtype=float)
    for name, v in (("q0", q0), ("dq0", dq0)):
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise ParameterError(f"{name} must have {n} finite entries, one per joint, got {np.shape(v)}")
    for what, obj in (("reference", reference), ("disturbance", disturbance)):
        if obj is not None and obj.n != n:
            raise ParameterError(f"{what} has {obj.n} channels but the plant has {n} joints")
    check_greater("dt", dt, 0.0, "simulation step")
    check_greater("t_final", t_final, 0.0, "simulation horizon")
    period = dt if control_period is None else float(control_period)
    every = int(round(period / dt))
    if every < 1 or abs(every * dt - period) > 1e-9 * max(period, dt):
        raise ParameterError(f"control_period must be a positive multiple of dt = {dt:g} s, got {period:g} s")
    if sensor is None:
        sensor = Sensor(seed=seed)
    elif seed not in (0, sensor.seed):
        raise ParameterError(f"seed = {seed} and sensor.seed = {sensor.seed}: the run has one noise stream; give one")
    # the closed loop packed as the compiled loop packs it (every argument checked there too)
    run = prepare_run(plant, controller, reference, disturbance, q0=q0, dq0=dq0, t_final=t_final, dt=dt,
                      integrator="rk4", control_period=period, torque_limit=torque_limit, sensor=sensor,
                      settling_threshold=settling_threshold, keep_every=keep_every, actuator=actuator)
    system, cfg, actuator = run.system, run.cfg, run.actuator
    ws = new_workspace(n, controller.model.workspace_size(), plant.workspace_size(), cfg.delay)
    tau_max = system.tau_max
    control_instant = control_instant_entry(system, cfg, np.zeros(n), ws)  # dispatched once, not per call

    mj = mujoco_model(plant, dt, actuator.bandwidth_hz)
    data = mujoco.MjData(mj.model)
    mj.set_state(data, q0, dq0)
    par = plant.params()
    fc = np.array([block_view(par, "friction_coulomb", i)[0] for i in range(n)])
    eps = block_view(par, "friction_smoothing")[0]
    dist_par, td_buf = (disturbance.pack(), np.empty((3, n))) if disturbance is not None else (None, None)

    def passive(model, d):  # Coulomb friction and τ_d at the stage's time and velocity
        f = -fc * np.tanh(d.qvel[mj.dof] / eps)
        if disturbance is not None:
            signal_eval(disturbance.kind, dist_par, d.time, td_buf[0], td_buf[1], td_buf[2])
            f += td_buf[0]
        d.qfrc_passive[mj.dof] += f

    steps = int(math.floor(t_final / dt + 1e-9))
    t = np.arange(steps + 1) * dt
    rec = {k: np.empty((steps + 1, n)) for k in ("q", "dq", "q_d", "dq_d", "s", "tau", "p0", "p1", "p2")}
    x_law, y_law, held = ws.x_law, ws.y_law, ws.held
    saturated = np.zeros(n)
    instant = 0
    use_callback = bool(np.any(fc != 0.0)) or disturbance is not None
    if use_callback:
        mujoco.set_mjcb_passive(passive)
    status, message = "ok", ""
    bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
    try:
        for k in range(steps + 1):
            q, dq = mj.state(data)
            if k % every == 0:
                code = control_instant(system, cfg, k, instant, t[k], q, dq, ws)
                if code != STATUS_OK:
                    status, why = _STATUS[int(code)]
                    message = f"simulation {status} at t = {t[k]:.6g} s: {why} (last good sample kept)"
                    steps = k - 1
                    break
                saturated += np.abs(y_law[OUT.tau]) >= tau_max
                instant += 1
            for key, v in (("q", q), ("dq", dq), ("q_d", x_law[IN.q_d]), ("dq_d", x_law[IN.dq_d]), ("s", y_law[OUT.s]),
                           ("tau", held[HD.tau]), ("p0", y_law[OUT.part0]), ("p1", y_law[OUT.part1]),
                           ("p2", y_law[OUT.part2])):
                rec[key][k] = v
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))) or data.warning[bad_qacc].number > 0:
                # MuJoCo resets the state itself when q̈ blows up: count that as divergence too
                status = "diverged"
                message = (f"simulation diverged at t = {t[k]:.6g} s: the state became non-finite or MuJoCo reported "
                           "a bad acceleration (last good sample kept)")
                steps = k - 1
                break
            if k == steps:
                break
            if mj.actuators is None:
                data.qfrc_applied[mj.dof] = held[HD.tau_in]
            else:
                data.ctrl[mj.actuators] = held[HD.tau_in]
            data.time = t[k]
            mujoco.mj_step(mj.model, data)
    finally:
        if use_callback:
            mujoco.set_mjcb_passive(None)
    last = steps + 1
    metrics = metrics_from_samples(t[:last], rec["q"][:last] - rec["q_d"][:last], rec["tau"][:last], settling_threshold)
    metrics = dataclasses.replace(metrics, saturated_fraction=(saturated / (steps // every + 1)).tolist())
    keep = slice(0, last, keep_every)
    info = dict(engine="mujoco", integrator="rk4", dt=dt, control_period=period, t_final=t_final, n=n, keep_every=keep_every)
    if not actuator.is_ideal:
        info.update(actuator_delay=actuator.delay, actuator_bandwidth_hz=actuator.bandwidth_hz,
                    actuator_torque_noise=actuator.torque_noise)
    result = SimulationResult(
        t=t[keep], q=rec["q"][keep], dq=rec["dq"][keep], q_d=rec["q_d"][keep], dq_d=rec["dq_d"][keep], s=rec["s"][keep],
        tau=rec["tau"][keep], tau_parts=np.stack([rec["p0"][keep], rec["p1"][keep], rec["p2"][keep]]), metrics=metrics,
        status=status, message=message, info=info,
    )
    if status != "ok" and raise_on_divergence:
        raise SimulationDiverged(message, result)
    return result


__all__ = ["MujocoPlant", "mujoco_model", "simulate_mujoco", "urdf_for_mujoco"]
