"""Shapes and poses.

Poses are 4x4 homogeneous matrices. Rotations given as roll, pitch, yaw (radians) mean
R = Rz(yaw) @ Ry(pitch) @ Rx(roll), the convention of the configuration space of free-flying
bodies (see docs/conventions.md). Cylinders and capsules run along their local z axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Type, Union

import numpy as np
import numpy.typing as npt

from .errors import MorseplanError, SceneError, field_error


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def pose(xyz: npt.ArrayLike = (0.0, 0.0, 0.0), rpy: npt.ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
    """A 4x4 homogeneous pose (``mp.pose``) from a translation ``xyz`` and roll, pitch, yaw
    angles ``rpy`` in radians (R = Rz(yaw) Ry(pitch) Rx(roll), docs/conventions.md): where
    obstacles, link geometry and a fixed base are placed, e.g.
    ``scene.add_box("desk", [10, 10, 2], mp.pose([-40, 58, 0], [0, 0, 0.26]))``."""
    m = np.eye(4)
    r = np.asarray(rpy, dtype=np.float64).reshape(3)
    m[:3, :3] = rotation_rpy(float(r[0]), float(r[1]), float(r[2]))
    m[:3, 3] = np.asarray(xyz, dtype=np.float64).reshape(3)
    return m


def as_pose(p: object, what: str = "pose", cls: Type[MorseplanError] = SceneError) -> np.ndarray:
    """A 4x4 float pose (identity for None), or `cls` (SceneError for obstacles, RobotError
    for robot parts) naming `what`."""
    try:
        m = np.eye(4) if p is None else np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise field_error(cls, what, p, "a pose must be a 4x4 matrix of numbers") from None
    if m.shape != (4, 4):
        raise field_error(cls, what, m.shape, "a pose must be a 4x4 homogeneous matrix")
    if not np.all(np.isfinite(m)):
        raise field_error(cls, what, m.tolist(), "a pose must hold finite numbers (NaN or infinity found)")
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise field_error(cls, what, m[3].tolist(), "the last row of a homogeneous pose must be [0, 0, 0, 1]")
    return np.ascontiguousarray(m)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box of the given full size (x, y, z), centred at its frame origin."""

    size: tuple


@dataclass(frozen=True)
class Sphere:
    radius: float


@dataclass(frozen=True)
class Cylinder:
    """Cylinder along local z, centred at the origin."""

    radius: float
    length: float


@dataclass(frozen=True)
class Capsule:
    """Capsule along local z: a cylinder of the given length capped by hemispheres."""

    radius: float
    length: float


@dataclass(frozen=True, eq=False)
class Mesh:
    """Triangle mesh; vertices (n, 3) float, faces (m, 3) int."""

    vertices: np.ndarray
    faces: np.ndarray

    @staticmethod
    def from_trimesh(m: Any) -> Mesh:
        return Mesh(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64))


Shape = Union[Box, Sphere, Cylinder, Capsule, Mesh]


@dataclass(eq=False)
class Placed:
    """A shape placed in a body frame."""

    shape: Shape
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))


def primitive_args(shape: Shape) -> tuple[str, list[float]]:
    """(kind, dims) as the core's add_primitive expects them."""
    if isinstance(shape, Box):
        return "box", [float(x) for x in shape.size]
    if isinstance(shape, Sphere):
        return "sphere", [float(shape.radius)]
    if isinstance(shape, Cylinder):
        return "cylinder", [float(shape.radius), float(shape.length)]
    if isinstance(shape, Capsule):
        return "capsule", [float(shape.radius), float(shape.length)]
    raise TypeError(f"not a primitive: {shape!r}")


def check_mesh(vertices: object, faces: object, what: str, cls: Type[MorseplanError] = SceneError) -> Mesh:
    """A Mesh of (n, 3) float vertices and (m, 3) integer faces, or `cls` naming `what`: flat
    arrays and faces that are not whole numbers (2.5) are refused, never reshaped or truncated."""
    try:
        v = np.asarray(vertices, dtype=np.float64)
        f_in = np.asarray(faces)
        if f_in.dtype.kind in "fc" or f_in.dtype == object:
            f_float = np.asarray(f_in, dtype=np.float64)
            bad = ~(np.isfinite(f_float) & (f_float == np.round(f_float)))
            if np.any(bad):
                k = int(np.argwhere(bad)[0][0])
                raise field_error(cls, f"{what}.faces[{k}]", f_float[k].tolist() if f_float.ndim > 1 else float(f_float[k]), "face indices must be whole numbers")
            if f_float.size and np.max(np.abs(f_float)) >= 2.0**63:
                raise field_error(cls, f"{what}.faces", float(np.max(np.abs(f_float))), "face index beyond a 64-bit integer")
        f = np.asarray(f_in, dtype=np.int64)
    except (TypeError, ValueError, OverflowError) as e:
        if isinstance(e, MorseplanError):
            raise
        raise field_error(cls, what, "(vertices, faces)", "vertices must be numbers and faces integers") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise field_error(cls, f"{what}.vertices", v.shape, "vertices must be an (n, 3) array")
    if f.ndim != 2 or f.shape[1] != 3:
        raise field_error(cls, f"{what}.faces", f.shape, "faces must be an (m, 3) array of vertex indices")
    out = (f < 0) | (f >= v.shape[0])
    if np.any(out):
        k = int(np.argwhere(out)[0][0])
        raise field_error(cls, f"{what}.faces[{k}]", f[k].tolist(), f"face indices must be vertex indices in [0, {v.shape[0] - 1}] (the mesh has {v.shape[0]} vertices)")
    return Mesh(v, f)


def mesh_arrays(shape: Mesh, what: str = "mesh", cls: Type[MorseplanError] = SceneError) -> tuple[np.ndarray, np.ndarray]:
    m = check_mesh(shape.vertices, shape.faces, what, cls)
    return np.ascontiguousarray(m.vertices), np.ascontiguousarray(m.faces)


def check_shape(shape: object, what: str, cls: Type[MorseplanError] = SceneError) -> Shape:
    """`shape` when it is a morseplan shape (Box, Sphere, Cylinder, Capsule, Mesh), else `cls`."""
    if not isinstance(shape, (Box, Sphere, Cylinder, Capsule, Mesh)):
        raise field_error(cls, what, shape, "must be a shape (Box, Sphere, Cylinder, Capsule or Mesh)")
    return shape


def to_trimesh(shape: Shape) -> Any:
    """A triangle mesh of the shape (for drawing, export and independent checks)."""
    import trimesh

    if isinstance(shape, Box):
        return trimesh.creation.box(extents=shape.size)
    if isinstance(shape, Sphere):
        return trimesh.creation.icosphere(subdivisions=2, radius=shape.radius)
    if isinstance(shape, Cylinder):
        return trimesh.creation.cylinder(radius=shape.radius, height=shape.length, sections=24)
    if isinstance(shape, Capsule):
        return trimesh.creation.capsule(height=shape.length, radius=shape.radius, count=[12, 12])
    return trimesh.Trimesh(vertices=shape.vertices, faces=shape.faces, process=False)
