"""An exact mesh checker for URDF arms, independent of morseplan's collision and kinematics code:
yourdfpy parses the URDF, loads the collision meshes (trimesh, as shipped: no hulls, no
simplification) and does the forward kinematics; python-fcl tests the triangles (BVHModel) and
the URDF's primitives and the scene's boxes, spheres and cylinders (fcl primitives, solid).

    python benches/exact_mesh.py [--arm ur5] [--n 200]      # self-test on one arm

Geometry per link mirrors ``morseplan.Robot.from_urdf``: a link's ``<collision>`` elements,
its ``<visual>`` elements when it has no collision element.

Self-collision pairs mirror morseplan's default rule (rust/morseplan-core/src/robot/model.rs,
``default_self_pairs``), restated here from its definition:

* links joined by fixed joints form one rigid group (the group of a fixed joint's child is its
  parent's group);
* a pair (a, b) of links is skipped when both are in one group, when b is a's parent link
  (through any joint) or a is b's, or when b is in the group of a's parent link (or a in the
  group of b's parent link);
* a pair is skipped when either link has no geometry, and when the SRDF names it in a
  ``<disable_collisions link1= link2=>`` element (parsed here with ElementTree);
* every other pair of links is tested.

Configurations are morseplan's (DOF order = the URDF's movable, non-mimic joints in file order,
``Robot.dof_names``); they are handed to yourdfpy by joint name and mimic joints follow as
yourdfpy computes them.

Limits of exactness: fcl tests the surfaces of BVH models only. Meshes as shipped are often not
watertight, and a mesh wholly inside another mesh (link inside link) is not seen. Scene boxes,
spheres and cylinders are solid fcl primitives, so a link wholly inside an obstacle *is* seen;
only mesh-inside-mesh (self-collision of one link swallowed by another) is at stake.
"""

from __future__ import annotations

import argparse
import os
import time
import xml.etree.ElementTree as ET
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np


def srdf_disabled_pairs(path: Optional[str]) -> List[Tuple[str, str]]:
    """The ``disable_collisions`` (link1, link2) pairs of a MoveIt SRDF."""
    if path is None:
        return []
    root = ET.parse(path).getroot()
    return [(el.get("link1", ""), el.get("link2", "")) for el in root.iter("disable_collisions")]


def self_pairs(links: Sequence[str], joints: Sequence[Tuple[str, str, str]], has_geometry: Dict[str, bool], disabled: Sequence[Tuple[str, str]]) -> List[Tuple[str, str]]:
    """Link pairs tested for self-collision (the rule in the module docstring). ``joints``:
    (type, parent link, child link) in any order; ``links`` in the order pairs are listed."""
    group = {n: n for n in links}
    parent = {}
    for _, p, c in joints:
        parent[c] = p
    # Fixed-joint groups: walk the tree from the root so that parents are grouped first.
    children: Dict[str, List[Tuple[str, str]]] = {}
    for t, p, c in joints:
        children.setdefault(p, []).append((t, c))
    roots = [n for n in links if n not in parent]
    stack = list(roots)
    while stack:
        p = stack.pop()
        for t, c in children.get(p, []):
            if t == "fixed":
                group[c] = group[p]
            stack.append(c)
    off = {frozenset(p) for p in disabled}

    def adjacent(a: str, b: str) -> bool:
        pa, pb = parent.get(a), parent.get(b)
        return pa == b or pb == a or group[a] == group[b] or (pa is not None and group[pa] == group[b]) or (pb is not None and group[pb] == group[a])

    out = []
    for i, a in enumerate(links):
        for b in links[i + 1 :]:
            if not (has_geometry[a] and has_geometry[b]) or adjacent(a, b) or frozenset((a, b)) in off:
                continue
            out.append((a, b))
    return out


