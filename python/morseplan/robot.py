"""Robots: a tree of links carried by a base (fixed, planar or free-flying).

DOF order: base DOFs first (planar: x, y, theta; free: x, y, z, roll, pitch, yaw), then one DOF
per movable joint in the order of ``joints``. Angles are radians. See docs/conventions.md.
"""

from __future__ import annotations

import math
import os
import posixpath
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _core, pmpl
from . import srdf as _srdf
from ._validate import INPUT_LIMITS, as_float, as_int, as_path, as_vector, check_input_file, check_name
from .errors import QueryError, RobotError, field_error
from .geometry import Box, Capsule, Cylinder, Mesh, Placed, Shape, Sphere, as_pose, mesh_arrays, primitive_args, to_trimesh

#: Base kinds and their DOF (canonical names; the core also accepts the aliases in
#: BASE_ALIASES, PMPL's among them).
BASES: Dict[str, int] = dict(_core.BASES)
BASE_ALIASES: Dict[str, str] = dict(_core.BASE_ALIASES)
JOINT_TYPES: Tuple[str, ...] = tuple(_core.JOINT_TYPES)


@dataclass(eq=False)
class Link:
    name: str
    geometry: List[Placed] = field(default_factory=list)


@dataclass(eq=False)
class Joint:
    """child pose = parent pose @ origin @ motion(q) @ post; motion about/along ``axis``.

    A ``fixed`` joint has no axis (whatever ``axis`` holds is ignored). ``mimic`` = (name of the
    joint followed, multiplier, offset): the joint's value is multiplier * value + offset and it
    adds no DOF (URDF ``<mimic>``); its own limits narrow the followed joint's range in the
    configuration space (every configuration keeps it within them), and limits that leave no
    value are a RobotError. ``velocity``: the joint's speed limit (rad/s or units/s; None or
    inf: none), kept by every timed plan (``Robot.velocity_limits``, docs/conventions.md); a
    mimic's limits the joint it follows to velocity / |multiplier|."""

    name: str
    parent: int
    child: int
    type: str
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    axis: Tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = -math.pi
    upper: float = math.pi
    post: np.ndarray = field(default_factory=lambda: np.eye(4))
    mimic: Optional[Tuple[str, float, float]] = None
    velocity: Optional[float] = None
    #: A movable joint held at one value (``Robot.from_urdf(group=, locked=)``), made fixed:
    #: self-collision still checks the links beyond it against the links before it, as with
    #: the joint free (a weld, an ordinary fixed joint, makes its links adjacent).
    locked: bool = False

    @property
    def is_dof(self) -> bool:
        """Does the joint add a DOF (movable and not a mimic)?"""
        return self.type != "fixed" and self.mimic is None


def model_cache_dir() -> Optional[str]:
    """The folder where convex pieces of meshes and sphere covers are kept between sessions
    (keyed by the mesh's content and the model's parameters; a robot loaded again reads them
    back instead of computing them), or None when the cache is off. Set before import:
    ``MORSEPLAN_CACHE_DIR`` (empty or "off": no cache), else ``$XDG_CACHE_HOME/morseplan``,
    else ``~/.cache/morseplan``. The cache changes load times only: a model read back is the
    one computed, bit for bit (docs/decisions.md, "Model cache")."""
    return _core.model_cache_dir()


