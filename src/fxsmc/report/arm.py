"""The arm's shapes and their poses along a trajectory, for the replay page.

A robot (:class:`~fxsmc.plants.RobotArm`) is drawn with its URDF's own visual meshes, read by
Pinocchio (``buildGeomFromUrdf``, meshes through coal's loader), reduced with the plant's locked
joints (``buildReducedModel``), decimated with fast-simplification and kept in a disk cache;
each frame places them by Pinocchio's forward kinematics of the plant's own model. A two-link arm (eq. 68: q1 from the horizontal, q2 relative to
link 1, gravity along -y) is drawn as two boxes in the x-y plane.

Layout handed to :mod:`fxsmc.report.replay`:

* ``Shape``: ``positions`` float32 (V, 3) in m and ``indices`` uint32 (F, 3) of a triangle mesh,
  or ``box`` (3,) side lengths in m; ``color`` RGB in [0, 1];
* poses of all shapes at all frames: float32 (frames, shapes, 7) = x, y, z (m) and the
  quaternion qx, qy, qz, qw of the shape in the world;
* the tool path: float32 (frames, 3), the origin of the last joint's frame (robot) or the tip
  (two-link).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: triangles kept per mesh: the Panda's eleven visual meshes (160,000 triangles) become about
#: 16,000, which keeps replay.html near 1 MB and is indistinguishable at the replay's size
MAX_TRIANGLES = 1500


@dataclass(frozen=True)
class Shape:
    color: tuple[float, float, float]
    positions: np.ndarray | None = None
    indices: np.ndarray | None = None
    box: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class ArmGeometry:
    """Shapes and a function from joint positions (frames, n) to (poses, tool path)."""

    shapes: list[Shape]
    poses: object  # callable: q (frames, n) -> (float32 (frames, shapes, 7), float32 (frames, 3))
    planar: bool
    size: float  # a length scale of the arm (m), for the camera


def geometry(plant) -> ArmGeometry:
    """The shapes of ``plant`` (a RobotArm or a TwoLinkArm)."""
    if hasattr(plant, "l1") and hasattr(plant, "l2"):
        return _two_link(float(plant.l1), float(plant.l2))
    if getattr(plant, "urdf", None):
        return _robot(plant)
    raise ValueError(f"no replay for a plant of type {type(plant).__name__}")


# --- two-link arm -------------------------------------------------------------------------------

def _two_link(l1: float, l2: float) -> ArmGeometry:
    w = 0.06 * max(l1, l2)
    shapes = [Shape((0.30, 0.45, 0.70), box=(l1, w, w)), Shape((0.85, 0.50, 0.20), box=(l2, w * 0.8, w * 0.8))]

    def poses(q):
        q = np.asarray(q, dtype=float)
        a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
        elbow = np.stack([l1 * np.cos(a1), l1 * np.sin(a1)], axis=1)
        tip = elbow + np.stack([l2 * np.cos(a12), l2 * np.sin(a12)], axis=1)
        out = np.zeros((len(q), 2, 7), dtype=np.float32)
        for k, (start, end, angle) in enumerate(((np.zeros_like(elbow), elbow, a1), (elbow, tip, a12))):
            mid = 0.5 * (start + end)
            out[:, k, 0:2] = mid
            out[:, k, 5] = np.sin(angle / 2)  # rotation about z by the link's absolute angle
            out[:, k, 6] = np.cos(angle / 2)
        path = np.zeros((len(q), 3), dtype=np.float32)
        path[:, 0:2] = tip
        return out, path

    return ArmGeometry(shapes, poses, planar=True, size=l1 + l2)


# --- robot from its URDF ------------------------------------------------------------------------

def _package_dirs(urdf: str) -> list[str]:
    """Where ``package://`` mesh names resolve: the folders above the URDF (example-robot-data
    writes ``package://example-robot-data/robots/...``, so its share folder is one of them)."""
    dirs, d = [], os.path.dirname(os.path.abspath(urdf))
    for _ in range(6):
        dirs.append(d)
        d = os.path.dirname(d)
    return dirs