def _fcl_primitive_or_mesh(fcl, geom):
    """An fcl geometry for a trimesh geometry of yourdfpy's scene: trimesh primitives (URDF box,
    sphere, cylinder) as fcl primitives, meshes as BVH models of their triangles."""
    import trimesh

    if isinstance(geom, trimesh.primitives.Box):
        return fcl.Box(*[float(x) for x in geom.primitive.extents]), np.asarray(geom.primitive.transform, dtype=float)
    if isinstance(geom, trimesh.primitives.Sphere):
        t = np.eye(4)
        t[:3, 3] = geom.primitive.center
        return fcl.Sphere(float(geom.primitive.radius)), t
    if isinstance(geom, trimesh.primitives.Cylinder):
        return fcl.Cylinder(float(geom.primitive.radius), float(geom.primitive.height)), np.asarray(geom.primitive.transform, dtype=float)
    v = np.asarray(geom.vertices, dtype=np.float64)
    f = np.asarray(geom.faces, dtype=np.int32)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(v), len(f))
    bvh.addSubModel(v, f)
    bvh.endModel()
    return bvh, np.eye(4)


def scene_objects(fcl, scene) -> list:
    """fcl objects (solid primitives; meshes as BVH surfaces) for a morseplan Scene's obstacles,
    placed from the scene description (obstacle pose @ shape pose)."""
    from morseplan.geometry import Box, Cylinder, Sphere

    out = []
    for o in scene.obstacles:
        for p in o.shapes:
            s = p.shape
            if isinstance(s, Box):
                g = fcl.Box(*[float(x) for x in s.size])
            elif isinstance(s, Sphere):
                g = fcl.Sphere(float(s.radius))
            elif isinstance(s, Cylinder):
                g = fcl.Cylinder(float(s.radius), float(s.length))
            else:
                v = np.asarray(s.vertices, dtype=np.float64)
                f = np.asarray(s.faces, dtype=np.int32)
                g = fcl.BVHModel()
                g.beginModel(len(v), len(f))
                g.addSubModel(v, f)
                g.endModel()
            t = np.asarray(o.pose, dtype=float) @ np.asarray(p.pose, dtype=float)
            out.append(fcl.CollisionObject(g, fcl.Transform(t[:3, :3], t[:3, 3])))
    return out