class Robot:
    def __init__(
        self,
        name: str,
        base: str,
        links: Sequence[Link],
        joints: Sequence[Joint] = (),
        *,
        base_pose: object = None,
        ignore_pairs: Sequence[Tuple[int, int]] = (),
        mesh_tolerance: Optional[float] = None,
    ) -> None:
        """``mesh_tolerance``: None tests non-convex meshes exactly (slow); a length makes each
        such mesh convex pieces reaching at most about that far past it (its hull, else a
        convex decomposition): conservative, and fast (see ``collision_model``)."""
        self.name = name
        self.mesh_tolerance = None if mesh_tolerance is None else as_float("mesh_tolerance", mesh_tolerance, cls=RobotError)
        # The core's parser decides (aliases included); the robot keeps the canonical name.
        self.base = check_name("base", base, "base", RobotError)
        self.base_pose = as_pose(base_pose, "base_pose", RobotError)
        self.links = list(links)
        self.joints = list(joints)
        if len(self.links) > INPUT_LIMITS["max_links"]:
            raise field_error(RobotError, "links", len(self.links), _too_many_links(len(self.links)))
        self.ignore_pairs: List[Tuple[int, int]] = _index_pairs(ignore_pairs, len(self.links))
        for j in self.joints:
            j.type = check_name("joint", j.type, f"joint '{j.name}'.type", RobotError)
            for role in ("parent", "child"):
                # A link index: -1 or 2**64 reached the core as an OverflowError.
                if not self.links:
                    raise field_error(RobotError, f"joint '{j.name}'.{role}", getattr(j, role), "the robot has no links")
                as_int(f"joint '{j.name}'.{role}", getattr(j, role), lo=0, hi=len(self.links) - 1, cls=RobotError)
            if j.velocity is not None and (isinstance(j.velocity, bool) or not isinstance(j.velocity, (int, float, np.integer, np.floating)) or not float(j.velocity) > 0):
                raise field_error(RobotError, f"joint '{j.name}'.velocity", j.velocity, "must be a number > 0 (inf or None: no limit)")
        self._core: Optional[_core.RobotCore] = None
        #: None for the robot as described; for an approximation of it (``spherized``), what
        #: was approximated and how far the approximation reaches past the original.
        self.approximation: Optional[Dict[str, object]] = None
        #: The SRDF planning group planned for (``from_urdf(group=)``), or None.
        self.group: Optional[str] = None
        #: Joints held fixed by ``from_urdf(group=, locked=, group_state=)``: name -> value.
        self.locked: Dict[str, float] = {}

    # -- structure
    @property
    def dof(self) -> int:
        return BASES[self.base] + sum(1 for j in self.joints if j.is_dof)

    @property
    def dof_names(self) -> List[str]:
        base = {"fixed": [], "planar2": ["x", "y"], "planar": ["x", "y", "theta"], "free": ["x", "y", "z", "roll", "pitch", "yaw"]}[self.base]
        return base + [j.name for j in self.joints if j.is_dof]

    @property
    def angular_dofs(self) -> List[bool]:
        base = {"fixed": [], "planar2": [False, False], "planar": [False, False, True], "free": [False] * 3 + [True] * 3}[self.base]
        return base + [j.type in ("revolute", "continuous") for j in self.joints if j.is_dof]

    @property
    def velocity_limits(self) -> np.ndarray:
        """The speed limit of each DOF (rad/s for angles, units/s otherwise; inf where there is
        none: base DOFs, joints without ``velocity``). A mimic joint with multiplier m and its
        own limit v limits the joint it follows (through any chain of mimics) to v / |m|."""
        lim = np.full(self.dof, np.inf)
        base = BASES[self.base]
        dof_of = {j.name: base + k for k, j in enumerate(j for j in self.joints if j.is_dof)}
        by_name = {j.name: j for j in self.joints}
        for j in self.joints:
            if j.type == "fixed" or j.velocity is None:
                continue
            v, cur, seen = float(j.velocity), j, set()
            while cur.mimic is not None and cur.name not in seen:  # follow mimics to a DOF
                seen.add(cur.name)
                m = abs(float(cur.mimic[1]))
                v = v / m if m > 0 else math.inf  # a mimic with multiplier 0 does not move
                nxt = by_name.get(cur.mimic[0])
                if nxt is None:
                    break
                cur = nxt
            k = dof_of.get(cur.name)
            if k is not None:
                lim[k] = min(lim[k], v)
        return lim

    @property
    def is_planar(self) -> bool:
        return self.base in ("planar", "planar2") and not self.joints

    def core(self) -> _core.RobotCore:
        if self._core is None:
            b = _core.RobotBuilder(self.name, self.base, self.base_pose)
            for link in self.links:
                idx = b.add_link(link.name)
                for p in link.geometry:
                    pose = as_pose(p.pose, f"link '{link.name}'.pose", RobotError)
                    if isinstance(p.shape, Mesh):
                        v, f = mesh_arrays(p.shape, f"link '{link.name}'.mesh", RobotError)
                        b.add_mesh(idx, v, f, pose, self.mesh_tolerance)
                    else:
                        kind, dims = primitive_args(p.shape)
                        b.add_primitive(idx, kind, dims, pose)
            for j in self.joints:
                mimic = None if j.mimic is None or j.type == "fixed" else (str(j.mimic[0]), float(j.mimic[1]), float(j.mimic[2]))
                b.add_joint(
                    j.name,
                    int(j.parent),
                    int(j.child),
                    j.type,
                    as_pose(j.origin, f"joint '{j.name}'.origin", RobotError),
                    [float(x) for x in j.axis],
                    as_pose(j.post, f"joint '{j.name}'.post", RobotError),
                    float(j.lower),
                    float(j.upper),
                    mimic,
                    bool(j.locked),
                )
            for a, c in self.ignore_pairs:
                b.ignore_pair(int(a), int(c))
            self._core = b.build()
        return self._core

    @property
    def collision_model(self) -> List[Dict[str, object]]:
        """Per link, how it is checked: ``pieces`` (kinds of its solid pieces), ``model_excess``
        (how far at most the pieces reach past the meshes given: 0 for exact geometry, up to
        about ``mesh_tolerance`` for meshes made convex), and its fast model: ``cover_spheres``
        spheres containing the pieces, reaching at most ``cover_excess`` past them (fitted to
        ``cover_tolerance``). The spheres are tested first and the pieces decide wherever the
        spheres are not clear, so a configuration is valid exactly when the pieces say so."""
        out = []
        for link, (kinds, n, excess, tol, model_excess) in zip(self.links, self.core().collision_model()):
            out.append({"link": link.name, "pieces": list(kinds), "model_excess": float(model_excess), "cover_spheres": int(n), "cover_excess": float(excess), "cover_tolerance": float(tol)})
        return out

    def fingerprint(self) -> int:
        """64-bit fingerprint of the robot's geometry, joints, limits and self-collision pairs
        (names aside): a saved roadmap is accepted only for a robot with the same one."""
        return self.core().fingerprint()

    def link_poses(self, q: npt.ArrayLike) -> np.ndarray:
        """World pose (4x4) of every link at configuration q."""
        qv = as_vector("q", q, self.dof)
        if not all(math.isfinite(x) for x in qv):
            raise field_error(QueryError, "q", qv, "must be finite numbers")
        return np.array(self.core().link_poses(qv))

    def link_meshes(self) -> List[List[Any]]:
        """Triangle meshes of each link's geometry, in the link frame."""
        out = []
        for link in self.links:
            ms = []
            for p in link.geometry:
                m = to_trimesh(p.shape)
                m.apply_transform(p.pose)
                ms.append(m)
            out.append(ms)
        return out

    def simplified(self) -> Robot:
        """A copy whose every link is the convex hull of its geometry: conservative (anything
        that misses the hull misses the link) and much faster to check for detailed meshes, at
        the price of closing narrow gaps. Opt-in; never applied silently."""
        links = []
        for link, meshes in zip(self.links, self.link_meshes()):
            if not meshes:
                links.append(Link(link.name, []))
                continue
            pts = np.concatenate([m.vertices for m in meshes])
            v, f = _core.convex_hull(np.ascontiguousarray(pts, dtype=np.float64))
            links.append(Link(link.name, [Placed(Mesh(np.asarray(v), np.asarray(f, dtype=np.int64)))]))
        return self._copy_selection(Robot(f"{self.name} (convex hulls)", self.base, links, self.joints, base_pose=self.base_pose, ignore_pairs=self.ignore_pairs))

    def inflated(self, margin: float) -> "Robot":
        """A copy whose every primitive grows by ``margin`` (scene units) on every side: boxes
        by 2 x margin per axis, spheres, cylinders and capsules by margin in radius (cylinders
        by 2 x margin in length). Each grown shape contains every point within `margin` of the
        original (a box's and a cylinder's corners reach a little further). What a tracker
        predicts a body as when its position is known to within `margin`. Meshes are refused
        (RobotError; use ``spherized`` or ``simplified`` first)."""
        m = as_float("margin", margin, positive=False, cls=RobotError)
        if m < 0:
            raise field_error(RobotError, "margin", margin, "must be a finite number >= 0")
        links = [Link(link.name, [Placed(_grown(p.shape, m, link.name), p.pose.copy()) for p in link.geometry]) for link in self.links]
        return self._copy_selection(Robot(f"{self.name} (+{m:g})", self.base, links, self.joints, base_pose=self.base_pose, ignore_pairs=self.ignore_pairs))

    def spherized(self, tolerance: float, *, max_spheres: int = 4096) -> "Robot":
        """A copy whose every link is a conservative cover of spheres, so that the whole robot
        takes the sphere fast path. Opt-in, never applied silently: the cover contains the
        geometry (anything that misses it misses the link) and reaches at most about
        ``tolerance`` (scene units) past it; ``approximation`` reports the bound actually
        reached and the sphere count. Links that are spheres already are kept as they are."""
        tol = as_float("tolerance", tolerance, cls=RobotError)
        max_n = as_int("max_spheres", max_spheres, lo=1, cls=RobotError)
        links = []
        worst = 0.0
        count = 0
        core = self.core()
        for k, link in enumerate(self.links):
            if not link.geometry:
                links.append(Link(link.name, []))
                continue
            centres, radii, excess = core.sphere_cover(k, tol, max_n)
            worst = max(worst, float(excess))
            count += len(radii)
            links.append(Link(link.name, [Placed(Sphere(float(r)), _translation(c)) for c, r in zip(np.asarray(centres), radii)]))
        out = self._copy_selection(Robot(f"{self.name} (spheres)", self.base, links, self.joints, base_pose=self.base_pose, ignore_pairs=self.ignore_pairs))
        out.approximation = {"kind": "sphere cover", "tolerance": tol, "max_excess": worst, "spheres": count}
        return out

    def _copy_selection(self, other: "Robot") -> "Robot":
        other.group, other.locked = self.group, dict(self.locked)
        return other

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, base={self.base}, {len(self.links)} links, {self.dof} DOF)"

    # -- constructors
    @classmethod
    def planar_box(cls, size: npt.ArrayLike, name: str = "box") -> Robot:
        """A rigid box moving in the plane (x, y, theta): the paper's 3-DOF base."""
        return cls(name, "planar", [Link("body", [Placed(Box(tuple(as_vector("size", size, 3, RobotError))))])])

    @classmethod
    def free_box(cls, size: npt.ArrayLike, name: str = "cube") -> Robot:
        """A rigid box flying freely (x, y, z, roll, pitch, yaw)."""
        return cls(name, "free", [Link("body", [Placed(Box(tuple(as_vector("size", size, 3, RobotError))))])])

    @classmethod
    def free_chain(cls, links: int = 4, link_size: npt.ArrayLike = (1.6, 0.2, 0.2), limit: float = math.pi, name: str = "chain") -> Robot:
        """A free-flying chain of boxes joined end to end by revolute joints about z (the paper's
        9-DOF four-link robot with the defaults). Link frames sit at the link centres."""
        links = as_int("links", links, lo=1, hi=INPUT_LIMITS["max_links"], cls=RobotError)
        size = as_vector("link_size", link_size, 3, RobotError)
        lx = size[0]
        ls = [Link(f"link{i}", [Placed(Box(tuple(size)))]) for i in range(links)]
        js = []
        for i in range(links - 1):
            origin = np.eye(4)
            origin[0, 3] = lx / 2
            post = np.eye(4)
            post[0, 3] = lx / 2
            js.append(Joint(f"joint{i}", i, i + 1, "revolute", origin, (0.0, 0.0, 1.0), -float(limit), float(limit), post))
        return cls(name, "free", ls, js)

    @classmethod
    def from_pmpl(cls, robot_path: Union[str, os.PathLike[str]]) -> Robot:
        """Import a PMPL ``.robot`` file (rigid planar/volumetric bodies and revolute chains)."""
        data = pmpl.read_robot(as_path("robot", robot_path, RobotError))
        name = os.path.splitext(os.path.basename(data.path))[0]
        roots = [i for i, b in enumerate(data.bodies) if b.kind != "joint"]
        if len(roots) != 1:
            raise field_error(RobotError, data.path, [b.kind for b in data.bodies], "exactly one body must be the base (Planar, Volumetric or Fixed); the others 'Joint'")
        root = roots[0]
        order = [root] + [i for i in range(len(data.bodies)) if i != root]
        index = {b: k for k, b in enumerate(order)}
        links = [Link(f"body{b}", [Placed(data.bodies[b].mesh)]) for b in order]
        joints = []
        for k, c in enumerate(data.connections):
            origin, post = pmpl.dh_origin_and_post(c)
            joints.append(Joint(f"joint{k}", index[c.parent], index[c.child], "revolute", origin, (0.0, 0.0, 1.0), c.lower, c.upper, post))
        return cls(name, data.bodies[root].kind, links, joints)

    @classmethod
    def from_urdf(
        cls,
        path: Union[str, os.PathLike[str]],
        *,
        srdf: Optional[Union[str, os.PathLike[str]]] = None,
        base_pose: object = None,
        ignore_pairs: Sequence[Tuple[str, str]] = (),
        group: Optional[str] = None,
        locked: Optional[Mapping[str, float]] = None,
        group_state: Optional[str] = None,
        mesh_tolerance: Optional[float] = 0.01,
    ) -> Robot:
        """Load a URDF (with yourdfpy) as a fixed-base tree. Collision geometry is used (visual
        geometry when a link has none); meshes are loaded with trimesh; a link whose collision
        geometry is all spheres is checked as spheres (the fast path). Fixed joints ignore their
        axis; ``mimic`` joints follow the joint they name, add no DOF, and keep within their own
        limits (they narrow the followed joint's range). ``srdf``: a MoveIt SRDF
        whose ``disable_collisions`` pairs are excluded from self-collision checks (added to
        ``ignore_pairs``). ``mesh_tolerance`` (metres, default 1 cm): each non-convex collision
        mesh is tested as convex pieces that contain its surface and reach at most about that
        far past it (its convex hull when that is close enough, else a convex decomposition;
        ``collision_model`` reports the reach per link); None tests the meshes exactly, which
        is much slower. The joints must form a tree (RobotError naming the joints of a cycle,
        of a joint joining a link to itself, or of a link with two parent joints) of at most
        ``INPUT_LIMITS["max_links"]`` (512) links.

        Planning groups (``morseplan.srdf``): ``group="arm"`` plans for the joints of that SRDF
        ``<group>`` only (given by joints, links, chains and subgroups, as MoveIt reads them;
        fixed joints in it are ignored). Its DOF order is the URDF's joint order restricted to
        the group's joints; ``dof_names`` lists them. Every other movable joint is held fixed,
        at the value in ``locked={"joint": value}``, else at its value in the SRDF
        ``group_state=`` (a state of any group, ``"GROUP/NAME"`` when several groups have one
        of that name; its entries for planned, fixed and mimic joints and for the SRDF's
        virtual joints are not used), else at 0 clamped into the joint's limits (narrowed by
        the limits of the joints mimicking it). ``locked`` also works without ``group``: the
        joints it names are held, all others planned. A mimic joint follows its leader: planned
        with it, held with it at multiplier * value + offset. Values must lie within the
        joint's limits (continuous joints take any finite value). RobotError, naming the field
        and value, for: an unknown group (the valid ones listed), subgroup, group state, joint
        or link; a subgroup cycle; a group state naming a joint the URDF lacks; a mimic joint
        in the group whose leader is not; a locked joint that is in the group, fixed, or a
        mimic; a value outside the limits (also a mimic's); ``group``/``group_state`` without
        ``srdf``, ``group_state`` without ``group``.

        A held joint becomes a fixed joint whose origin absorbs its motion (origin @
        Rot(axis, v), or origin @ Trans(axis * v) for a prismatic joint), so link poses are
        the full robot's at those values; ``robot.group`` and ``robot.locked`` (every held
        joint, mimics included: name -> value) record the choice. Self-collision: links that
        no longer move relative to each other are not checked against each other; every
        other pair is checked as with the joints free (a held joint is not a weld: the planned
        arm's shoulder is still checked against a locked arm hanging from the same torso)."""
        path = as_path("urdf", path, RobotError)
        srdf = None if srdf is None else as_path("srdf", srdf, RobotError)
        check_input_file("urdf", path, RobotError)
        _check_urdf_xml(path)
        try:
            import yourdfpy

            urdf = yourdfpy.URDF.load(path, build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False)
        except Exception as e:  # yourdfpy raises assorted types for malformed files
            raise field_error(RobotError, "urdf", path, f"could not be parsed: {type(e).__name__}: {e}") from e
        model = urdf.robot
        if not model.links:
            raise field_error(RobotError, "urdf", path, "has no links")
        names = {l.name for l in model.links}
        for j in model.joints:
            for role, link_name in (("parent", j.parent), ("child", j.child)):
                if link_name not in names:
                    raise field_error(RobotError, f"urdf joint '{j.name}'.{role}", link_name, "no link of that name")
        if len(model.links) > INPUT_LIMITS["max_links"]:
            raise field_error(RobotError, "urdf", path, _too_many_links(len(model.links)))
        root = _urdf_tree_root(model.links, model.joints, path)
        # Links in breadth-first order from the root, so parents come first (a tree: every
        # link has one parent joint at most and no joint chain loops, so each is met once).
        order = [root]
        by_parent: dict = {}
        for j in model.joints:
            by_parent.setdefault(j.parent, []).append(j)
        k = 0
        while k < len(order):
            for j in by_parent.get(order[k], []):
                order.append(j.child)
            k += 1
        index = {n: i for i, n in enumerate(order)}
        link_by_name = {l.name: l for l in model.links}
        missing = [n for n in link_by_name if n not in index]
        if missing:
            raise field_error(RobotError, "urdf", path, f"links not connected to the root: {missing}")
        base_dir = os.path.dirname(os.path.abspath(path))
        links = [Link(n, _urdf_geometry(link_by_name[n], base_dir, path)) for n in order]
        joints = []
        for j in model.joints:
            jtype = j.type
            if jtype not in JOINT_TYPES:
                raise field_error(RobotError, f"urdf joint '{j.name}'.type", jtype, "unsupported (revolute, continuous, prismatic, fixed)")
            lower, upper = -math.pi, math.pi
            if jtype in ("revolute", "prismatic"):
                if j.limit is None or j.limit.lower is None or j.limit.upper is None:
                    raise field_error(RobotError, f"urdf joint '{j.name}'.limit", None, "revolute and prismatic joints need lower and upper limits")
                lower, upper = float(j.limit.lower), float(j.limit.upper)
            # URDF's default axis is x; a fixed joint's axis means nothing (often "0 0 0").
            ax = [0.0, 0.0, 1.0] if jtype == "fixed" else [float(a) for a in (j.axis if j.axis is not None else (1.0, 0.0, 0.0))]
            if len(ax) != 3:
                raise field_error(RobotError, f"urdf joint '{j.name}'.axis", ax, "must be 3 numbers")
            axis = (ax[0], ax[1], ax[2])
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=np.float64)
            if not np.all(np.isfinite(origin)):
                raise field_error(RobotError, f"urdf joint '{j.name}'.origin", _origin_text(origin), "xyz and rpy must be finite numbers (NaN or infinity found)")
            mimic = None
            if j.mimic is not None and jtype != "fixed":
                mult = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
                off = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
                mimic = (str(j.mimic.joint), mult, off)
            joints.append(Joint(j.name, index[j.parent], index[j.child], jtype, origin, axis, lower, upper, mimic=mimic, velocity=_urdf_velocity(j)))
        # Keep the URDF's joint order for DOFs, but parents must be placed before children:
        # the core sorts the tree itself.
        given = _link_name_pairs(ignore_pairs)
        pairs = given + (read_srdf_disabled_pairs(srdf) if srdf is not None else [])
        ignore = []
        for k, (a, b) in enumerate(pairs):
            if a not in index or b not in index:
                unknown = a if a not in index else b
                raise field_error(RobotError, "ignore_pairs" if k < len(given) else "srdf", (a, b), f"names a link that the URDF does not have: {unknown!r}")
            ignore.append((index[a], index[b]))
        joints, held = _srdf.select(joints, order, srdf, group=group, locked=locked, group_state=group_state)
        robot = cls(model.name or os.path.basename(path), "fixed", links, joints, base_pose=base_pose, ignore_pairs=ignore, mesh_tolerance=mesh_tolerance)
        robot.group, robot.locked = group, held
        return robot