def _robot(plant) -> ArmGeometry:
    """Shapes from the URDF's visual model; poses by forward kinematics of the plant's own model
    (its joints are the visual model's after the same locking), each shape at
    ``oMi[parent] * placement``."""
    import pinocchio as pin

    visual = _visual(plant)
    model = plant.model
    data = model.createData()
    parents = [model.getJointId(name) if name else 0 for name in visual["parents"]]
    if any(p >= model.njoints for p in parents):
        raise ValueError(f"the visual model's joints {visual['parents']} are not all in the plant's {plant.joint_names}")
    placements = [pin.SE3(m[:3, :3], m[:3, 3]) for m in visual["placements"]]
    shapes = visual["shapes"]

    def poses(q):
        q = np.asarray(q, dtype=float)
        out = np.zeros((len(q), len(shapes), 7), dtype=np.float32)
        path = np.zeros((len(q), 3), dtype=np.float32)
        for f, row in enumerate(q):
            pin.forwardKinematics(model, data, row)  # the canonical model: one angle per joint
            for k, (parent, placement) in enumerate(zip(parents, placements)):
                world = data.oMi[parent] * placement
                out[f, k, :3] = world.translation
                out[f, k, 3:] = pin.Quaternion(world.rotation).coeffs()  # x, y, z, w
            path[f] = data.oMi[model.njoints - 1].translation
        return out, path

    reach = sum(np.linalg.norm(model.jointPlacements[i].translation) for i in range(1, model.njoints))
    return ArmGeometry(shapes, poses, planar=False, size=max(float(reach), 0.2))


#: bump when the cached layout or the decimation changes
CACHE_VERSION = 1


