"""A planning result as a replay: the bodies (meshes in their own frames), their world poses at
chosen times, the paths traced by the robot, and the moments it deflects or waits. Shared by
the animations (``animate.py``) and the trace export; the poses come from the core in one batch
call per body kind, the rest is array arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np

#: Points per path when the paths traced by the robot are drawn.
PATH_SAMPLES = 400


@dataclass(eq=False)
class Body:
    """A body's triangle mesh in its own frame; ``role`` is "robot", "static" or "moving"."""

    name: str
    role: str
    vertices: np.ndarray
    faces: np.ndarray
    #: World pose (4x4) of a static body.
    pose: Optional[np.ndarray] = None


@dataclass(eq=False)
class Event:
    """A stretch of the motion: ``kind`` "deflect" (the robot leaves the original path at
    ``t0`` and rejoins it at ``t1``) or "wait" (it stands still from ``t0`` to ``t1``);
    ``points`` are the tracked points (k, 3) where it starts (and, for deflections, ends)."""

    kind: str
    t0: float
    t1: float
    points: np.ndarray


@dataclass(eq=False)
class Replay:
    scene: str
    planar: bool
    lower: np.ndarray
    upper: np.ndarray
    bodies: List[Body]
    times: np.ndarray
    #: Per moving or robot body: (frames, 4, 4) world poses at ``times``.
    poses: Dict[str, np.ndarray]
    #: Polylines (n, k, 3) of the k tracked robot points along each path ("solution",
    #: "original").
    paths: Dict[str, np.ndarray] = field(default_factory=dict)
    events: List[Event] = field(default_factory=list)
    title: str = ""
    #: The robot's base is fixed (an arm): views frame its reach rather than a route.
    fixed_base: bool = False

    def state_at(self, t: float) -> str:
        """What the robot is doing at time t: "waiting", "deflecting" or "moving"."""
        for kind, word in (("wait", "waiting"), ("deflect", "deflecting")):
            if any(e.kind == kind and e.t0 <= t <= e.t1 for e in self.events):
                return word
        return "moving"


def matrices(xyzq: np.ndarray) -> np.ndarray:
    """(..., 7) poses [x, y, z, qw, qx, qy, qz] as (..., 4, 4) matrices."""
    p = np.asarray(xyzq, dtype=np.float64)
    w, x, y, z = p[..., 3], p[..., 4], p[..., 5], p[..., 6]
    m = np.zeros(p.shape[:-1] + (4, 4))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    m[..., :3, 3] = p[..., :3]
    m[..., 3, 3] = 1.0
    return m


def merged_mesh(meshes: Sequence) -> tuple:
    """(vertices, faces) of several trimesh meshes as one."""
    verts, faces, off = [], [], 0
    for m in meshes:
        verts.append(np.asarray(m.vertices, dtype=np.float64))
        faces.append(np.asarray(m.faces, dtype=np.int64) + off)
        off += len(m.vertices)
    return np.vstack(verts), np.vstack(faces)


def robot_bodies(robot, prefix: str, role: str) -> List[tuple]:
    """(link index, Body) for every link of a robot that has geometry."""
    out = []
    for i, (link, meshes) in enumerate(zip(robot.links, robot.link_meshes())):
        if meshes:
            v, f = merged_mesh(meshes)
            out.append((i, Body(f"{prefix}/{link.name}", role, v, f)))
    return out


def static_bodies(scene) -> List[Body]:
    from .geometry import to_trimesh

    out = []
    for o in scene.obstacles:
        ms = []
        for p in o.shapes:
            m = to_trimesh(p.shape)
            m.apply_transform(p.pose)
            ms.append(m)
        v, f = merged_mesh(ms)
        out.append(Body(f"static/{o.name}", "static", v, f, pose=np.asarray(o.pose, dtype=np.float64)))
    return out


def tracked_links(robot) -> List[int]:
    """Links whose paths are drawn: the base link of a mobile robot; the tips (links that
    carry no other link) of a fixed-base arm."""
    if robot.base != "fixed":
        return [0]
    parents = {int(j.parent) for j in robot.joints}
    tips = [i for i in range(len(robot.links)) if i not in parents]
    return tips or [len(robot.links) - 1]


def timed(path) -> tuple:
    """(configs, times) of a path; a path without times is timed at unit speed."""
    c = np.ascontiguousarray(path.configs, dtype=np.float64)
    t = getattr(path, "times", None)
    if t is None or len(t) != len(c):
        t = np.arange(len(c), dtype=np.float64)
    return c, np.asarray(t, dtype=np.float64)