def _link_name_pairs(pairs: object) -> List[Tuple[str, str]]:
    """`ignore_pairs` as a list of (link name, link name), or a RobotError naming the entry."""
    if isinstance(pairs, (str, bytes)) or not hasattr(pairs, "__iter__"):
        raise field_error(RobotError, "ignore_pairs", pairs, "must be a sequence of (link name, link name) pairs")
    out = []
    for k, p in enumerate(pairs):
        if isinstance(p, (str, bytes)) or not hasattr(p, "__len__") or len(p) != 2 or not all(isinstance(x, str) for x in p):
            raise field_error(RobotError, f"ignore_pairs[{k}]", p, "must be a pair of two link names (strings)")
        out.append((p[0], p[1]))
    return out


def _too_many_links(n: int) -> str:
    return (
        f"{n:,} links is above the limit of {INPUT_LIMITS['max_links']} (morseplan._validate.INPUT_LIMITS['max_links']: "
        "the core's self-collision bounds cost about links^3.4, 9 s and 0.6 GB at 512 links)"
    )


def _urdf_tree_root(links: Sequence[Any], joints: Sequence[Any], path: str) -> str:
    """The root link of a URDF's joints, after checking that they form a tree (RobotError
    naming the joints otherwise): no joint joins a link to itself, no link is the child of two
    joints, no chain of joints loops (the breadth-first order of the links looped forever on a
    cycle below the root), and exactly one link is no joint's child."""
    parent_joint: Dict[str, Any] = {}
    for j in joints:
        if j.parent == j.child:
            raise field_error(RobotError, f"urdf joint '{j.name}'", j.child, "joins the link to itself (its parent is its own child): the joints must form a tree")
        if j.child in parent_joint:
            first = parent_joint[j.child]
            raise field_error(
                RobotError, f"urdf joint '{j.name}'.child", j.child, f"the link is already the child of joint '{first.name}': a link has one parent joint at most (the joints must form a tree)"
            )
        parent_joint[j.child] = j
    done: set = set()
    for start in parent_joint:
        seen: Dict[str, int] = {}
        chain: List[Any] = []
        cur = start
        while cur in parent_joint and cur not in done and cur not in seen:
            seen[cur] = len(chain)
            chain.append(parent_joint[cur])
            cur = parent_joint[cur].parent
        if cur in seen:  # the walk up from `start` came back to `cur`: a cycle
            cycle = [j.name for j in chain[seen[cur] :]][::-1]
            raise field_error(RobotError, "urdf joints", cycle, "form a cycle (" + " -> ".join(f"'{n}'" for n in cycle) + f" -> '{cycle[0]}'): the joints must form a tree")
        done.update(seen)
    roots = [l.name for l in links if l.name not in parent_joint]
    if len(roots) != 1:
        raise field_error(RobotError, "urdf", path, f"needs exactly one root link, found {roots}")
    return roots[0]


