"""A URDF read as XML before Pinocchio sees it, so that what Pinocchio (urdfdom) accepts
silently or reports without a name is refused here, naming the file and the link or joint.

urdfdom drops an ``<inertial>`` whose numbers do not parse (the link gets mass or inertia 0 and
a note on stderr), simulates ``<mimic>`` joints as independent joints, accepts limits with
lower > upper and a zero axis; a moving joint whose rigid body has no inertia about its axis
leaves M(q) singular, which the simulator can only report as "M(q) lost positive
definiteness" at t = 0. Each of these is an error here (:class:`~fxsmc.ParameterError`).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping

import numpy as np

from .._validation import ParameterError

MOVING = ("revolute", "continuous", "prismatic")
#: a rigid body's inertia about a joint axis below this (kg m^2, or kg for a prismatic joint)
#: leaves M(q) singular to double precision: the smallest link inertias of real arms are ~1e-6
ZERO_INERTIA = 1e-12
#: a principal moment below -PSD_TOLERANCE x the largest (or 1) is negative, not rounding
PSD_TOLERANCE = 1e-12


def check_urdf(path, locked_joints: Iterable[str] | Mapping[str, float] = (), armature=0.0) -> None:
    """Refuse what Pinocchio would accept silently: inertials, origins, axes and limits that
    do not parse, negative masses, ``<mimic>`` joints that are not locked, lower > upper, a zero
    axis, and (without armature, which keeps M(q) regular) a moving joint whose rigid body has
    zero inertia about its axis. ``locked_joints``: names of the joints fixed by fxsmc."""
    where = f"urdf {os.fspath(path)!r}"
    if not os.path.isfile(path):
        return  # load_urdf names the missing file
    try:
        root = ET.parse(os.fspath(path)).getroot()
    except ET.ParseError as exc:
        raise ParameterError(f"urdf: {os.fspath(path)!r} does not parse as a URDF (not well-formed XML: {exc})") from None
    except OSError as exc:
        raise ParameterError(f"{where} cannot be read: {exc.strerror or exc}") from None
    if root.tag != "robot":
        raise ParameterError(f"urdf: {os.fspath(path)!r} does not parse as a URDF (the root element must be <robot>, "
                             f"got <{root.tag}>)")
    locked = set(locked_joints)
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ParameterError(f"{where}: a <link> has no name")
        links[name] = _inertial(link, f"{where}: link {name!r}")
    elements = root.findall("joint")
    if not locked <= {j.get("name") for j in elements}:
        locked = None  # an unknown locked joint: lock_joints names it (with the model's joints)
    joints = [_joint(joint, where, links, locked) for joint in elements]
    if locked is None or not _no_armature(armature):
        return
    children = {}
    for j in joints:
        children.setdefault(j["parent"], []).append(j)
    for j in joints:
        if j["type"] in MOVING and j["name"] not in locked:
            _check_moves_inertia(j, children, links, locked, where)


def _no_armature(armature) -> bool:
    try:
        return not np.any(np.asarray(armature, dtype=float) != 0.0)
    except (TypeError, ValueError):
        return True  # a bad armature is refused by RobotArm with its own message


def _numbers(element, attr: str, count: int, what: str, default: str) -> np.ndarray:
    text = element.get(attr, default) if element is not None else default
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ParameterError(f"{what} {attr}={text!r}: must be {count} finite number{'s' if count > 1 else ''}")
    return np.array(values)


def _origin(element, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of an ``<origin xyz rpy>`` (identity when absent)."""
    origin = element.find("origin")
    p = _numbers(origin, "xyz", 3, f"{what} <origin>", "0 0 0")
    r, pi, y = _numbers(origin, "rpy", 3, f"{what} <origin>", "0 0 0")
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(pi), math.sin(pi), math.cos(y), math.sin(y)
    R = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                  [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                  [-sp, cp * sr, cp * cr]])  # URDF's fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r)
    return R, p


def _inertial(link, what: str) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com in the link frame, inertia about the com in the link frame)."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise ParameterError(f"{what} <inertial> has no <mass value=...>")
    (mass,) = _numbers(mass_el, "value", 1, f"{what} <inertial><mass>", "")
    if mass < 0:
        raise ParameterError(f"{what} <inertial><mass> value={mass_el.get('value')!r}: must be >= 0 kg")
    R, com = _origin(inertial, f"{what} <inertial>")
    inertia = inertial.find("inertia")
    values = {}
    for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
        (values[key],) = _numbers(inertia, key, 1, f"{what} <inertial><inertia>", "0")
    I = np.array([[values["ixx"], values["ixy"], values["ixz"]],
                  [values["ixy"], values["iyy"], values["iyz"]],
                  [values["ixz"], values["iyz"], values["izz"]]])
    moments = np.linalg.eigvalsh(I)
    if moments[0] < -PSD_TOLERANCE * max(1.0, float(np.abs(moments).max())):
        raise ParameterError(f"{what} <inertial><inertia>: the inertia tensor must be positive semi-definite, its "
                             f"principal moments are {', '.join(f'{m:.3g}' for m in moments)} kg m^2")
    return mass, com, R @ I @ R.T


