"""Readers for the Parasol Motion Planning Library (PMPL) files of the paper's authors.

Formats (see also docs/formats.md): ``.env`` environments, ``.g`` (BYU) and ``.obj`` meshes,
``.robot`` bodies and revolute chains, ``.query`` and XML ``CSpaceConstraint`` configurations.
PMPL conventions kept here: keywords are case-insensitive, ``#`` starts a comment, an ``.env``
lists exactly ``MultiBodies`` blocks (anything after them is ignored, as PMPL does), a mesh is
shifted so that the mean of its vertices is at the origin unless ``-a(None)`` says otherwise,
placement angles are in degrees, and angles inside configurations are normalised (1 = pi).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ._validate import missing_file_reason, note_input
from .errors import MorseplanError, QueryError, RobotError, SceneError
from .geometry import Mesh, rotation_rpy


def _fail(cls: "type[MorseplanError]", path: str, line: Optional[int], text: str, reason: str) -> MorseplanError:
    where = f"{path}:{line}" if line is not None else path
    return cls(f"{where}: {reason} (got {text!r})", where, text)


def _lines(path: str, cls: type) -> List[Tuple[int, str]]:
    """(line number, text) of the non-empty lines with comments removed."""
    note_input(path)
    if missing_file_reason(path) is not None:
        raise _fail(cls, path, None, path, missing_file_reason(path) or "")
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            raw = fh.read().splitlines()
    except OSError as e:
        raise _fail(cls, path, None, str(e), "file could not be read") from e
    out = []
    for i, line in enumerate(raw, 1):
        text = line.split("#", 1)[0].strip()
        if text:
            out.append((i, text))
    return out


def _floats(path: str, line: int, words: Sequence[str], cls: type) -> List[float]:
    try:
        vals = [float(w) for w in words]
    except ValueError:
        raise _fail(cls, path, line, " ".join(words), "expected numbers") from None
    if not all(math.isfinite(v) for v in vals):
        raise _fail(cls, path, line, " ".join(words), "numbers must be finite")
    return vals


# ----------------------------------------------------------------------------- meshes


def read_byu(path: str, cls: type = SceneError) -> Mesh:
    """BYU polygon file: header ``parts nverts npolys nconnect``, ``1 npolys``, vertices,
    then polygons as 1-based indices whose last index is negative."""
    lines = _lines(path, cls)
    words = [(ln, w) for ln, text in lines for w in text.split()]
    if len(words) < 6:
        raise _fail(cls, path, None, "", "file too short for a BYU header")
    try:
        nparts, nverts, npolys, nconnect = (int(w) for _, w in words[:4])
    except ValueError:
        raise _fail(cls, path, words[0][0], " ".join(w for _, w in words[:4]), "bad BYU header") from None
    if nverts <= 0 or npolys <= 0:
        raise _fail(cls, path, words[0][0], f"{nverts} vertices, {npolys} polygons", "mesh is empty")
    if nparts < 0:
        raise _fail(cls, path, words[0][0], str(nparts), "the part count must be >= 0")
    pos = 4 + 2 * max(nparts, 1)
    need = pos + 3 * nverts
    if len(words) < need:
        raise _fail(cls, path, None, f"{len(words)} numbers", f"expected {nverts} vertices")
    verts = np.array(_floats(path, words[pos][0], [w for _, w in words[pos:need]], cls)).reshape(nverts, 3)
    faces: List[List[int]] = []
    poly: List[int] = []
    polygons = 0
    for ln, w in words[need:]:
        try:
            k = int(w)
        except ValueError:
            raise _fail(cls, path, ln, w, "polygon indices must be integers") from None
        idx = abs(k) - 1
        if idx < 0 or idx >= nverts:
            raise _fail(cls, path, ln, w, f"vertex index out of range 1..{nverts}")
        poly.append(idx)
        if k < 0:
            faces.extend([poly[0], poly[j], poly[j + 1]] for j in range(1, len(poly) - 1))
            poly = []
            polygons += 1
    if poly:
        raise _fail(cls, path, None, str(poly), "last polygon is not closed by a negative index")
    # A truncated (or padded) file would silently be another shape: the header's counts must
    # match what the file holds.
    if polygons != npolys:
        raise _fail(cls, path, words[0][0], f"header {npolys} polygons, file {polygons}", "the polygon count does not match the header (truncated file?)")
    indices = len(words) - need
    if nconnect > 0 and indices != nconnect:
        raise _fail(cls, path, words[0][0], f"header {nconnect} indices, file {indices}", "the connectivity count does not match the header (truncated file?)")
    if not faces:
        raise _fail(cls, path, None, "0 triangles", "mesh has no polygons")
    return Mesh(verts, np.array(faces, dtype=np.int64))


def read_obj(path: str, cls: type = SceneError) -> Mesh:
    """Wavefront OBJ: ``v x y z`` and ``f a b c ...`` (``a/t/n`` forms, negative indices)."""
    verts: List[List[float]] = []
    faces: List[List[int]] = []
    for ln, text in _lines(path, cls):
        parts = text.split()
        if parts[0] == "v":
            if len(parts) < 4:
                raise _fail(cls, path, ln, text, "a vertex needs 3 coordinates")
            verts.append(_floats(path, ln, parts[1:4], cls))
        elif parts[0] == "f":
            idx = []
            for p in parts[1:]:
                try:
                    k = int(p.split("/")[0])
                except ValueError:
                    raise _fail(cls, path, ln, text, "bad face index") from None
                k = k - 1 if k > 0 else len(verts) + k
                if k < 0 or k >= len(verts):
                    raise _fail(cls, path, ln, text, f"face index out of range (have {len(verts)} vertices)")
                idx.append(k)
            if len(idx) < 3:
                raise _fail(cls, path, ln, text, "a face needs at least 3 vertices")
            faces.extend([idx[0], idx[j], idx[j + 1]] for j in range(1, len(idx) - 1))
    if not verts or not faces:
        raise _fail(cls, path, None, f"{len(verts)} vertices, {len(faces)} faces", "mesh is empty")
    return Mesh(np.array(verts, dtype=np.float64), np.array(faces, dtype=np.int64))


def read_mesh(path: str, cls: type = SceneError) -> Mesh:
    note_input(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".g":
        return read_byu(path, cls)
    if ext == ".obj":
        return read_obj(path, cls)
    if missing_file_reason(path) is not None:
        raise _fail(cls, path, None, path, missing_file_reason(path) or "")
    try:
        import trimesh

        m = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many types for unreadable files
        raise _fail(cls, path, None, type(e).__name__, f"mesh could not be read: {e}") from e
    if len(getattr(m, "faces", [])) == 0:
        raise _fail(cls, path, None, "0 faces", "mesh is empty")
    return Mesh.from_trimesh(m)


def recentre(mesh: Mesh, mode: str = "com") -> Mesh:
    """PMPL's -a option: COM (default) shifts the vertex mean to the origin; None keeps it."""
    if mode == "none":
        return mesh
    v = mesh.vertices - mesh.vertices.mean(axis=0)
    return Mesh(v, mesh.faces)