def _urdf_velocity(j: Any) -> Optional[float]:
    """A URDF joint's ``<limit velocity=...>``, None for no limit. The URDF spec requires it on
    revolute and prismatic joints, but many files leave it out or write 0 (and yourdfpy reads
    a missing one as None): a missing, zero, negative or non-finite value means no limit."""
    v = None if j.limit is None else getattr(j.limit, "velocity", None)
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) and f > 0 else None


def _index_pairs(pairs: object, n_links: int) -> List[Tuple[int, int]]:
    """ignore_pairs as (link index, link index) pairs, each index in [0, n_links) (RobotError
    otherwise: link names are for Robot.from_urdf)."""
    try:
        items = list(pairs)  # type: ignore[call-overload]
    except TypeError:
        raise field_error(RobotError, "ignore_pairs", pairs, "must be a sequence of (link index, link index) pairs") from None
    out = []
    for k, p in enumerate(items):
        try:
            a, b = p
        except (TypeError, ValueError):
            raise field_error(RobotError, f"ignore_pairs[{k}]", p, "must be a pair of link indices") from None
        idx = []
        for i, x in enumerate((a, b)):
            if isinstance(x, str):
                raise field_error(RobotError, f"ignore_pairs[{k}][{i}]", x, "must be a link index (an integer); link names are taken by Robot.from_urdf")
            idx.append(as_int(f"ignore_pairs[{k}][{i}]", x, lo=0, hi=max(n_links - 1, 0), cls=RobotError))
            if n_links == 0:
                raise field_error(RobotError, f"ignore_pairs[{k}][{i}]", x, "the robot has no links")
        out.append((idx[0], idx[1]))
    return out


