"""An independent checker for returned paths. It shares nothing with the planner's collision,
kinematics or interpolation code: its own forward kinematics and interpolation in numpy, and
collision tests by python-fcl in 3D (primitives are solid, meshes are surfaces). For planar
scenes a body wholly inside a mesh obstacle is caught too: shapely tests whether the link's
origin lies inside the obstacle's footprint."""

from __future__ import annotations

import math
from typing import List, Optional, Sequence

import numpy as np


def wrap(d: np.ndarray) -> np.ndarray:
    return (d + math.pi) % (2 * math.pi) - math.pi


def wrapping_dofs(robot) -> List[bool]:
    """Which DOFs live on a circle, from the robot description (docs/conventions.md): base
    rotations and continuous joints. Revolute joints keep their limits and interpolate straight,
    even across more than pi."""
    base = {"fixed": [], "planar2": [False, False], "planar": [False, False, True], "free": [False] * 3 + [True] * 3}[robot.base]
    return base + [j.type == "continuous" for j in robot.joints if j.type != "fixed" and getattr(j, "mimic", None) is None]


def densify(configs: np.ndarray, angular: Sequence[bool], resolution: Sequence[float], factor: float = 2.0) -> np.ndarray:
    """Configurations along the straight segments between waypoints, at `factor` times the
    given resolution (angles the short way round)."""
    ang = np.asarray(angular, dtype=bool)
    res = np.asarray(resolution, dtype=float) / factor
    out = [configs[0]]
    for a, b in zip(configs[:-1], configs[1:]):
        d = b - a
        d[ang] = wrap(d[ang])
        n = max(1, int(math.ceil(np.max(np.abs(d) / res))))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * d)
    return np.vstack([np.atleast_2d(o) for o in out])


def rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis: Sequence[float], t: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def forward_kinematics(robot, q: np.ndarray) -> List[np.ndarray]:
    """World pose of each link (4x4), written from the robot description alone."""
    base = np.eye(4)
    if robot.base == "planar":
        base[:3, :3] = rot_z(q[2])
        base[:2, 3] = q[:2]
        k = 3
    elif robot.base == "planar2":
        base[:2, 3] = q[:2]
        k = 2
    elif robot.base == "free":
        base[:3, :3] = rot_rpy(q[3], q[4], q[5])
        base[:3, 3] = q[:3]
        k = 6
    else:
        k = 0
    poses: List = [None] * len(robot.links)
    poses[0] = robot.base_pose @ base
    values = {}
    for j in robot.joints:
        if j.type != "fixed" and getattr(j, "mimic", None) is None:
            values[j.name] = q[k]
            k += 1
    for j in robot.joints:
        # A mimic joint follows the joint it names: value = multiplier * followed + offset.
        if j.type != "fixed" and getattr(j, "mimic", None) is not None:
            followed, mult, off = j.mimic
            values[j.name] = mult * values[followed] + off
    pending = list(robot.joints)
    while pending:
        rest = []
        for j in pending:
            if poses[j.parent] is None:
                rest.append(j)
                continue
            m = np.eye(4)
            if j.type in ("revolute", "continuous"):
                m[:3, :3] = axis_angle(j.axis, values[j.name])
            elif j.type == "prismatic":
                m[:3, 3] = np.asarray(j.axis, dtype=float) / np.linalg.norm(j.axis) * values[j.name]
            poses[j.child] = poses[j.parent] @ j.origin @ m @ j.post
        pending = rest
    return poses


class Footprints:
    """Obstacle footprints of a planar scene as one shapely geometry (solid)."""

    def __init__(self, scene):
        import shapely
        from shapely.geometry import Polygon
        from shapely.ops import unary_union

        polys = []
        for _, m in scene.world_meshes():
            for tri in m.vertices[m.faces][:, :, :2]:
                p = Polygon(tri)
                if p.area > 1e-12:
                    polys.append(p)
        self.union = unary_union(polys)
        shapely.prepare(self.union)

    def contains(self, x: float, y: float) -> bool:
        from shapely.geometry import Point

        return bool(self.union.contains(Point(x, y)))


