"""Writing the identified inertials into a copy of the robot's URDF.

Pinocchio merges into the body of joint j every link rigidly attached to it (fixed joints, and
joints locked for the identification); the identified body is that merged one, expressed in the
joint's frame, which is the frame of the joint's child link. So the writer puts the whole
identified body into the ``<inertial>`` of the child link (origin at its centre of mass, axes
of the link) and removes the ``<inertial>`` of the links merged into it; every other element of
the URDF is kept as written.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._validation import ParameterError
from .solve import body_properties


def merged_links(urdf: str | Path, locked_joints) -> dict[int, tuple[str, list[str]]]:
    """For each moving joint j (1-based, Pinocchio's order after locking): its child link and the
    other links merged into its body."""
    import pinocchio as pin

    from ..plants.robot import load_urdf, lock_joints

    model, _ = lock_joints(load_urdf(urdf), dict(locked_joints))
    out: dict[int, tuple[str, list[str]]] = {}
    for f in model.frames:
        if f.type != pin.FrameType.BODY or f.parentJoint == 0:
            continue
        j = int(f.parentJoint)
        prev = model.frames[f.parentFrame]
        child, others = out.get(j, (None, []))
        if prev.type == pin.FrameType.JOINT and prev.name == model.names[j]:
            child = f.name
        else:
            others = others + [f.name]
        out[j] = (child, others)
    return out


def write_identified_urdf(urdf: str | Path, locked_joints, theta: np.ndarray, path: str | Path) -> Path:
    """Copy ``urdf`` to ``path`` with the bodies θ (10 per moving joint, Pinocchio's order)."""
    tree = ET.parse(urdf)
    root = tree.getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    for j, (child, others) in merged_links(urdf, locked_joints).items():
        if child is None or child not in links:
            raise ParameterError(f"urdf {urdf}: cannot find the child link of joint {j}")
        for name in others:
            for inertial in links[name].findall("inertial"):
                links[name].remove(inertial)
        link = links[child]
        for inertial in link.findall("inertial"):
            link.remove(inertial)
        m, c, I = body_properties(theta[10 * (j - 1) : 10 * j])
        inertial = ET.Element("inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(f"{v:.12g}" for v in c), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{m:.12g}")
        ET.SubElement(inertial, "inertia", ixx=f"{I[0, 0]:.12g}", ixy=f"{I[0, 1]:.12g}", ixz=f"{I[0, 2]:.12g}",
                      iyy=f"{I[1, 1]:.12g}", iyz=f"{I[1, 2]:.12g}", izz=f"{I[2, 2]:.12g}")
        link.insert(0, inertial)
    ET.indent(tree)
    comment = ET.Comment(" inertials identified by fxsmc identify (docs/identify.md) ")
    root.insert(0, comment)
    path = Path(path)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path