#: The xacro XML namespace as xacro's documentation writes it; files use several spellings
#: (``http://ros.org/wiki/xacro``, ``http://wiki.ros.org/xacro``, ...): see _is_xacro_ns.
XACRO_NS = "http://www.ros.org/wiki/xacro"


def _is_xacro_ns(uri: str) -> bool:
    """Is an XML namespace URI xacro's (any spelling: ending in /xacro or naming wiki/xacro)?"""
    u = uri.strip().rstrip("/#").lower()
    return u.endswith("/xacro") or "wiki/xacro" in u


def _ns_of(name: str) -> Optional[str]:
    return name[1:].split("}", 1)[0] if name.startswith("{") else None


def _check_urdf_xml(path: str) -> None:
    """Parse the URDF strictly first (yourdfpy's parser recovers from a truncated file and loads
    what is left): RobotError for malformed XML, for leftover xacro elements (any spelling of
    the xacro namespace: yourdfpy drops what it does not know), for an empty ``<geometry/>``
    and for an ``<origin>`` whose xyz or rpy is not finite numbers."""
    import xml.etree.ElementTree as ET

    data = b""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
        root = ET.fromstring(data)
    except ET.ParseError as e:
        if b"<xacro:" in data:  # an undeclared xacro prefix is a parse error ("unbound prefix")
            raise field_error(RobotError, "urdf", path, f"has unexpanded xacro elements (<xacro:...>, {e}): run xacro on it first (xacro FILE.urdf.xacro > FILE.urdf)") from None
        raise field_error(RobotError, "urdf", path, f"malformed XML: {e}") from None
    except OSError as e:
        raise field_error(RobotError, "urdf", path, f"could not be read: {e.strerror or e}") from None
    if root.tag != "robot":
        raise field_error(RobotError, "urdf", path, f"the root element is <{root.tag}>, not <robot>")
    for el in root.iter():
        tag = el.tag if isinstance(el.tag, str) else ""
        ns = _ns_of(tag)
        if (ns is not None and _is_xacro_ns(ns)) or tag.startswith("xacro:") or any(_is_xacro_ns(_ns_of(k) or "") for k in el.attrib):
            name = tag.split("}", 1)[-1]
            raise field_error(RobotError, "urdf", path, f"has unexpanded xacro elements (<xacro:{name}>, namespace {ns or 'xacro'}): run xacro on it first (xacro FILE.urdf.xacro > FILE.urdf)")
    if any("${" in v for el in root.iter() for v in el.attrib.values()):
        raise field_error(RobotError, "urdf", path, "has unexpanded xacro expressions (${...}): run xacro on it first (xacro FILE.urdf.xacro > FILE.urdf)")
    for kind in ("link", "joint"):
        for owner in root.iter(kind):
            where = f"urdf {kind} '{owner.get('name', '?')}'"
            for part in [owner] if kind == "joint" else list(owner.iter("collision")) + list(owner.iter("visual")):
                sub = "" if kind == "joint" else f".{part.tag}"
                for g in part.findall("geometry"):
                    if len([c for c in g if isinstance(c.tag, str)]) == 0:
                        raise field_error(RobotError, f"{where}{sub}.geometry", ET.tostring(g, encoding="unicode").strip(), "is empty: it needs one of <box>, <cylinder>, <sphere>, <mesh>")
                for o in part.findall("origin"):
                    for attr in ("xyz", "rpy"):
                        text = o.get(attr)
                        if text is None:
                            continue
                        try:
                            vals = [float(x) for x in text.split()]
                        except ValueError:
                            raise field_error(RobotError, f"{where}{sub}.origin.{attr}", text, "must be numbers") from None
                        if not all(math.isfinite(v) for v in vals):
                            raise field_error(RobotError, f"{where}{sub}.origin.{attr}", text, "must be 3 finite numbers")