class FclChecker:
    """3D test with python-fcl: boxes, spheres and cylinders as FCL primitives (solid), meshes
    as BVH models (surfaces: scenes checked this way use primitive obstacles)."""

    def __init__(self, scene, robot):
        import fcl

        from morseplan.geometry import Box, Cylinder, Sphere, to_trimesh

        def geom(shape):
            if isinstance(shape, Box):
                return fcl.Box(*shape.size)
            if isinstance(shape, Sphere):
                return fcl.Sphere(shape.radius)
            if isinstance(shape, Cylinder):
                return fcl.Cylinder(shape.radius, shape.length)
            m = to_trimesh(shape)
            bvh = fcl.BVHModel()
            bvh.beginModel(len(m.vertices), len(m.faces))
            bvh.addSubModel(np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int32))
            bvh.endModel()
            return bvh

        self.fcl = fcl
        self.obstacles = []
        for o in scene.obstacles:
            for p in o.shapes:
                t = o.pose @ p.pose
                self.obstacles.append(fcl.CollisionObject(geom(p.shape), fcl.Transform(t[:3, :3], t[:3, 3])))
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.obstacles)
        self.manager.setup()
        self.robot = robot
        self.links = [[(geom(p.shape), p.pose) for p in link.geometry] for link in robot.links]
        self.footprints = Footprints(scene) if scene.planar else None
        # The robot's pieces as objects of a second broad-phase manager, moved to each
        # configuration and tested against the scene's in one call.
        self.pieces = [(k, fcl.CollisionObject(g, fcl.Transform()), local) for k, parts in enumerate(self.links) for g, local in parts]
        self.robot_manager = fcl.DynamicAABBTreeCollisionManager()
        self.robot_manager.registerObjects([o for _, o, _ in self.pieces])
        self.robot_manager.setup()

    def collides(self, q: np.ndarray) -> bool:
        fcl = self.fcl
        poses = forward_kinematics(self.robot, q)
        if self.footprints is not None:
            for pose, parts in zip(poses, self.links):
                if parts and self.footprints.contains(pose[0, 3], pose[1, 3]):
                    return True
        if not self.pieces:
            return False
        for k, obj, local in self.pieces:
            t = poses[k] @ local
            obj.setTransform(fcl.Transform(t[:3, :3], t[:3, 3]))
        self.robot_manager.update()
        data = fcl.CollisionData(request=fcl.CollisionRequest())
        self.manager.collide(self.robot_manager, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def collides_piecewise(self, q: np.ndarray) -> bool:
        """collides, one piece at a time (the reference for the broad-phase form)."""
        fcl = self.fcl
        for pose, parts in zip(forward_kinematics(self.robot, q), self.links):
            if self.footprints is not None and parts and self.footprints.contains(pose[0, 3], pose[1, 3]):
                return True
            for g, local in parts:
                t = pose @ local
                obj = fcl.CollisionObject(g, fcl.Transform(t[:3, :3], t[:3, 3]))
                data = fcl.CollisionData(request=fcl.CollisionRequest())
                self.manager.collide(obj, data, fcl.defaultCollisionCallback)
                if data.result.is_collision:
                    return True
        return False


def checker_for(scene, robot):
    return FclChecker(scene, robot)


def count_collisions(scene, robot, configs: np.ndarray, resolution: Sequence[float]) -> int:
    """Number of colliding configurations along the path, densified finer than `resolution`."""
    dense = densify(np.asarray(configs, dtype=float), wrapping_dofs(robot), resolution)
    chk = checker_for(scene, robot)
    return sum(1 for q in dense if chk.collides(q))


# ----------------------------------------------------------------------------- moving obstacles


def body_config_at(waypoints: np.ndarray, times: np.ndarray, repeat: str, angular: Sequence[bool], t: float) -> np.ndarray:
    """A moving body's configuration at time t, written from the format's definition."""
    w = np.asarray(waypoints, dtype=float)
    ts = np.asarray(times, dtype=float)
    t0, t1 = ts[0], ts[-1]
    span = t1 - t0
    if len(ts) == 1 or t <= t0:
        return w[0].copy()
    if repeat == "hold":
        lt = min(t, t1)
    elif repeat == "loop":
        lt = t0 + math.fmod(t - t0, span)
    else:  # pingpong
        u = math.fmod(t - t0, 2 * span)
        lt = t0 + (u if u <= span else 2 * span - u)
    k = min(max(int(np.searchsorted(ts, lt, side="right")) - 1, 0), len(ts) - 2)
    f = (lt - ts[k]) / (ts[k + 1] - ts[k])
    d = w[k + 1] - w[k]
    ang = np.asarray(angular, dtype=bool)
    d[ang] = wrap(d[ang])
    return w[k] + f * d


def rest_to_rest(d: np.ndarray, acceleration: Sequence[float], duration: float):
    """The rest-to-rest motion by displacement `d` taking `duration` seconds with each DOF's
    acceleration within `acceleration` (derived here, not taken from the core): the fraction
    accelerates at alpha = min_i a_i / |d_i| for a ramp time t_r with alpha t_r (T - t_r) = 1,
    cruises, and brakes alike. Returns (alpha, t_r, s) with s(tau) the fraction covered tau
    seconds after the start; (inf, 0, linear) when no limited DOF moves. ValueError when the
    duration is too short for the limits (T^2 < 4 / alpha)."""
    acc = np.asarray(acceleration, dtype=float)
    moving = np.abs(d) > 0
    alpha = float(np.min(acc[moving] / np.abs(d[moving]))) if moving.any() else math.inf
    T = float(duration)
    if not math.isfinite(alpha) or T <= 0:
        return alpha, 0.0, (lambda tau: min(max(tau / T, 0.0), 1.0) if T > 0 else 1.0)
    disc = T * T - 4.0 / alpha
    if disc < -1e-9 * T * T:
        raise ValueError(f"a motion of {T} s is too short for its acceleration limits (at least {2 / math.sqrt(alpha)} s)")
    # The small root of t_r^2 - T t_r + 1 / alpha = 0, in the form without cancellation.
    tr = 2.0 / (alpha * (T + math.sqrt(max(disc, 0.0))))

    def s(tau: float) -> float:
        tau = min(max(tau, 0.0), T)
        if tau <= tr:
            return 0.5 * alpha * tau * tau
        if tau <= T - tr:
            return alpha * tr * (tau - 0.5 * tr)
        return 1.0 - 0.5 * alpha * (T - tau) ** 2

    return alpha, tr, s


def time_at_fraction(s, duration: float, f: float) -> float:
    """The time at which a motion with fraction s(tau) (non-decreasing) reaches f, by bisection."""
    lo, hi = 0.0, float(duration)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if s(mid) < f:
            lo = mid
        else:
            hi = mid
    return hi


def timed_motion(configs: np.ndarray, arrive: np.ndarray, depart: np.ndarray, angular, resolution, factor: float = 2.0, wait_dt: float = 0.05, acceleration: Optional[Sequence[float]] = None):
    """The robot's configurations and their times, from the result's own timing: standing at
    waypoint k from arrive[k] to depart[k] (sampled every `wait_dt` seconds), then moving along
    the straight segment until arrive[k + 1], finer than the resolution: at constant speed, or
    rest to rest under `acceleration` (`rest_to_rest`)."""
    out, ts = [configs[0]], [arrive[0]]
    for k in range(len(configs)):
        n = int(math.ceil((depart[k] - arrive[k]) / wait_dt))
        for j in range(1, n + 1):
            out.append(configs[k])
            ts.append(arrive[k] + (depart[k] - arrive[k]) * j / n)
        if k + 1 == len(configs):
            break
        seg = densify(configs[k : k + 2], angular, resolution, factor)[1:]
        f = np.arange(1, len(seg) + 1) / len(seg)
        out.extend(seg)
        dur = arrive[k + 1] - depart[k]
        if acceleration is None:
            ts.extend(depart[k] + f * dur)
        else:
            d = configs[k + 1] - configs[k]
            ang = np.asarray(angular, dtype=bool)
            d[ang] = wrap(d[ang])
            _, _, s = rest_to_rest(d, acceleration, dur)
            ts.extend(depart[k] + np.array([time_at_fraction(s, dur, x) for x in f]))
    return np.vstack(out), np.asarray(ts)


def check_trace(trace: dict, result: dict, robot, bodies_robots: dict, factor: float = 2.0) -> int:
    """Number of colliding configurations of a result, checked with python-fcl against the
    trace's meshes. Robot and obstacle poses are recomputed here (own kinematics and own
    interpolation of the result's timed waypoints, waits included, and of the obstacle
    trajectories), finer than the planner's resolution; the static bodies are placed at the
    trace's poses."""
    import fcl

    def bvh(b):
        m = fcl.BVHModel()
        v = np.asarray(b["vertices"], dtype=float)
        f = np.asarray(b["faces"], dtype=np.int32)
        m.beginModel(len(v), len(f))
        m.addSubModel(v, f)
        m.endModel()
        return m

    def tf(pose7):
        x, y, z, qw, qx, qy, qz = pose7
        return fcl.Transform(np.array([qw, qx, qy, qz]), np.array([x, y, z]))

    def tf44(m):
        return fcl.Transform(m[:3, :3], m[:3, 3])

    by_name = {b["name"]: b for b in trace["bodies"]}
    statics = [fcl.CollisionObject(bvh(b), tf(b["pose"])) for b in trace["bodies"] if b["role"] == "static"]
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(statics)
    manager.setup()
    robot_geoms = {l.name: bvh(by_name[f"robot/{l.name}"]) for l in robot.links if f"robot/{l.name}" in by_name}
    radius = {name: float(np.max(np.linalg.norm(np.asarray(b["vertices"], dtype=float), axis=1))) for name, b in by_name.items()}
    moving = []
    for ob in result["obstacles"]:
        brobot = bodies_robots[ob["robot"]]
        geoms = {l.name: bvh(by_name[f"{ob['name']}/{l.name}"]) for l in brobot.links if f"{ob['name']}/{l.name}" in by_name}
        rigid = brobot.base in ("planar", "planar2", "free") and not brobot.joints and geoms
        reach_of = max(radius[f"{ob['name']}/{l.name}"] for l in brobot.links if l.name in geoms) if rigid else None
        moving.append((ob, brobot, geoms, reach_of))
    configs = np.asarray(result["path"]["configs"], dtype=float)
    res = trace["resolution"]
    ang = np.asarray(wrapping_dofs(robot))
    dense, times = timed_motion(configs, np.asarray(result["path"]["times"], dtype=float), np.asarray(result["path"].get("departures") or result["path"]["times"], dtype=float), ang, res, factor)
    body_configs = [body_configs_at(np.asarray(ob["waypoints"]), np.asarray(ob["times"]), ob["repeat"], wrapping_dofs(brobot), times) for ob, brobot, _, _ in moving]
    colliding = 0
    for f, q in enumerate(dense):
        rposes = forward_kinematics(robot, q)
        rlinks = [(i, l) for i, l in enumerate(robot.links) if l.name in robot_geoms]
        robj = [fcl.CollisionObject(robot_geoms[l.name], tf44(rposes[i])) for i, l in rlinks]
        rcentres = [(rposes[i][:3, 3], radius[f"robot/{l.name}"]) for i, l in rlinks]
        hit = False
        for o in robj:
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            manager.collide(o, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                hit = True
                break
        if not hit:
            for (ob, brobot, geoms, reach), bq_all in zip(moving, body_configs):
                bq = bq_all[f]
                # Cheap reject on the bodies' base positions before any kinematics.
                if reach is not None:
                    base = np.array([bq[0], bq[1], bq[2] if brobot.base == "free" else 0.0])
                    if all(np.linalg.norm(rc - base) > rr + reach for rc, rr in rcentres):
                        continue
                bposes = forward_kinematics(brobot, bq)
                for i, l in enumerate(brobot.links):
                    if l.name not in geoms:
                        continue
                    c, r = bposes[i][:3, 3], radius[f"{ob['name']}/{l.name}"]
                    near = [o for o, (rc, rr) in zip(robj, rcentres) if np.linalg.norm(rc - c) <= rr + r]
                    if not near:
                        continue  # bounding spheres apart: no contact possible
                    bo = fcl.CollisionObject(geoms[l.name], tf44(bposes[i]))
                    if any(fcl.collide(o, bo, fcl.CollisionRequest(), fcl.CollisionResult()) for o in near):
                        hit = True
                        break
                if hit:
                    break
        colliding += hit
    return colliding


# ----------------------------------------------------------------------------- re-check campaign


def _fcl_geom(shape):
    """An FCL geometry for a morseplan shape description (primitives solid, meshes surfaces)."""
    import fcl

    from morseplan.geometry import Box, Cylinder, Sphere, to_trimesh

    if isinstance(shape, Box):
        return fcl.Box(*shape.size)
    if isinstance(shape, Sphere):
        return fcl.Sphere(shape.radius)
    if isinstance(shape, Cylinder):
        return fcl.Cylinder(shape.radius, shape.length)
    m = to_trimesh(shape)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(m.vertices), len(m.faces))
    bvh.addSubModel(np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int32))
    bvh.endModel()
    return bvh