# ----------------------------------------------------------------------------- .env


@dataclass
class EnvBody:
    name: str
    mesh_path: str
    mesh: Mesh
    pose: np.ndarray


@dataclass
class EnvData:
    path: str
    lower: np.ndarray
    upper: np.ndarray
    planar: bool
    bodies: List[EnvBody] = field(default_factory=list)


_RANGE = re.compile(r"^\s*(-?[0-9.eE+-]+)\s*:\s*(-?[0-9.eE+-]+)\s*$")


def _range(path: str, ln: Optional[int], text: str, cls: "type[MorseplanError]") -> Tuple[float, float]:
    """A PMPL range `lo:hi` as two finite floats, lo <= hi (the pattern alone admits '--1')."""
    r = _RANGE.match(text)
    if not r:
        raise _fail(cls, path, ln, text, "a range is written lo:hi")
    try:
        a, b = float(r.group(1)), float(r.group(2))
    except ValueError:
        raise _fail(cls, path, ln, text, "a range is written lo:hi with two numbers") from None
    if not (math.isfinite(a) and math.isfinite(b) and a <= b):
        raise _fail(cls, path, ln, text, "range must be finite with lo <= hi")
    return a, b


def _parse_boundary(path: str, ln: int, text: str) -> Tuple[np.ndarray, np.ndarray, bool]:
    m = re.match(r"(?i)boundary\s+(box2d|box)\s*\[(.*)\]\s*$", text)
    if not m:
        raise _fail(SceneError, path, ln, text, "expected 'Boundary Box2D [xmin:xmax ; ymin:ymax]' or 'Boundary Box [x ; y ; z]'")
    planar = m.group(1).lower() == "box2d"
    parts = m.group(2).split(";")
    want = 2 if planar else 3
    if len(parts) != want:
        raise _fail(SceneError, path, ln, text, f"expected {want} ranges")
    lo, hi = [], []
    for p in parts:
        a, b = _range(path, ln, p, SceneError)
        lo.append(a)
        hi.append(b)
    if planar:
        lo.append(-1.0)
        hi.append(1.0)
    return np.array(lo), np.array(hi), planar


