"""An independent checker for sphere-modelled arms among primitives, sharing nothing with
morseplan: its own URDF reader (xml.etree), its own forward kinematics and interpolation (numpy,
vectorised over configurations), and exact sphere-to-primitive distances (boxes, spheres,
cylinders, capsules), read from the scene file's JSON directly. Moving obstacles are boxes whose
poses come from the result's trajectories, interpolated here.

A configuration collides when some sphere of the arm is within its radius of an obstacle (static,
or moving at that configuration's time) or of a sphere of another link of a self-collision pair.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np


def _floats(s: Optional[str], n: int, default: float = 0.0) -> np.ndarray:
    return np.array([float(x) for x in s.split()]) if s else np.full(n, default)


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], [-sp, cp * sr, cp * cr]])


def _origin(el) -> np.ndarray:
    m = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        m[:3, :3] = rpy_matrix(*_floats(o.get("rpy"), 3))
        m[:3, 3] = _floats(o.get("xyz"), 3)
    return m


@dataclass
class _Joint:
    name: str
    parent: str
    child: str
    type: str
    origin: np.ndarray
    axis: np.ndarray
    mimic: Optional[Tuple[str, float, float]]


class Arm:
    """A URDF arm whose collision geometry is spheres."""

    def __init__(self, urdf_path: str):
        root = ET.parse(urdf_path).getroot()
        self.links = [l.get("name") for l in root.findall("link")]
        self.spheres: Dict[str, List[Tuple[np.ndarray, float]]] = {}
        for l in root.findall("link"):
            for c in l.findall("collision"):
                s = c.find("geometry/sphere")
                if s is not None:
                    self.spheres.setdefault(l.get("name"), []).append((_origin(c)[:3, 3], float(s.get("radius"))))
        self.joints = []
        for j in root.findall("joint"):
            a = j.find("axis")
            m = j.find("mimic")
            mimic = None if m is None else (m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
            self.joints.append(
                _Joint(
                    j.get("name"),
                    j.find("parent").get("link"),
                    j.find("child").get("link"),
                    j.get("type"),
                    _origin(j),
                    _floats(a.get("xyz") if a is not None else None, 3, 0.0) if a is not None else np.array([1.0, 0, 0]),
                    mimic,
                )
            )
        self.dofs = [j.name for j in self.joints if j.type != "fixed" and j.mimic is None]

    def link_poses(self, q: np.ndarray) -> Dict[str, np.ndarray]:
        """World pose (N, 4, 4) of every link for configurations q (N, dof)."""
        q = np.atleast_2d(q)
        n = len(q)
        values = {name: q[:, k] for k, name in enumerate(self.dofs)}
        for j in self.joints:
            if j.type != "fixed" and j.mimic is not None:
                values[j.name] = j.mimic[1] * values[j.mimic[0]] + j.mimic[2]
        children = {j.child for j in self.joints}
        poses = {l: np.tile(np.eye(4), (n, 1, 1)) for l in self.links if l not in children}
        pending = list(self.joints)
        while pending:
            rest = []
            for j in pending:
                if j.parent not in poses:
                    rest.append(j)
                    continue
                motion = np.tile(np.eye(4), (n, 1, 1))
                if j.type in ("revolute", "continuous"):
                    k = j.axis / np.linalg.norm(j.axis)
                    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
                    v = values[j.name][:, None, None]
                    motion[:, :3, :3] = np.eye(3) + np.sin(v) * K + (1 - np.cos(v)) * (K @ K)
                elif j.type == "prismatic":
                    motion[:, :3, 3] = values[j.name][:, None] * (j.axis / np.linalg.norm(j.axis))
                poses[j.child] = poses[j.parent] @ j.origin @ motion
            pending = rest
        return poses

    def sphere_centres(self, q: np.ndarray) -> Tuple[np.ndarray, np.ndarray, List[str]]:
        """Centres (N, S, 3), radii (S,) and link name of each sphere."""
        poses = self.link_poses(q)
        centres, radii, owner = [], [], []
        for link, spheres in self.spheres.items():
            for c, r in spheres:
                centres.append(poses[link][:, :3, :3] @ c + poses[link][:, :3, 3])
                radii.append(r)
                owner.append(link)
        return np.stack(centres, axis=1), np.array(radii), owner


def _box_distance(p: np.ndarray, centre: np.ndarray, rot: np.ndarray, half: np.ndarray) -> np.ndarray:
    local = (p - centre) @ rot
    return np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=-1)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * ab - p, axis=-1)


class Obstacle:
    """A primitive of a morseplan scene file, read from its JSON."""

    def __init__(self, o: dict):
        self.kind = o["shape"]
        self.centre = np.asarray(o.get("xyz", [0, 0, 0]), dtype=float)
        self.rot = rpy_matrix(*np.radians(o.get("rpy_deg", [0, 0, 0])))
        self.o = o

    def distance(self, p: np.ndarray) -> np.ndarray:
        o = self.o
        if self.kind == "box":
            return _box_distance(p, self.centre, self.rot, np.asarray(o["size"]) / 2)
        if self.kind == "sphere":
            return np.maximum(np.linalg.norm(p - self.centre, axis=-1) - o["radius"], 0.0)
        axis = self.rot[:, 2] * o["length"] / 2
        if self.kind == "capsule":
            return np.maximum(_segment_distance(p, self.centre - axis, self.centre + axis) - o["radius"], 0.0)
        if self.kind == "cylinder":
            local = (p - self.centre) @ self.rot
            radial = np.maximum(np.linalg.norm(local[..., :2], axis=-1) - o["radius"], 0.0)
            axial = np.maximum(np.abs(local[..., 2]) - o["length"] / 2, 0.0)
            return np.hypot(radial, axial)
        raise ValueError(f"shape {self.kind} is not checked here")


def _wrap(d: np.ndarray) -> np.ndarray:
    return (d + math.pi) % (2 * math.pi) - math.pi


def densify(configs: np.ndarray, times: np.ndarray, resolution: float, factor: float, wait_step: float = math.inf) -> Tuple[np.ndarray, np.ndarray]:
    """Configurations along the joint-space segments, `factor` times finer than `resolution`
    (every joint changes by at most resolution / factor between two of them), with their times
    (linear along each segment: the robot moves each straight segment at constant speed). A
    segment that stays put (a wait: the waypoint repeated at a later time) is sampled every
    `wait_step` seconds, since the obstacles move meanwhile."""
    out, ts = [configs[:1]], [times[:1]]
    for a, b, ta, tb in zip(configs[:-1], configs[1:], times[:-1], times[1:]):
        n = max(1, int(math.ceil(np.max(np.abs(b - a)) / (resolution / factor))))
        if not np.any(b != a) and tb > ta and math.isfinite(wait_step):
            n = max(n, int(math.ceil((tb - ta) / wait_step)))
        f = np.arange(1, n + 1) / n
        out.append(a + f[:, None] * (b - a))
        ts.append(ta + f * (tb - ta))
    return np.vstack(out), np.concatenate(ts)


class Checker:
    """Collisions of an arm path with a scene file's primitives, its own self-collision pairs
    (given by link name) and moving boxes."""

    def __init__(self, urdf: str, scene_json: str, self_pairs: Sequence[Tuple[str, str]] = ()):
        self.arm = Arm(urdf)
        with open(scene_json) as fh:
            self.obstacles = [Obstacle(o) for o in json.load(fh)["obstacles"]]
        self.self_pairs = [tuple(p) for p in self_pairs]

    def colliding(self, q: np.ndarray, boxes: Sequence[Tuple[np.ndarray, np.ndarray, np.ndarray]] = ()) -> np.ndarray:
        """Per configuration (N,): does it collide? `boxes[i]` = (centres (N, 3), rotations
        (N, 3, 3), half extents (3,)) of moving box i at each configuration's time."""
        c, r, owner = self.arm.sphere_centres(q)
        hit = np.zeros(len(c), dtype=bool)
        for o in self.obstacles:
            hit |= np.any(o.distance(c) <= r, axis=1)
        for centres, rots, half in boxes:
            local = np.einsum("nsk,nkj->nsj", c - centres[:, None, :], rots)
            d = np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=-1)
            hit |= np.any(d <= r, axis=1)
        owner = np.asarray(owner)
        for a, b in self.self_pairs:
            ia, ib = np.flatnonzero(owner == a), np.flatnonzero(owner == b)
            if len(ia) and len(ib):
                d = np.linalg.norm(c[:, ia, None, :] - c[:, None, ib, :], axis=-1) - r[ia][:, None] - r[ib][None, :]
                hit |= np.any(d <= 0.0, axis=(1, 2))
        return hit


def moving_boxes(result: dict, size: Sequence[float], times: np.ndarray, body_configs_at) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Poses of the result's free-flying boxes (x, y, z, roll, pitch, yaw) at `times`
    (`body_configs_at`: the independent checker's interpolation, all times at once)."""
    out = []
    for ob in result["obstacles"]:
        qs = body_configs_at(np.asarray(ob["waypoints"]), np.asarray(ob["times"]), ob["repeat"], [False] * 3 + [True] * 3, np.asarray(times, dtype=float))
        rots = np.array([rpy_matrix(*x[3:6]) for x in qs])
        out.append((qs[:, :3], rots, np.asarray(size, dtype=float) / 2))
    return out