def _link_parts(robot):
    """Per link: [(fcl geometry, local pose, bounding radius about the link origin)]."""
    from morseplan.geometry import to_trimesh

    out = []
    for link in robot.links:
        parts = []
        for p in link.geometry:
            v = np.asarray(to_trimesh(p.shape).vertices, dtype=float)
            v = (p.pose[:3, :3] @ v.T).T + p.pose[:3, 3]
            parts.append((_fcl_geom(p.shape), p.pose, float(np.max(np.linalg.norm(v, axis=1)))))
        out.append(parts)
    return out


class SpaceTimeChecker:
    """Re-checks paths of one scene and robot, statically and among moving bodies, with its own
    kinematics, interpolation and timing (weighted metric, uniform speed) and python-fcl; the
    geometry is prepared once for many paths (the re-check campaign, benches/recheck.py)."""

    def __init__(self, scene, robot, weights: Sequence[float], resolution: Sequence[float], factor: float = 2.0):
        self.static = FclChecker(scene, robot)
        self.robot = robot
        self.weights = np.asarray(weights, dtype=float)
        self.resolution = list(resolution)
        self.factor = factor
        self.parts = _link_parts(robot)
        self._bodies: dict = {}

    def _dense(self, configs: np.ndarray):
        dense = densify(np.asarray(configs, dtype=float), wrapping_dofs(self.robot), self.resolution, self.factor)
        steps = np.diff(dense, axis=0)
        ang = np.asarray(wrapping_dofs(self.robot), dtype=bool)
        steps[:, ang] = wrap(steps[:, ang])
        arc = np.concatenate([[0.0], np.cumsum(np.sqrt(np.sum((self.weights * steps) ** 2, axis=1)))])
        return dense, arc

    def static_collisions(self, configs: np.ndarray) -> int:
        """Colliding configurations along the path (finer than the planner's resolution)."""
        dense, _ = self._dense(configs)
        return sum(1 for q in dense if self.static.collides(q))

    def _body_parts(self, robot):
        key = id(robot)
        if key not in self._bodies:
            self._bodies[key] = (robot, _link_parts(robot))
        return self._bodies[key][1]

    def moving_collisions(self, configs: np.ndarray, arrive: np.ndarray, depart: Optional[np.ndarray], bodies: Sequence[tuple], acceleration: Optional[Sequence[float]] = None) -> int:
        """Colliding configurations of the path among moving bodies, each (robot, waypoints,
        times, repeat), the robot at waypoint k from arrive[k] to depart[k] (waiting there) and
        moving straight to the next one until arrive[k + 1]; static collisions count too. A
        body is tested in detail only at the times its bounding sphere (about its base, of its
        largest reach) meets a robot link's bounding sphere (computed for all times at once)."""
        import fcl

        arrive = np.asarray(arrive, dtype=float)
        depart = arrive if depart is None else np.asarray(depart, dtype=float)
        dense, times = timed_motion(np.asarray(configs, dtype=float), arrive, depart, wrapping_dofs(self.robot), self.resolution, self.factor, acceleration=acceleration)
        hit = np.array([self.static.collides(q) for q in dense], dtype=bool)
        rposes = [forward_kinematics(self.robot, q) for q in dense]
        link_radius = np.array([max((rad for _, _, rad in parts), default=-np.inf) for parts in self.parts])
        centres = np.array([[pose[:3, 3] for pose in poses] for poses in rposes])  # T x L x 3
        for brobot, w, ts, rep in bodies:
            bparts = self._body_parts(brobot)
            bq_all = body_configs_at(np.asarray(w, dtype=float), np.asarray(ts, dtype=float), rep, wrapping_dofs(brobot), times)
            near = np.linalg.norm(centres - base_origins(brobot, bq_all)[:, None, :], axis=2) <= link_radius[None, :] + reach(brobot, bparts)
            for f in np.nonzero(near.any(axis=1) & ~hit)[0]:
                hit[f] = self._body_hits(fcl, rposes[f], forward_kinematics(brobot, bq_all[f]), bparts)
        return int(hit.sum())

    def _body_hits(self, fcl, rposes, bposes, bparts) -> bool:
        robot_parts = [(g, pose @ local, rad, pose[:3, 3]) for pose, parts in zip(rposes, self.parts) for g, local, rad in parts]
        for bpose, parts in zip(bposes, bparts):
            for bg, blocal, brad in parts:
                bt = bpose @ blocal
                for rg, rt, rrad, rc in robot_parts:
                    # Bounding spheres about the link origins apart: no contact possible.
                    if np.linalg.norm(rc - bpose[:3, 3]) > rrad + brad:
                        continue
                    a = fcl.CollisionObject(rg, fcl.Transform(rt[:3, :3], rt[:3, 3]))
                    b = fcl.CollisionObject(bg, fcl.Transform(bt[:3, :3], bt[:3, 3]))
                    if fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()):
                        return True
        return False