def _body_line(path: str, ln: int, text: str, cls: type) -> Tuple[str, str, List[str]]:
    """Split '<mesh> [-c(...)] [-a(...)] rest...' into mesh file, anchor mode, rest."""
    words = text.split()
    mesh = words[0]
    rest = " ".join(words[1:])
    anchor = "com"
    rest = re.sub(r"-c\([^)]*\)", " ", rest)
    am = re.search(r"(?i)-a\(([^)]*)\)", rest)
    if am:
        mode = am.group(1).strip().lower()
        if mode not in ("com", "surface", "none"):
            raise _fail(cls, path, ln, am.group(0), "unknown -a mode (COM, Surface, None)")
        anchor = "none" if mode == "none" else "com"
        rest = rest[: am.start()] + rest[am.end() :]
    return mesh, anchor, rest.split()


def read_env(path: str) -> EnvData:
    lines = _lines(path, SceneError)
    base = os.path.dirname(os.path.abspath(path))
    it = iter(lines)
    boundary = None
    count = None
    for ln, text in it:
        low = text.lower()
        if low.startswith("boundary"):
            boundary = _parse_boundary(path, ln, text)
        elif low.startswith("multibodies"):
            words = text.split()
            num = words[1] if len(words) > 1 else next(it, (ln, ""))[1]
            try:
                count = int(num)
            except ValueError:
                raise _fail(SceneError, path, ln, num, "MultiBodies must be followed by a count") from None
            if count < 0:
                raise _fail(SceneError, path, ln, num, "body count must be >= 0")
            break
        elif low.split()[0] in ("positionres", "positionresfactor", "orientation", "orientationres", "timeres"):
            continue
        else:
            raise _fail(SceneError, path, ln, text, "unexpected line before MultiBodies")
    if boundary is None:
        raise _fail(SceneError, path, None, "", "no Boundary line")
    if count is None:
        raise _fail(SceneError, path, None, "", "no MultiBodies line")
    env = EnvData(path, boundary[0], boundary[1], boundary[2])
    blocks = 0
    while blocks < count:
        item = next(it, None)
        if item is None:
            raise _fail(SceneError, path, None, f"{blocks} of {count}", "file ends before all MultiBodies blocks")
        ln, text = item
        kind = text.split()[0].lower()
        if kind not in ("passive", "active"):
            raise _fail(SceneError, path, ln, text, "expected a 'Passive' or 'Active' block")
        body = next(it, None)
        if body is None:
            raise _fail(SceneError, path, ln, text, "block without a body line")
        blocks += 1
        if kind == "active":
            continue  # robot description for the Vizmo viewer; the planner ignores it
        bln, btext = body
        mesh_name, anchor, rest = _body_line(path, bln, btext, SceneError)
        nums = _floats(path, bln, rest, SceneError)
        if len(nums) != 6:
            raise _fail(SceneError, path, bln, btext, "a Passive body needs x y z rx ry rz")
        mesh_path = os.path.join(base, mesh_name)
        mesh = recentre(read_mesh(mesh_path, SceneError), anchor)
        pose = np.eye(4)
        pose[:3, :3] = rotation_rpy(*np.radians(nums[3:6]))
        pose[:3, 3] = nums[:3]
        env.bodies.append(EnvBody(f"{os.path.splitext(mesh_name)[0]}_{len(env.bodies)}", mesh_path, mesh, pose))
    return env