def _origin_text(m: np.ndarray) -> str:
    """An origin matrix as the translation and rotation rows it holds (for error messages)."""
    return "xyz " + " ".join(f"{x:g}" for x in m[:3, 3]) + ", rotation " + str(np.round(m[:3, :3], 6).tolist())


def _translation(c: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = c
    return m


def read_srdf_disabled_pairs(path: str) -> List[Tuple[str, str]]:
    """The ``<disable_collisions link1=... link2=...>`` pairs of a MoveIt SRDF file."""
    root = _srdf.srdf_root(path)
    pairs = []
    for k, el in enumerate(root.iter("disable_collisions")):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise field_error(RobotError, f"srdf disable_collisions[{k}]", dict(el.attrib), "needs link1 and link2")
        pairs.append((a, b))
    return pairs


def _mesh_file(fname: str, base_dir: str, field: str) -> str:
    """The file a URDF mesh name means. ``package://PKG/REST`` is looked for where ROS would
    find package PKG: a folder named PKG among the URDF's ancestors (a package's share folder,
    as installed by pip, colcon or cmeel), a PKG folder beside one of them, the entries of
    ROS_PACKAGE_PATH and the share folders of AMENT_PREFIX_PATH; then REST relative to the URDF's
    folder and its ancestors (a URDF shipped inside its package). ``file://`` and plain names
    are paths (relative to the URDF's folder)."""
    if fname.startswith("file://"):
        fname = fname[len("file://") :]
    if not fname.startswith("package://"):
        return fname if os.path.isabs(fname) else os.path.join(base_dir, fname)
    pkg, _, rest = fname[len("package://") :].partition("/")
    if pkg in ("", ".", "..") or "\\" in pkg:
        raise field_error(RobotError, field, fname, "a package:// URI is package://PACKAGE/PATH, with a package name")
    norm = posixpath.normpath(rest.replace("\\", "/")) if rest else ""
    if not norm or norm == "." or norm == ".." or norm.startswith("../") or posixpath.isabs(norm):
        raise field_error(
            RobotError,
            field,
            fname,
            f"the path {rest!r} leads outside package '{pkg}' (.. above its root, or absolute): a package:// file must lie inside its package (use file:// or a relative path for other files)",
        )
    rest = norm
    ancestors = [base_dir]
    while os.path.dirname(ancestors[-1]) != ancestors[-1]:
        ancestors.append(os.path.dirname(ancestors[-1]))
    roots = [a for a in ancestors if os.path.basename(a) == pkg] + [os.path.join(a, pkg) for a in ancestors]
    for var, sub in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        roots += [os.path.join(e, sub, pkg) for e in os.environ.get(var, "").split(os.pathsep) if e]
    tried = [os.path.join(r, rest) for r in roots] + [os.path.join(a, rest) for a in ancestors]
    for t in tried:
        if os.path.isfile(t):
            return t
    raise field_error(
        RobotError,
        field,
        fname,
        f"package '{pkg}' not found: looked for {rest} under a folder named {pkg} above the URDF, beside its ancestors, in ROS_PACKAGE_PATH and AMENT_PREFIX_PATH, and above the URDF",
    )


def _urdf_geometry(link: object, base_dir: str, path: str) -> List[Placed]:
    items = list(getattr(link, "collisions", []) or []) or list(getattr(link, "visuals", []) or [])
    out = []
    for c in items:
        g = c.geometry
        origin = np.eye(4) if c.origin is None else np.asarray(c.origin, dtype=np.float64)
        if g is None:
            continue
        if not np.all(np.isfinite(origin)):
            raise field_error(RobotError, f"urdf link '{getattr(link, 'name', '?')}'.origin", _origin_text(origin), "xyz and rpy must be finite numbers (NaN or infinity found)")
        if g.box is not None:
            out.append(Placed(Box(tuple(float(s) for s in g.box.size)), origin))
        elif g.cylinder is not None:
            out.append(Placed(Cylinder(float(g.cylinder.radius), float(g.cylinder.length)), origin))
        elif g.sphere is not None:
            out.append(Placed(Sphere(float(g.sphere.radius)), origin))
        elif g.mesh is not None:
            full = _mesh_file(g.mesh.filename, base_dir, f"urdf link '{getattr(link, 'name', '?')}'.mesh.filename")
            mesh = pmpl.read_mesh(full, RobotError)
            scale = g.mesh.scale
            if scale is not None:
                try:
                    sc = np.asarray(scale, dtype=np.float64).reshape(-1)
                except (TypeError, ValueError):
                    sc = np.zeros(0)
                if sc.shape not in ((1,), (3,)) or not np.all(np.isfinite(sc)):
                    raise field_error(RobotError, f"urdf link '{getattr(link, 'name', '?')}'.mesh.scale", scale, "must be 3 numbers (or 1)")
                mesh = Mesh(mesh.vertices * np.broadcast_to(sc, (3,)), mesh.faces)
            out.append(Placed(mesh, origin))
    return out


def _grown(shape: Shape, m: float, link: str) -> Shape:
    """`shape` grown by m on every side (Robot.inflated)."""
    if isinstance(shape, Box):
        return Box(tuple(float(x) + 2 * m for x in shape.size))
    if isinstance(shape, Sphere):
        return Sphere(shape.radius + m)
    if isinstance(shape, Cylinder):
        return Cylinder(shape.radius + m, shape.length + 2 * m)
    if isinstance(shape, Capsule):
        return Capsule(shape.radius + m, shape.length)
    raise field_error(RobotError, f"link '{link}'.geometry", type(shape).__name__, "only primitives can be inflated (spherize or simplify a mesh link first)")