def configs_at(result, path, at: np.ndarray) -> np.ndarray:
    """(len(at), dof) configurations of a path at the times `at`: a timed path as it moves
    (waits, and rest-to-rest motions under acceleration limits, included: ``Path.at``), an
    untimed one at unit speed between its waypoints."""
    times = getattr(path, "times", None)
    if getattr(path, "success", False) and times is not None and len(times) == len(path.configs) and getattr(path, "sampler", None) is not None:
        return np.asarray(path.at(np.asarray(at, dtype=np.float64))[0])
    c, t = timed(path)
    return np.asarray(result.roadmap._core.sample_path(c, t.tolist(), [float(x) for x in at]))


def tracked_points(result, configs: np.ndarray) -> np.ndarray:
    """(n, k, 3) positions of the tracked links at each configuration."""
    poses = np.asarray(result.robot.core().link_poses_xyzq(np.ascontiguousarray(configs, dtype=np.float64)))
    return poses[:, tracked_links(result.robot), :3]


def path_polyline(result, path) -> np.ndarray:
    """The tracked points along a path, sampled evenly in time (its own times, or unit speed)."""
    c, t = timed(path)
    at = np.linspace(t[0], t[-1], PATH_SAMPLES) if t[-1] > t[0] else t[:1]
    return tracked_points(result, configs_at(result, path, at))


def _on_original(configs: np.ndarray, original: np.ndarray) -> np.ndarray:
    """Per waypoint of the solution: is it a waypoint of the original path? (Both come from
    roadmap vertices, so equal waypoints are equal to the bit.)"""
    known = {row.tobytes() for row in np.ascontiguousarray(original, dtype=np.float64)}
    return np.array([row.tobytes() in known for row in np.ascontiguousarray(configs, dtype=np.float64)], dtype=bool)


def _runs(mask: np.ndarray) -> List[tuple]:
    """(first, last) index of every run of True in a boolean array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


def events(result) -> List[Event]:
    """Deflections (where the solution leaves the original path and where it rejoins it) and
    waits (a waypoint repeated at a later time) of a result with a motion (a successful one,
    or the executed part of a failed execution)."""
    if not result.has_motion or len(result.path.configs) == 0:
        return []
    c, t = timed(result.path)
    out: List[Event] = []
    if result.strategy == "deflected" and result.original is not None:
        off = ~_on_original(c, result.original.configs)
        for a, b in _runs(off):
            lo, hi = max(a - 1, 0), min(b + 1, len(c) - 1)
            out.append(Event("deflect", float(t[lo]), float(t[hi]), tracked_points(result, c[[lo, hi]]).reshape(-1, 3)))
    same = np.all(c[1:] == c[:-1], axis=1) & (t[1:] > t[:-1])
    for a, b in _runs(same):
        out.append(Event("wait", float(t[a]), float(t[b + 1]), tracked_points(result, c[[a]]).reshape(-1, 3)))
    return out


def frame_times(result, frames: Optional[int], fps: float, max_frames: int = 120) -> np.ndarray:
    """Times of the frames: ``frames`` of them evenly over the motion, or by default one per
    1/fps seconds, at most ``max_frames``."""
    _, t = timed(result.path)
    t0, t1 = float(t[0]), float(t[-1])
    if frames is None:
        frames = int(min(max_frames, max(2, np.ceil((t1 - t0) * fps) + 1)))
    return np.linspace(t0, t1, int(frames))


def from_result(result, times: np.ndarray) -> Replay:
    """The replay of a successful result at the given times."""
    configs = configs_at(result, result.path, times)
    robot_poses = matrices(np.asarray(result.robot.core().link_poses_xyzq(np.ascontiguousarray(configs))))
    bodies, poses = [], {}
    for i, b in robot_bodies(result.robot, "robot", "robot"):
        bodies.append(b)
        poses[b.name] = robot_poses[:, i]
    bodies.extend(static_bodies(result.scene))
    if result.obstacles is not None and len(result.obstacles.bodies):
        moving = result.obstacles._core.link_poses_at([float(x) for x in times])
        for k, ob in enumerate(result.obstacles.bodies):
            per_body = matrices(np.asarray([frame[k] for frame in moving]))
            for i, b in robot_bodies(ob.robot, ob.name, "moving"):
                bodies.append(b)
                poses[b.name] = per_body[:, i]
    paths = {"solution": path_polyline(result, result.path)}
    if result.original is not None:
        paths["original"] = path_polyline(result, result.original)
    scene = result.scene
    title = f"{scene.name}: {result.planner} {result.strategy}, {len(result.obstacles.bodies) if result.obstacles is not None else 0} moving obstacles"
    return Replay(
        scene.name, bool(scene.planar), np.asarray(scene.lower), np.asarray(scene.upper), bodies, np.asarray(times, dtype=np.float64), poses, paths, events(result), title, result.robot.base == "fixed"
    )
