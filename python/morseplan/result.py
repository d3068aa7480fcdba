"""Results of planning among moving obstacles, their JSON form and trace export
(formats in docs/result-format.md)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, List, Optional

import numpy as np

from ._output import atomic_write, check_writable
from ._types import Metrics, Tried
from ._validate import as_int, as_path
from .errors import ConfigError, field_error
from .path import Path

if TYPE_CHECKING:
    from .animate import AnimationInfo

RESULT_FORMAT = "morseplan.result/1"
TRACE_FORMAT = "morseplan.trace/1"


def write_json_atomic(path: "str | os.PathLike[str]", doc: Dict[str, Any]) -> None:
    """Write JSON atomically (see morseplan._output for the rules); OutputError on failure."""

    clean = _nulls_for_non_finite(doc)

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(clean, fh, separators=(",", ":"), allow_nan=False, default=_jsonable)

    atomic_write(path, write, ".json")


def _nulls_for_non_finite(x: Any) -> Any:
    """The document with every NaN or infinite number as None (JSON has neither; the formats
    write `null`, docs/result-format.md), numpy values as plain ones."""
    if isinstance(x, dict):
        return {k: _nulls_for_non_finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nulls_for_non_finite(v) for v in x]
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "iub" or (x.dtype.kind == "f" and bool(np.isfinite(x).all())):
            return x.tolist()
        return _nulls_for_non_finite(x.tolist())
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def _listed(t: Optional[tuple]) -> Optional[List[int]]:
    return None if t is None else [int(x) for x in t]


def _finite(x: Optional[float]) -> Optional[float]:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def winding(path_xy: np.ndarray, p: np.ndarray) -> float:
    """Signed turns of the path around point p (open path: a real number)."""
    d = path_xy - p[None, :]
    ang = np.arctan2(d[:, 1], d[:, 0])
    steps = (np.diff(ang) + np.pi) % (2 * np.pi) - np.pi
    return float(steps.sum() / (2 * np.pi))


def obstacle_points_2d(scene) -> List[tuple]:
    """(name, a point inside its footprint) for every static obstacle shape."""
    from .geometry import Mesh

    out = []
    for o in scene.obstacles:
        for p in o.shapes:
            pose = o.pose @ p.pose
            if isinstance(p.shape, Mesh):
                v = (pose[:3, :3] @ p.shape.vertices.T).T + pose[:3, 3]
                tri = v[p.shape.faces]
                n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
                area = np.linalg.norm(n, axis=1)
                flat = np.abs(n[:, 2]) > 0.9 * np.maximum(area, 1e-300)
                if not flat.any():
                    continue
                k = int(np.argmax(np.where(flat, area, -1.0)))
                out.append((o.name, tri[k].mean(axis=0)[:2]))
            else:
                out.append((o.name, pose[:2, 3].copy()))
    return out


@dataclass(eq=False)
class Result:
    """The outcome of planning one query among moving obstacles.

    ``strategy`` is "direct" (a diverse path was valid), "deflected" (one was repaired
    locally), "waited" (one was kept exactly, the robot waiting on it; before smoothing), "fallback" (the
    space-time search found the path) or "failed". ``path`` carries the time of each waypoint
    (``path.times``) and is a trajectory (``path.at(t)``, ``path.to_joint_trajectory()``);
    ``original`` is the diverse path the solution comes from; ``diverse`` every ranked diverse
    path; ``tried`` what happened to each path examined; ``metrics`` the figures of
    docs/result-format.md. A failed plan has a ``reason`` (free text) and a ``failure``: a
    dict {"cause", "detail", "body", "time"} naming what blocks it (morseplan.failure)."""

    success: bool
    strategy: str
    planner: str
    reason: str
    path: Path
    original: Optional[Path]
    diverse: List[Path]
    tried: List[Tried]
    metrics: Metrics
    speed: float
    scene: Any = field(repr=False, default=None)
    robot: Any = field(repr=False, default=None)
    obstacles: Any = field(repr=False, default=None)
    roadmap: Any = field(repr=False, default=None)
    #: A closed-loop execution's outcome (morseplan.Execution; docs/result-format.md), else None.
    execution: Optional[Dict[str, Any]] = None
    #: Why a plan failed: {"cause", "detail", "body", "time"} (morseplan.failure.CAUSES); None
    #: on success and for executions (their ``execution["reason"]`` says).
    failure: Optional[Dict[str, Any]] = None
    #: An online update's outcome (OnlinePlanner.update; docs/result-format.md), else None.
    online: Optional[Dict[str, Any]] = None

    @property
    def dof_names(self) -> List[str]:
        """The robot's DOF names (``Robot.dof_names``), in configuration order."""
        if self.robot is not None:
            return list(self.robot.dof_names)
        return list(self.path.dof_names)

    def _trajectory(self) -> Optional[Dict[str, Any]]:
        """The path's waypoints as a joint trajectory (Path.to_joint_trajectory) in plain lists,
        None when the path is not a timed motion."""
        p = self.path
        if not p.success or len(p.configs) == 0 or p.times is None or len(p.times) != len(p.configs) or p.sampler is None:
            return None
        return {k: np.asarray(v).tolist() if isinstance(v, np.ndarray) else v for k, v in p.to_joint_trajectory().items()}

    @property
    def has_motion(self) -> bool:
        """Is there a motion to trace or animate: a successful plan, or the executed part of a
        closed-loop execution that failed (its ``path`` is what the robot did)?"""
        return bool(self.success) or (self.execution is not None and len(self.path.configs) > 0)

    def __repr__(self) -> str:
        m = self.metrics
        if not self.success:
            return f"Result(failed: {self.reason})"
        return f"Result({self.strategy}, length={m['length']:.3f}, query {1000 * m['query_time_s']:.2f} ms, {m['paths_tried']} paths tried)"

    def to_dict(self) -> Dict[str, Any]:
        m: Dict[str, Any] = dict(self.metrics)
        for k in ("length", "original_length", "arrival_time_s"):
            m[k] = _finite(m.get(k))
        extra = {} if self.execution is None else {"execution": self.execution}
        if self.online is not None:
            extra["online"] = self.online
        return {
            "format": RESULT_FORMAT,
            "success": bool(self.success),
            "strategy": self.strategy,
            "planner": self.planner,
            "reason": self.reason,
            "speed": self.speed,
            "scene": getattr(self.scene, "name", None),
            "robot": getattr(self.robot, "name", None),
            "dof": int(self.path.configs.shape[1]) if self.path.configs.ndim == 2 and self.path.configs.size else (self.robot.dof if self.robot else None),
            "dof_names": self.dof_names,
            "failure": self.failure,
            "path": {
                "configs": np.asarray(self.path.configs).tolist(),
                "times": [] if self.path.times is None else np.asarray(self.path.times).tolist(),
                "departures": [] if self.path.departures is None else np.asarray(self.path.departures).tolist(),
                "acceleration": None if self.path.acceleration is None else [float(a) if np.isfinite(a) else None for a in self.path.acceleration],
            },
            "trajectory": self._trajectory(),
            "waits": [{"waypoint": k, "t": t, "duration_s": w} for k, t, w in self.path.waits],
            "original": None
            if self.original is None
            else {"configs": self.original.configs.tolist(), "length": self.original.length, "signature": list(self.original.signature), "homotopy": _listed(self.original.homotopy)},
            "diverse": [{"length": p.length, "signature": list(p.signature), "homotopy": _listed(p.homotopy), "waypoints": len(p)} for p in self.diverse],
            "tried": self.tried,
            "metrics": m,
            "obstacles": []
            if self.obstacles is None
            else [{"name": b.name, "robot": b.robot.name, "repeat": b.repeat, "waypoints": np.asarray(b.waypoints).tolist(), "times": np.asarray(b.times).tolist()} for b in self.obstacles.bodies],
            **extra,
        }

    def to_json(self, path: "str | os.PathLike[str]") -> None:
        """Write the result as JSON (format "morseplan.result/1"), atomically; OutputError when
        the file cannot be written."""
        path = as_path("path", path)
        check_writable("path", path)  # before the document is made
        write_json_atomic(path, self.to_dict())

    def trace(self, stride: int = 1) -> Dict[str, Any]:
        """The motion as bodies (meshes in their own frames) and frames of world poses at the
        validation resolution, every `stride`-th configuration (an integer >= 1; the last
        configuration is always included; see docs/result-format.md)."""
        from .geometry import to_trimesh

        stride = as_int("stride", stride, lo=1)
        if not self.has_motion:
            raise field_error(ConfigError, "trace", self.reason, "a failed result has no motion to trace")
        rm = self.roadmap
        bodies = []
        for name, meshes in zip([l.name for l in self.robot.links], self.robot.link_meshes()):
            if meshes:
                bodies.append(_body(f"robot/{name}", "robot", meshes))
        statics = []
        for o in self.scene.obstacles:
            ms = []
            for p in o.shapes:
                m = to_trimesh(p.shape)
                m.apply_transform(p.pose)
                ms.append(m)
            b = _body(f"static/{o.name}", "static", ms)
            b["pose"] = _xyzq(o.pose)
            statics.append(b)
        moving = []
        if self.obstacles is not None:
            for ob in self.obstacles.bodies:
                for lname, meshes in zip([l.name for l in ob.robot.links], ob.robot.link_meshes()):
                    if meshes:
                        moving.append(_body(f"{ob.name}/{lname}", "moving", meshes))
        # Robot configurations at the validation resolution and their times, waits included
        # (a frame about every resolution step's time while the robot stands).
        configs = np.ascontiguousarray(self.path.configs, dtype=np.float64)
        motion, arc = rm._core.densify(configs)
        step_dt = max(float(arc[-1]) / self.speed / max(1, len(arc) - 1), 1e-6) if len(arc) > 1 else 1.0
        arrivals = np.zeros(len(configs)) if self.path.times is None else self.path.times
        departures = arrivals if self.path.departures is None else self.path.departures
        acc = None if self.path.acceleration is None else [float(a) for a in self.path.acceleration]
        dense, times = rm._core.densify_timed(configs, [float(t) for t in arrivals], [float(t) for t in departures], step_dt, acc)
        keep = _strided(len(dense), stride)
        dense = np.asarray(dense)[keep]
        times = np.asarray(times)[keep]
        robot_meshes = self.robot.link_meshes()
        robot_links = [(i, link.name) for i, (link, ms) in enumerate(zip(self.robot.links, robot_meshes)) if ms]
        robot_poses = np.asarray(self.robot.core().link_poses_xyzq(np.ascontiguousarray(dense, dtype=np.float64)))
        moving_links = []
        if self.obstacles is not None:
            for bi, ob in enumerate(self.obstacles.bodies):
                for k, (link, ms) in enumerate(zip(ob.robot.links, ob.robot.link_meshes())):
                    if ms:
                        moving_links.append((bi, k, f"{ob.name}/{link.name}"))
        obstacle_poses = self.obstacles._core.link_poses_at(times.tolist()) if moving_links else [[] for _ in times]
        frames = []
        for f, t in enumerate(times):
            entry = {f"robot/{name}": robot_poses[f, i].tolist() for i, name in robot_links}
            for bi, k, name in moving_links:
                entry[name] = list(obstacle_poses[f][bi][k])
            frames.append({"t": float(t), "poses": entry})
        return {
            "format": TRACE_FORMAT,
            "scene": self.scene.name,
            "speed": self.speed,
            "resolution": rm.space["resolution"],
            "bodies": bodies + statics + moving,
            "frames": frames,
            **self._trace_overlay(),
        }

    def _trace_overlay(self) -> Dict[str, Any]:
        """What a viewer draws over the bodies: scene bounds, whether it is planar, the paths
        traced by the robot and when it deflects or waits (see docs/result-format.md)."""
        from . import replay

        paths = {"solution": replay.path_polyline(self, self.path)}
        if self.original is not None:
            paths["original"] = replay.path_polyline(self, self.original)
        return {
            "planar": bool(self.scene.planar),
            "bounds": {"lower": np.asarray(self.scene.lower).tolist(), "upper": np.asarray(self.scene.upper).tolist()},
            "paths": {k: np.round(v.transpose(1, 0, 2), 9).tolist() for k, v in paths.items()},
            "events": [{"kind": e.kind, "t0": e.t0, "t1": e.t1, "points": np.round(e.points, 9).tolist()} for e in replay.events(self)],
        }

    def animate(self, path: str, fps: float = 20.0, frames: Optional[int] = None, *, max_frames: int = 120) -> "AnimationInfo":
        """Write an animation of the motion (``.gif``; ``.mp4`` with the ``video`` extra): the
        robot and every moving body over time, the original and the repaired path, a clock,
        and markers where the robot deflects or waits. ``frames`` frames evenly over the
        motion (default: one per 1/fps s, at most ``max_frames``)."""
        from .animate import animate

        return animate(self, as_path("path", path), fps=fps, frames=frames, max_frames=max_frames)

    def write_trace(self, path: "str | os.PathLike[str]", stride: int = 1) -> None:
        """Write the trace JSON (format "morseplan.trace/1"), atomically; OutputError when the
        file cannot be written."""
        path = as_path("path", path)
        check_writable("path", path)  # before the trace is computed
        write_json_atomic(path, self.trace(stride))


def _strided(n: int, stride: int) -> np.ndarray:
    """Indices 0, stride, 2 stride, ... and the last one (the goal is always in the trace)."""
    idx = np.arange(0, n, stride)
    if n and idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _xyzq(m: np.ndarray) -> List[float]:
    """[x, y, z, qw, qx, qy, qz] of a 4x4 pose."""
    r = m[:3, :3]
    tr = np.trace(r)
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return [float(m[0, 3]), float(m[1, 3]), float(m[2, 3]), float(w), float(x), float(y), float(z)]


def _body(name: str, role: str, meshes: list) -> Dict[str, Any]:
    verts, faces, off = [], [], 0
    for m in meshes:
        verts.append(np.asarray(m.vertices, dtype=float))
        faces.append(np.asarray(m.faces, dtype=int) + off)
        off += len(m.vertices)
    return {"name": name, "role": role, "vertices": np.vstack(verts).round(9).tolist(), "faces": np.vstack(faces).tolist()}