def _joint(joint, where: str, links: dict, locked: set | None) -> dict:
    name = joint.get("name")
    if not name:
        raise ParameterError(f"{where}: a <joint> has no name")
    what = f"{where}: joint {name!r}"
    kind = joint.get("type")
    parent, child = joint.find("parent"), joint.find("child")
    ends = [None if e is None else e.get("link") for e in (parent, child)]
    for end, link in zip(("parent", "child"), ends):
        if link not in links:
            raise ParameterError(f"{what} <{end} link={link!r}>: no such <link> in the file")
    R, p = _origin(joint, what)
    axis = _numbers(joint.find("axis"), "xyz", 3, f"{what} <axis>", "1 0 0")
    if kind in MOVING:
        norm = float(np.linalg.norm(axis))
        if norm == 0.0:
            raise ParameterError(f"{what} <axis xyz={joint.find('axis').get('xyz')!r}>: a {kind} joint needs a "
                                 "nonzero axis")
        axis = axis / norm
        if joint.find("mimic") is not None and locked is not None and name not in locked:
            leader = joint.find("mimic").get("joint")
            raise ParameterError(f"{what} has <mimic joint={leader!r}>: fxsmc would simulate it as an independent "
                                 f"joint; lock it ([plant.locked_joints] {name} = value) or remove the <mimic>")
        limit = joint.find("limit")
        if limit is not None:
            bounds = {}
            for key in ("lower", "upper", "effort", "velocity"):
                if limit.get(key) is not None:
                    (bounds[key],) = _numbers(limit, key, 1, f"{what} <limit>", "")
            if "lower" in bounds and "upper" in bounds and kind != "continuous" and bounds["lower"] > bounds["upper"]:
                raise ParameterError(f"{what} <limit lower={limit.get('lower')!r} upper={limit.get('upper')!r}>: "
                                     "needs lower <= upper")
            for key in ("effort", "velocity"):
                if bounds.get(key, 0.0) < 0:
                    raise ParameterError(f"{what} <limit {key}={limit.get(key)!r}>: must be >= 0")
    return dict(name=name, type=kind, parent=ends[0], child=ends[1], R=R, p=p, axis=axis)


def _check_moves_inertia(joint: dict, children: dict, links: dict, locked: set, where: str) -> None:
    """The rigid body that ``joint`` moves (its child link and every link fixed to it, through
    fixed or locked joints) must have inertia about the joint's axis, or mass for a prismatic
    joint, unless a moving joint further out carries mass (its body then still loads this one,
    except in rare aligned cases that the simulator reports)."""
    body = []  # (link name, R, p) in the joint's child frame
    stack = [(joint["child"], np.eye(3), np.zeros(3))]
    beyond = 0.0  # mass carried by moving joints further out
    while stack:
        name, R, p = stack.pop()
        body.append((name, R, p))
        for j in children.get(name, []):
            if j["type"] in MOVING and j["name"] not in locked:
                beyond += _subtree_mass(j["child"], children, links)
            else:
                stack.append((j["child"], R @ j["R"], R @ j["p"] + p))
    if beyond > 0.0:
        return
    a = joint["axis"]
    total = 0.0
    for name, R, p in body:
        m, com, I = links[name]
        c = R @ com + p
        if joint["type"] == "prismatic":
            total += m
        else:
            total += float(a @ (R @ I @ R.T) @ a) + m * float(np.dot(np.cross(c, a), np.cross(c, a)))
    if not total > ZERO_INERTIA:
        names = ", ".join(repr(n) for n, _, _ in body)
        what = "mass" if joint["type"] == "prismatic" else "inertia about its axis"
        raise ParameterError(f"{where}: joint {joint['name']!r} moves link(s) {names} with zero {what} "
                             f"({total:.3g}): M(q) would be singular (eq. 11 needs M(q) positive definite); give "
                             "the link an <inertial>, lock the joint, or set an armature")


def _subtree_mass(link: str, children: dict, links: dict) -> float:
    total, stack = 0.0, [link]
    while stack:
        name = stack.pop()
        total += links[name][0]
        stack.extend(j["child"] for j in children.get(name, []))
    return total