def body_configs_at(waypoints: np.ndarray, times: np.ndarray, repeat: str, wrapping: Sequence[bool], t: np.ndarray) -> np.ndarray:
    """`body_config_at` for many times at once (same definition, vectorised)."""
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


def base_origins(robot, q: np.ndarray) -> np.ndarray:
    """World position of the root link's origin for each configuration (n x 3)."""
    p = np.zeros((len(q), 3))
    if robot.base in ("planar", "planar2"):
        p[:, :2] = q[:, :2]
    elif robot.base == "free":
        p = q[:, :3].copy()
    bp = robot.base_pose
    return p @ bp[:3, :3].T + bp[:3, 3]


def reach(robot, parts) -> float:
    """An upper bound on the distance from the root link's origin to any point of the robot,
    whatever its joints: translations along the tree plus each link's bounding radius."""
    bound = {0: 0.0}
    pending = list(robot.joints)
    while pending:
        rest = []
        for j in pending:
            if j.parent not in bound:
                rest.append(j)
                continue
            extra = max(abs(j.lower), abs(j.upper)) * float(np.linalg.norm(j.axis)) if j.type == "prismatic" else 0.0
            bound[j.child] = bound[j.parent] + float(np.linalg.norm(j.origin[:3, 3]) + np.linalg.norm(j.post[:3, 3])) + extra
        if len(rest) == len(pending):
            break
        pending = rest
    return max((bound.get(i, 0.0) + max((rad for _, _, rad in p), default=0.0) for i, p in enumerate(parts)), default=0.0)
