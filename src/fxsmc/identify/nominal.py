"""The controller's model from an identification: ``[plant] nominal = { urdf = "identified.urdf" }``.

The nominal RobotArm is the identified URDF with the true plant's locked joints and armature
(known to both), and the identified friction (f_v, f_c, ε; the offset f_0 has no place in the
plant model and is left out), taken from ``identify = "identify.json"`` or given as keys.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._validation import ParameterError


def resolve(base_dir: Path, name: str) -> Path:
    path = Path(name)
    return path if path.is_absolute() else Path(base_dir) / path


def read_summary(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"[plant.nominal] identify: file not found: {path}") from None
    except (OSError, ValueError) as exc:
        raise ParameterError(f"[plant.nominal] identify: {path} is not an identify.json ({exc})") from None
    if not isinstance(data, dict) or "friction" not in data:
        raise ParameterError(f"[plant.nominal] identify: {path} has no 'friction' key: not written by fxsmc identify")
    return data


def sibling_summary(data: dict, urdf: Path) -> Path | None:
    """The identify.json beside an identified URDF, when the table names neither it nor any
    friction: ``nominal = { urdf = "ident/identified.urdf" }`` then takes the identified friction
    too (an URDF has no place for it)."""
    if "identify" in data or any(k.startswith("friction_") for k in data):
        return None
    path = urdf.parent / "identify.json"
    return path if path.is_file() else None


def identified_nominal(data: dict, true, base_dir: Path):
    """The nominal RobotArm of the ``[plant] nominal`` table ``data`` for the true plant ``true``."""
    from ..plants.robot import RobotArm

    if "urdf" not in data:
        raise ParameterError("[plant.nominal] urdf is required (the identified URDF, e.g. \"identified.urdf\")")
    urdf = resolve(base_dir, data["urdf"])
    if not urdf.is_file():
        raise ParameterError(f"[plant.nominal] urdf file not found: {urdf}")
    friction = {k: data[k] for k in ("friction_viscous", "friction_coulomb", "friction_smoothing") if k in data}
    beside = sibling_summary(data, urdf)
    if beside is not None:  # the set fxsmc identify wrote: the URDF's friction is in its identify.json
        data = {**data, "identify": str(beside)}
    if "identify" in data:
        summary = read_summary(resolve(base_dir, data["identify"]))
        if friction:
            raise ParameterError("[plant.nominal] give the friction either by identify = FILE or by friction_* keys, not both")
        friction = dict(friction_viscous=[f["viscous"] for f in summary["friction"]],
                        friction_coulomb=[f["coulomb"] for f in summary["friction"]],
                        friction_smoothing=summary.get("friction_smoothing", 1e-2))
    friction = {k: tuple(v) if isinstance(v, list) else v for k, v in friction.items()}
    nominal = RobotArm.from_urdf(urdf, locked_joints=dict(true.locked_joints), armature=true.armature,
                                 name=f"{true.name} (identified)", **friction)
    if nominal.n != true.n:
        raise ParameterError(f"[plant.nominal] urdf {urdf} has {nominal.n} joints, the plant {true.n}")
    if not np.allclose(nominal.position_limits[0], true.position_limits[0], equal_nan=True):
        raise ParameterError(f"[plant.nominal] urdf {urdf} is not the same robot as the plant (other joint limits)")
    return nominal