class ExactMeshChecker:
    """Collision test of a URDF arm (fixed base at ``base_pose``) against a morseplan Scene and
    itself, with yourdfpy kinematics and python-fcl on the meshes as shipped."""

    def __init__(self, urdf: str, srdf: Optional[str] = None, scene=None, dof_names: Optional[Sequence[str]] = None, base_pose: Optional[np.ndarray] = None):
        import fcl
        import yourdfpy

        self.fcl = fcl
        self.urdf = yourdfpy.URDF.load(urdf, build_scene_graph=False, load_meshes=False, build_collision_scene_graph=True, load_collision_meshes=True)
        model = self.urdf.robot
        self.dof_names = list(dof_names) if dof_names is not None else list(self.urdf.actuated_joint_names)
        missing = set(self.dof_names) ^ set(self.urdf.actuated_joint_names)
        if missing:
            raise ValueError(f"DOF names and yourdfpy's actuated joints differ: {sorted(missing)}")
        self.base_pose = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
        self.base = self.urdf.base_link
        # Geometry per link: collision elements, else visual ones (morseplan's rule).
        visual_links = [l.name for l in model.links if not l.collisions and l.visuals]
        self.visual_fallback = visual_links
        vis = None
        if visual_links:
            vis = yourdfpy.URDF.load(urdf, build_scene_graph=True, load_meshes=True, build_collision_scene_graph=False, load_collision_meshes=False)
        self.parts: Dict[str, list] = {l.name: [] for l in model.links}
        for source, collision in ((self.urdf, True), (vis, False)):
            if source is None:
                continue
            sc = source.collision_scene if collision else source.scene
            g = sc.graph
            for node in g.nodes_geometry:
                t_world, gname = g.get(node)
                link = g.transforms.parents.get(node)
                while link is not None and link not in self.parts:
                    link = g.transforms.parents.get(link)
                if link is None or (collision and link in visual_links) or (not collision and link not in visual_links):
                    continue
                t_link = source.get_transform(link, collision_geometry=collision)
                local = np.linalg.inv(t_link) @ t_world
                geom, inner = _fcl_primitive_or_mesh(fcl, sc.geometry[gname])
                self.parts[link].append((fcl.CollisionObject(geom, fcl.Transform()), local @ inner))
        self.links = [l.name for l in model.links]
        has = {n: bool(self.parts[n]) for n in self.links}
        self.num_triangles = sum(len(sc_g.faces) for sc_g in self.urdf.collision_scene.geometry.values() if hasattr(sc_g, "faces"))
        self.pairs = self_pairs(self.links, [(j.type, j.parent, j.child) for j in model.joints], has, srdf_disabled_pairs(srdf))
        self.env = scene_objects(fcl, scene) if scene is not None else []
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        if self.env:
            self.manager.registerObjects(self.env)
            self.manager.setup()
        self.moving: list = []

    # -- kinematics (yourdfpy)
    def place(self, q: Sequence[float]) -> None:
        """Put every link's geometry at configuration q (morseplan's DOF order)."""
        self.urdf.update_cfg({n: float(x) for n, x in zip(self.dof_names, q)})
        for link, parts in self.parts.items():
            if not parts:
                continue
            t = self.base_pose @ self.urdf.get_transform(link, collision_geometry=True)
            for obj, local in parts:
                m = t @ local
                obj.setTransform(self.fcl.Transform(m[:3, :3], m[:3, 3]))

    def link_objects(self):
        return [obj for parts in self.parts.values() for obj, _ in parts]

    # -- tests
    def _pair(self, a, b) -> bool:
        fcl = self.fcl
        return fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    def self_collides(self) -> bool:
        for a, b in self.pairs:
            for oa, _ in self.parts[a]:
                for ob, _ in self.parts[b]:
                    if self._pair(oa, ob):
                        return True
        return False

    def env_collides(self) -> bool:
        if not self.env:
            return False
        fcl = self.fcl
        for obj in self.link_objects():
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            self.manager.collide(obj, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return True
        return False

    def collides(self, q: Sequence[float]) -> bool:
        """Does the arm at q touch the scene or itself?"""
        self.place(q)
        return self.env_collides() or self.self_collides()

    def collides_with(self, objects: Sequence) -> bool:
        """Does the arm, as last placed, touch any of these fcl objects (e.g. moving cubes)?"""
        return any(self._pair(o, r) for o in objects for r in self.link_objects())


# ----------------------------------------------------------------------------- moving cubes


def wrap(d: np.ndarray) -> np.ndarray:
    return (d + np.pi) % (2 * np.pi) - np.pi


def body_configs_at(waypoints: np.ndarray, times: np.ndarray, repeat: str, wrapping: Sequence[bool], t: np.ndarray) -> np.ndarray:
    """A moving body's configurations at times t: piecewise linear in its timed waypoints
    (angles the short way round), then held, looped or played back and forth (``repeat``), as
    docs/result-format.md defines them (the same definition as tests/independent.py)."""
    w, ts, t = np.asarray(waypoints, dtype=float), np.asarray(times, dtype=float), np.asarray(t, dtype=float)
    if len(ts) == 1:
        return np.repeat(w[:1], len(t), axis=0)
    t0, t1 = ts[0], ts[-1]
    span = t1 - t0
    if repeat == "hold":
        lt = np.minimum(t, t1)
    elif repeat == "loop":
        lt = t0 + np.fmod(np.maximum(t - t0, 0.0), span)
    else:  # pingpong
        u = np.fmod(np.maximum(t - t0, 0.0), 2 * span)
        lt = t0 + np.where(u <= span, u, 2 * span - u)
    lt = np.where(t <= t0, t0, lt)
    k = np.clip(np.searchsorted(ts, lt, side="right") - 1, 0, len(ts) - 2)
    f = (lt - ts[k]) / (ts[k + 1] - ts[k])
    d = w[k + 1] - w[k]
    ang = np.asarray(wrapping, dtype=bool)
    d[:, ang] = wrap(d[:, ang])
    out = w[k] + f[:, None] * d
    out[t <= t0] = w[0]
    return out


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """Rotation of a free body's (roll, pitch, yaw): Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def timed_motion(configs: np.ndarray, arrive: np.ndarray, depart: np.ndarray, wrapping: Sequence[bool], step: Sequence[float], wait_dt: float = 0.05):
    """The robot's configurations and times along a timed path: standing at waypoint k from
    arrive[k] to depart[k] (every ``wait_dt`` s), then straight to waypoint k + 1 at constant
    speed until arrive[k + 1], with no DOF moving more than ``step`` between samples."""
    ang = np.asarray(wrapping, dtype=bool)
    step = np.asarray(step, dtype=float)
    out, ts = [configs[0]], [arrive[0]]
    for k in range(len(configs)):
        n = int(np.ceil((depart[k] - arrive[k]) / wait_dt))
        for j in range(1, n + 1):
            out.append(configs[k])
            ts.append(arrive[k] + (depart[k] - arrive[k]) * j / n)
        if k + 1 == len(configs):
            break
        d = configs[k + 1] - configs[k]
        d[ang] = wrap(d[ang])
        m = max(1, int(np.ceil(np.max(np.abs(d) / step))))
        for j in range(1, m + 1):
            out.append(configs[k] + d * j / m)
            ts.append(depart[k] + (arrive[k + 1] - depart[k]) * j / m)
    return np.vstack(out), np.asarray(ts)


def recheck_path(checker: ExactMeshChecker, configs, arrive, depart, wrapping, step, cubes: Sequence[Tuple[np.ndarray, np.ndarray, np.ndarray, str]]) -> Tuple[int, int]:
    """(colliding, checked) configurations of a timed path among moving free boxes, each cube
    (size (3,), waypoints (n, 6), times (n,), repeat); static scene and self-collisions count
    too. Cubes are placed at the same times as the robot."""
    fcl = checker.fcl
    dense, times = timed_motion(np.asarray(configs, dtype=float), np.asarray(arrive, dtype=float), np.asarray(depart, dtype=float), wrapping, step)
    objs = [fcl.CollisionObject(fcl.Box(*[float(s) for s in size]), fcl.Transform()) for size, _, _, _ in cubes]
    poses = [body_configs_at(w, ts, rep, [False] * 3 + [True] * 3, times) for _, w, ts, rep in cubes]
    bad = 0
    for f, q in enumerate(dense):
        hit = checker.collides(q)
        if not hit and objs:
            for o, p in zip(objs, poses):
                o.setTransform(fcl.Transform(rpy_matrix(*p[f, 3:6]), p[f, :3]))
            hit = checker.collides_with(objs)
        bad += bool(hit)
    return bad, len(dense)


def main() -> None:
    import morseplan as mp
    from robots import ARMS, arm_files, cell_for

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", default="ur5", choices=sorted(ARMS))
    ap.add_argument("--n", type=int, default=200)
    args = ap.parse_args()
    urdf, srdf = arm_files(args.arm)
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    scene, _ = cell_for(robot)
    chk = ExactMeshChecker(urdf, srdf, scene, robot.dof_names)
    core_pairs = {frozenset((robot.links[a].name, robot.links[b].name)) for a, b in robot.core().self_collision_pairs}
    mine = {frozenset(p) for p in chk.pairs}
    print(
        f"{args.arm}: {os.path.basename(urdf)}, {len(chk.links)} links, {chk.num_triangles} collision triangles, {len(chk.pairs)} self-collision pairs (morseplan's: {len(core_pairs)}, {'same' if mine == core_pairs else 'DIFFERENT'}), visual fallback {chk.visual_fallback or 'none'}"
    )
    # Kinematics cross-check: link origins against morseplan's (a self-test, not used later).
    rng = np.random.default_rng(0)
    lo = np.array([j.lower for j in robot.joints if j.is_dof])
    hi = np.array([j.upper for j in robot.joints if j.is_dof])
    worst = 0.0
    for _ in range(20):
        q = lo + rng.random(len(lo)) * (hi - lo)
        chk.urdf.update_cfg({n: float(x) for n, x in zip(chk.dof_names, q)})
        poses = robot.link_poses(q)
        for k, link in enumerate(robot.links):
            worst = max(worst, float(np.max(np.abs(poses[k] - chk.urdf.get_transform(link.name, collision_geometry=True)))))
    print(f"  forward kinematics vs morseplan's link poses: max |difference| {worst:.2e} over 20 configurations")
    qs = lo + rng.random((args.n, len(lo))) * (hi - lo)
    t = time.perf_counter()
    hits = [chk.collides(q) for q in qs]
    dt = (time.perf_counter() - t) / args.n
    print(f"  {args.n} uniform configurations: {sum(hits)} colliding; {1e3 * dt:.2f} ms per configuration")


if __name__ == "__main__":
    main()
