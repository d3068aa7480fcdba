"""Static scenes: a boundary box and solid obstacles (primitives or triangle meshes)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Iterable, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _core, pmpl
from ._validate import as_bool, as_float, as_path, as_vector
from .errors import SceneError, field_error
from .geometry import Box, Cylinder, Mesh, Placed, Shape, Sphere, as_pose, check_mesh, check_shape, mesh_arrays, primitive_args, to_trimesh


@dataclass(eq=False)
class Obstacle:
    """A rigid static body: shapes in its frame, and the body's pose in the world."""

    name: str
    shapes: List[Placed]
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def world_meshes(self) -> List[Any]:
        """Triangle meshes of the shapes in world coordinates."""
        out = []
        for p in self.shapes:
            m = to_trimesh(p.shape)
            m.apply_transform(self.pose @ p.pose)
            out.append(m)
        return out


MeshLike = Union[Mesh, Any, Tuple[npt.ArrayLike, npt.ArrayLike]]


def _as_mesh(mesh: MeshLike, what: str) -> Mesh:
    if isinstance(mesh, Mesh):
        return check_mesh(mesh.vertices, mesh.faces, what)
    if isinstance(mesh, tuple) and len(mesh) == 2:
        return check_mesh(mesh[0], mesh[1], what)
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        return Mesh.from_trimesh(mesh)
    raise field_error(SceneError, what, type(mesh).__name__, "expected a trimesh.Trimesh, a morseplan Mesh or (vertices, faces)")


class Scene:
    """A static scene. ``planar`` scenes (2D PMPL boundaries) are drawn from above."""

    def __init__(self, lower: npt.ArrayLike, upper: npt.ArrayLike, obstacles: Iterable[Obstacle] = (), *, name: str = "scene", planar: bool = False) -> None:
        lo = np.asarray(as_vector("bounds.lower", lower, cls=SceneError))
        hi = np.asarray(as_vector("bounds.upper", upper, cls=SceneError))
        if lo.shape == (2,):
            lo = np.append(lo, -1.0)
        if hi.shape == (2,):
            hi = np.append(hi, 1.0)
        if lo.shape != (3,) or hi.shape != (3,):
            raise field_error(SceneError, "bounds", (lower, upper), "bounds need 2 or 3 values each")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
            raise field_error(SceneError, "bounds", (lo.tolist(), hi.tolist()), "bounds must be finite with lower <= upper")
        self.lower = lo
        self.upper = hi
        self.name = name
        self.planar = as_bool("planar", planar, SceneError)
        self.obstacles: List[Obstacle] = []
        self._core: Optional[_core.SceneCore] = None
        for o in obstacles:
            self.add(o)

    # -- construction
    def add(self, obstacle: Obstacle) -> Obstacle:
        obstacle.pose = as_pose(obstacle.pose, f"obstacle '{obstacle.name}'.pose")
        self.obstacles.append(obstacle)
        self._core = None
        return obstacle

    def add_shape(self, name: str, shape: Shape, pose: object = None) -> Obstacle:
        shape = check_shape(shape, f"obstacle '{name}'.shape")
        if isinstance(shape, Mesh):
            shape = check_mesh(shape.vertices, shape.faces, f"obstacle '{name}'.mesh")
        return self.add(Obstacle(name, [Placed(shape)], as_pose(pose, f"obstacle '{name}'.pose")))

    def add_box(self, name: str, size: npt.ArrayLike, pose: object = None) -> Obstacle:
        return self.add_shape(name, Box(tuple(as_vector(f"obstacle '{name}'.size", size, 3, SceneError))), pose)

    def add_sphere(self, name: str, radius: float, pose: object = None) -> Obstacle:
        return self.add_shape(name, Sphere(as_float(f"obstacle '{name}'.radius", radius, cls=SceneError)), pose)

    def add_cylinder(self, name: str, radius: float, length: float, pose: object = None) -> Obstacle:
        return self.add_shape(name, Cylinder(as_float(f"obstacle '{name}'.radius", radius, cls=SceneError), as_float(f"obstacle '{name}'.length", length, cls=SceneError)), pose)

    def add_mesh(self, name: str, mesh: MeshLike, pose: object = None) -> Obstacle:
        """Add a triangle mesh (a trimesh.Trimesh, a Mesh or (vertices, faces)); it is solid."""
        return self.add_shape(name, _as_mesh(mesh, f"obstacle '{name}'.mesh"), pose)

    @classmethod
    def from_pmpl(cls, env_path: Union[str, os.PathLike[str]]) -> Scene:
        """Import a PMPL ``.env`` file (meshes resolved relative to it)."""
        env = pmpl.read_env(as_path("env", env_path, SceneError))
        scene = cls(env.lower, env.upper, name=os.path.splitext(os.path.basename(env.path))[0], planar=env.planar)
        if env.planar and env.bodies:
            # A 2D boundary says nothing about z: take it from the obstacles.
            zs = np.concatenate([(b.pose[:3, :3] @ b.mesh.vertices.T).T[:, 2] + b.pose[2, 3] for b in env.bodies])
            scene.lower[2], scene.upper[2] = float(zs.min()), float(zs.max())
        for b in env.bodies:
            scene.add(Obstacle(b.name, [Placed(b.mesh)], b.pose))
        return scene

    def with_bounds(self, lower: npt.ArrayLike, upper: npt.ArrayLike) -> Scene:
        """The same obstacles inside other bounds (e.g. where a moving body may go)."""
        s = Scene(lower, upper, name=self.name, planar=self.planar)
        s.obstacles = list(self.obstacles)
        return s

    # -- core
    def core(self) -> _core.SceneCore:
        """The frozen core scene (built once, rebuilt after changes)."""
        if self._core is None:
            builder = _core.SceneBuilder(self.lower.tolist(), self.upper.tolist())
            for o in self.obstacles:
                if len(o.shapes) != 1 or not np.allclose(o.shapes[0].pose, np.eye(4)):
                    # Several shapes: each is its own solid, named after the obstacle.
                    for k, p in enumerate(o.shapes):
                        self._add_one(builder, f"{o.name}[{k}]", p.shape, o.pose @ p.pose)
                else:
                    self._add_one(builder, o.name, o.shapes[0].shape, o.pose)
            self._core = builder.build()
        return self._core

    @staticmethod
    def _add_one(builder: "_core.SceneBuilder", name: str, shape: Shape, pose: np.ndarray) -> None:
        if isinstance(shape, Mesh):
            v, f = mesh_arrays(shape, f"obstacle '{name}'.mesh")
            builder.add_mesh(name, v, f, np.ascontiguousarray(pose))
        else:
            kind, dims = primitive_args(check_shape(shape, f"obstacle '{name}'.shape"))
            builder.add_primitive(name, kind, dims, np.ascontiguousarray(pose))

    # -- reporting
    def fingerprint(self) -> int:
        """64-bit fingerprint of the bounds and every obstacle shape and pose (names aside): a
        saved roadmap is accepted only for a scene with the same one."""
        return self.core().fingerprint()

    @property
    def num_obstacles(self) -> int:
        return len(self.obstacles)

    def world_meshes(self) -> List[Tuple[str, Any]]:
        """(name, trimesh in world coordinates) for every obstacle shape."""
        return [(o.name, m) for o in self.obstacles for m in o.world_meshes()]

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, {len(self.obstacles)} obstacles, bounds {self.lower.tolist()} .. {self.upper.tolist()})"