# ----------------------------------------------------------------------------- .robot


@dataclass
class RobotBody:
    mesh_path: str
    mesh: Mesh
    kind: str  # planar, planar2, free, fixed, joint


@dataclass
class RobotConnection:
    parent: int
    child: int
    lower: float
    upper: float
    parent_to_dh: np.ndarray
    dh: Tuple[float, float, float, float]
    dh_to_child: np.ndarray


@dataclass
class RobotData:
    path: str
    bodies: List[RobotBody]
    connections: List[RobotConnection]


def _transform6(vals: Sequence[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation_rpy(*np.radians(vals[3:6]))
    m[:3, 3] = vals[:3]
    return m


def read_robot(path: str) -> RobotData:
    lines = _lines(path, RobotError)
    base = os.path.dirname(os.path.abspath(path))
    if not lines:
        raise _fail(RobotError, path, None, "", "empty robot file")
    ln, text = lines[0]
    try:
        nbodies = int(text.split()[0])
    except ValueError:
        raise _fail(RobotError, path, ln, text, "first line must be the number of bodies") from None
    if nbodies <= 0 or len(lines) < 1 + nbodies:
        raise _fail(RobotError, path, ln, text, "body count must be > 0 and match the body lines")
    bodies = []
    for ln, text in lines[1 : 1 + nbodies]:
        mesh_name, _, rest = _body_line(path, ln, text, RobotError)
        words = [w.lower() for w in rest]
        if words[:2] == ["planar", "rotational"]:
            kind = "planar"
        elif words[:2] == ["planar", "translational"]:
            kind = "planar2"
        elif words[:2] == ["volumetric", "rotational"]:
            kind = "free"
        elif words[:1] == ["fixed"]:
            kind = "fixed"
        elif words[:1] == ["joint"]:
            kind = "joint"
        else:
            raise _fail(RobotError, path, ln, text, "body type must be Planar/Volumetric Rotational/Translational, Fixed or Joint")
        mesh_path = os.path.join(base, mesh_name)
        bodies.append(RobotBody(mesh_path, recentre(read_mesh(mesh_path, RobotError)), kind))
    after = lines[1 + nbodies :]
    connections: List[RobotConnection] = []
    if after:
        ln, text = after[0]
        if text.split()[0].lower() != "connections":
            raise _fail(RobotError, path, ln, text, "expected 'Connections <count>'")
        tokens = [(n, w) for n, t in after for w in t.split()][1:]
        if not tokens:
            raise _fail(RobotError, path, ln, text, "missing connection count")
        try:
            nconn = int(tokens[0][1])
        except ValueError:
            raise _fail(RobotError, path, tokens[0][0], tokens[0][1], "connection count must be an integer") from None
        pos = 1
        for _ in range(nconn):
            chunk = tokens[pos : pos + 20]
            if len(chunk) < 20:
                raise _fail(RobotError, path, chunk[0][0] if chunk else ln, " ".join(w for _, w in chunk), "a connection is 'i j Revolute lo:hi' + 6 + 4 + 6 numbers")
            cl = chunk[0][0]
            try:
                i, j = int(chunk[0][1]), int(chunk[1][1])
            except ValueError:
                raise _fail(RobotError, path, cl, chunk[0][1] + " " + chunk[1][1], "body indices must be integers") from None
            if chunk[2][1].lower() != "revolute":
                raise _fail(RobotError, path, cl, chunk[2][1], "only Revolute connections are supported")
            jlo, jhi = _range(path, cl, chunk[3][1], RobotError)
            nums = _floats(path, cl, [w for _, w in chunk[4:20]], RobotError)
            for idx in (i, j):
                if not 0 <= idx < nbodies:
                    raise _fail(RobotError, path, cl, str(idx), f"body index out of range 0..{nbodies - 1}")
            dh = (nums[6], nums[7], nums[8], nums[9])
            connections.append(RobotConnection(i, j, jlo * math.pi, jhi * math.pi, _transform6(nums[0:6]), dh, _transform6(nums[10:16])))
            pos += 20
    return RobotData(path, bodies, connections)


def dh_origin_and_post(c: RobotConnection) -> Tuple[np.ndarray, np.ndarray]:
    """Joint origin and post transforms of a PMPL DH connection (modified DH:
    Rx(alpha) Tx(a) Rz(theta + q) Tz(d)); the joint rotates about z."""
    alpha, a, d, theta = c.dh
    rx = np.eye(4)
    rx[:3, :3] = rotation_rpy(math.radians(alpha), 0, 0)
    tx = np.eye(4)
    tx[0, 3] = a
    rz = np.eye(4)
    rz[:3, :3] = rotation_rpy(0, 0, math.radians(theta))
    tz = np.eye(4)
    tz[2, 3] = d
    origin = c.parent_to_dh @ rx @ tx @ rz
    post = tz @ c.dh_to_child
    return origin, post


# ----------------------------------------------------------------------------- queries


def denormalise(values: Sequence[float], angular: Sequence[bool]) -> np.ndarray:
    """PMPL writes angles normalised (1 = pi): scale the angular DOFs to radians."""
    q = np.array(values, dtype=np.float64)
    return np.where(np.asarray(angular, dtype=bool), q * math.pi, q)


def read_query(path: str, dof: int) -> List[List[float]]:
    """Configurations of a .query file (normalised, leading robot index dropped). Every line is
    the robot index and then exactly `dof` values (1 + dof numbers): a line with one number
    missing is refused, not read with its robot index as a coordinate."""
    out = []
    for ln, text in _lines(path, QueryError):
        vals = _floats(path, ln, text.split(), QueryError)
        if len(vals) != dof + 1:
            raise _fail(QueryError, path, ln, text, f"a query line is the robot index and {dof} values ({dof + 1} numbers), this one has {len(vals)}")
        out.append(vals[1:])
    if len(out) < 2:
        raise _fail(QueryError, path, None, f"{len(out)} configurations", "a query needs a start and at least one goal")
    return out


def read_xml_query(path: str, dof: int) -> Tuple[List[float], List[float]]:
    """Start and goal from the CSpaceConstraint points of a PMPL XML run configuration."""
    if missing_file_reason(path) is not None:
        raise _fail(QueryError, path, None, path, missing_file_reason(path) or "")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise _fail(QueryError, path, None, str(e), "malformed XML") from e
    except OSError as e:
        raise _fail(QueryError, path, None, str(e), "file could not be read") from None

    def point(tag: str) -> List[float]:
        node = root.find(f".//{tag}/CSpaceConstraint")
        if node is None or "point" not in node.attrib:
            raise _fail(QueryError, path, None, tag, f"no {tag}/CSpaceConstraint point")
        vals = _floats(path, None, node.attrib["point"].split(), QueryError)  # type: ignore[arg-type]
        if len(vals) != dof:
            raise _fail(QueryError, path, None, node.attrib["point"], f"expected {dof} values")
        return vals

    return point("StartConstraints"), point("GoalConstraints")