def _cache_file(plant) -> Path:
    """Where the decimated visual model of ``plant``'s URDF is kept: keyed by the URDF's path and
    bytes, the locked joints and :data:`CACHE_VERSION` (``FXSMC_CACHE_DIR``, else the user's cache
    folder)."""
    root = os.environ.get("FXSMC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "fxsmc")
    digest = hashlib.sha256()
    for part in (str(CACHE_VERSION), str(MAX_TRIANGLES), os.path.abspath(plant.urdf), repr(plant.locked_joints)):
        digest.update(part.encode())
    digest.update(Path(plant.urdf).read_bytes())
    return Path(root) / "replay" / f"{digest.hexdigest()[:32]}.npz"


def _visual(plant) -> dict:
    """The visual model after locking: per shape, its parent joint's name ('' for the world),
    its placement in that joint's frame (4 x 4) and the decimated shape; from the disk cache
    when the URDF was read before (loading and decimating the Panda's meshes takes about 1 s)."""
    path = _cache_file(plant)
    if path.is_file():
        try:
            return _read_cache(path)
        except (OSError, ValueError, KeyError):  # a truncated or foreign file: read the URDF again
            pass
    visual = _read_urdf(plant)
    try:
        _write_cache(path, visual)
    except OSError:  # a read-only cache folder costs time, not correctness
        pass
    return visual


def _read_urdf(plant) -> dict:
    import coal
    import pinocchio as pin

    full = pin.buildModelFromUrdf(plant.urdf)
    # AABB bounding volumes: the replay never tests collisions, and building OBBRSS trees doubles the load time
    loader = coal.CachedMeshLoader(coal.BV_AABB)
    visual = pin.buildGeomFromUrdf(full, plant.urdf, pin.GeometryType.VISUAL, package_dirs=_package_dirs(plant.urdf),
                                   mesh_loader=loader)
    shapes = [_shape(g, loader) for g in visual.geometryObjects]
    model = full
    if plant.locked_joints:
        q_ref = pin.neutral(full)
        ids = []
        for name, value in plant.locked_joints:
            jid = full.getJointId(name)
            j = full.joints[jid]
            q_ref[j.idx_q:j.idx_q + j.nq] = (math.cos(value), math.sin(value)) if j.nq == 2 else value
            ids.append(jid)
        model, visual = pin.buildReducedModel(full, visual, ids, q_ref)
    return dict(shapes=shapes, parents=[model.names[g.parentJoint] if g.parentJoint else "" for g in visual.geometryObjects],
                placements=np.array([g.placement.homogeneous for g in visual.geometryObjects]).reshape(-1, 4, 4))


def _write_cache(path: Path, visual: dict) -> None:
    from .._io import atomic_write

    arrays = dict(parents=np.array(visual["parents"], dtype=str), placements=visual["placements"],
                  colors=np.array([s.color for s in visual["shapes"]], dtype=float).reshape(-1, 3))
    for k, s in enumerate(visual["shapes"]):
        if s.box is not None:
            arrays[f"box_{k}"] = np.array(s.box, dtype=float)
        else:
            arrays[f"positions_{k}"], arrays[f"indices_{k}"] = s.positions, s.indices
    atomic_write(path, lambda fh: np.savez(fh, **arrays), mode="wb")


def _read_cache(path: Path) -> dict:
    with np.load(path) as z:
        colors = z["colors"]
        shapes = []
        for k in range(len(colors)):
            color = tuple(float(c) for c in colors[k])
            if f"box_{k}" in z:
                shapes.append(Shape(color, box=tuple(float(x) for x in z[f"box_{k}"])))
            else:
                shapes.append(Shape(color, positions=z[f"positions_{k}"], indices=z[f"indices_{k}"]))
        return dict(shapes=shapes, parents=[str(p) for p in z["parents"]], placements=z["placements"])


def _shape(g, loader) -> Shape:
    """A visual geometry object as a decimated triangle mesh (primitives as meshes too)."""
    import coal

    color = tuple(float(c) for c in g.meshColor[:3])
    geo = g.geometry
    if g.meshPath and os.path.isfile(g.meshPath):
        # through the loader again (a cache hit): Python sees the geometry it built only as its base type
        geo = loader.load(g.meshPath, np.asarray(g.meshScale, dtype=float))
    if isinstance(geo, coal.Box):
        return Shape(color, box=tuple(float(2 * h) for h in geo.halfSide))
    if hasattr(geo, "tri_indices"):  # a mesh (BVHModel)
        v = np.asarray(geo.vertices(), dtype=np.float64)
        f = np.array([[t[0], t[1], t[2]] for t in (geo.tri_indices(i) for i in range(geo.num_tris))], dtype=np.int64)
    else:  # sphere, cylinder, capsule...: coal gives their surface as a mesh
        v, f = _primitive_mesh(geo)
    v, f = _decimate(v, f)
    return Shape(color, positions=v.astype(np.float32), indices=f.astype(np.uint32))


def _primitive_mesh(geo):
    import coal

    if isinstance(geo, coal.Sphere):
        r, h = float(geo.radius), 0.0
    elif isinstance(geo, (coal.Cylinder, coal.Capsule)):
        r, h = float(geo.radius), float(geo.halfLength)
    else:
        raise ValueError(f"no replay shape for a URDF visual of type {type(geo).__name__}")
    # a cylinder along z (a sphere when h = 0), 24 segments round
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    if h == 0.0:
        lat = np.linspace(-np.pi / 2, np.pi / 2, 13)
        v = np.array([[r * math.cos(b) * math.cos(c), r * math.cos(b) * math.sin(c), r * math.sin(b)] for b in lat for c in a])
        rings = len(lat)
    else:
        v = np.array([[r * math.cos(c), r * math.sin(c), z] for z in (-h, h) for c in a])
        rings = 2
    m = len(a)
    f = []
    for ring in range(rings - 1):
        for k in range(m):
            p, q = ring * m + k, ring * m + (k + 1) % m
            f += [[p, q, q + m], [p, q + m, p + m]]
    return v, np.array(f)


def _decimate(v: np.ndarray, f: np.ndarray):
    if len(f) <= MAX_TRIANGLES:
        return v, f
    import fast_simplification

    v2, f2 = fast_simplification.simplify(v.astype(np.float32), f.astype(np.int32),
                                          target_reduction=1.0 - MAX_TRIANGLES / len(f))
    return np.asarray(v2), np.asarray(f2)
