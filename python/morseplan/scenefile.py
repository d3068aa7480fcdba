"""morseplan scene files (JSON, ``"format": "morseplan.scene/1"``), documented in
docs/formats.md: a boundary, obstacles as primitives or mesh files, a robot, a default query.
The built-in 2D scenes ship in this format (``morseplan/data/*.json``).

Every value is checked for its JSON type before it is used: an object where an object belongs,
a list where a list belongs, numbers (not strings, not booleans) where numbers belong, and
``true``/``false`` only for flags; anything else is a SceneError naming the field."""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ._validate import check_input_file
from .errors import SceneError, field_error
from .geometry import Box, Capsule, Cylinder, Sphere, pose
from .robot import Robot
from .scene import Scene

FORMAT = "morseplan.scene/1"

#: The keys of a ``"kind": "urdf"`` robot entry (any other is refused: a misspelt "group"
#: would otherwise plan for the whole robot).
URDF_KEYS = frozenset({"kind", "name", "file", "srdf", "ignore_pairs", "group", "locked", "group_state"})


#: The keys of every object of a scene file (docs/formats.md); any other is refused, listing
#: these: a typo ("rpy" for "rpy_deg") would otherwise be ignored silently.
SCENE_KEYS = frozenset({"format", "name", "description", "planar", "bounds", "robot", "query", "defaults", "obstacles", "moving_obstacles"})
BOUNDS_KEYS = frozenset({"lower", "upper"})
QUERY_KEYS = frozenset({"start", "goal"})
DEFAULTS_KEYS = frozenset({"samples", "obstacle_range"})
OBSTACLE_KEYS = frozenset({"name", "shape", "xyz", "rpy_deg"})
SHAPE_KEYS = {"box": frozenset({"size"}), "sphere": frozenset({"radius"}), "cylinder": frozenset({"radius", "length"}), "capsule": frozenset({"radius", "length"}), "mesh": frozenset({"file"})}
ROBOT_KEYS = {
    "planar_box": frozenset({"kind", "name", "size"}),
    "free_box": frozenset({"kind", "name", "size"}),
    "free_chain": frozenset({"kind", "name", "links", "link_size", "limit"}),
    "urdf": URDF_KEYS,
    "pmpl": frozenset({"kind", "name", "file"}),
}


def check_keys(d: Dict[str, Any], allowed: "frozenset[str] | set[str]", where: str, what: str) -> None:
    """SceneError naming the first key of `d` not in `allowed`, listing the valid ones."""
    for key in d:
        if key not in allowed:
            raise field_error(SceneError, f"{where}.{key}" if where else str(key), d[key], f"unknown key for {what} (valid: {', '.join(sorted(allowed))})")


class _Object(dict):
    """A JSON object as parsed, remembering the keys it was given more than once."""

    duplicates: List[str]


def _pairs(pairs: List[Tuple[str, Any]]) -> "_Object":
    d = _Object()
    d.duplicates = []
    for k, v in pairs:
        if k in d:
            d.duplicates.append(k)
        d[k] = v
    return d


def _check_duplicates(v: Any, where: str, path: str) -> None:
    """SceneError naming the first key given twice in one object (JSON keeps the last value
    silently), with where it is (``obstacles[2].rpy_deg``)."""
    if isinstance(v, _Object):
        for k in v.duplicates:
            raise field_error(
                SceneError, f"{where}.{k}" if where else k, v[k], f"duplicate key in {path}: the object gives {k!r} more than once (JSON would keep the last value silently); give each key once"
            )
        for k, x in v.items():
            _check_duplicates(x, f"{where}.{k}" if where else k, path)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_duplicates(x, f"{where}[{i}]", path)


def parse_json(text: str, path: str) -> Any:
    """A scene file's JSON, refusing duplicate keys (SceneError naming the key and where)."""
    try:
        doc = json.loads(text, object_pairs_hook=_pairs)
    except (json.JSONDecodeError, SceneError):
        raise
    except ValueError as e:
        # json's own limits (an integer of more than 4,300 digits) raise a plain ValueError.
        raise field_error(SceneError, "scene file", path, f"malformed JSON: {e}") from e
    _check_duplicates(doc, "", path)
    return doc


def _obj(v: Any, where: str) -> Dict[str, Any]:
    if not isinstance(v, dict):
        raise field_error(SceneError, where, v, f"must be a JSON object, not {_kind(v)}")
    return v


def _kind(v: Any) -> str:
    if isinstance(v, dict):
        return "an object"
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean", int: "a number", float: "a number", type(None): "null"}
    return names.get(type(v), type(v).__name__)


def _get(d: Dict[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise field_error(SceneError, f"{where}.{key}", None, "missing")
    return d[key]


def _list(v: Any, where: str) -> List[Any]:
    if not isinstance(v, list):
        raise field_error(SceneError, where, v, f"must be a JSON list, not {_kind(v)}")
    return v


def _num(v: Any, where: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise field_error(SceneError, where, v, f"must be a number, not {_kind(v)}")
    try:
        f = float(v)
    except OverflowError:  # an integer beyond any float
        f = math.inf
    if not math.isfinite(f) or (positive and f <= 0):
        raise field_error(SceneError, where, v, "must be a finite number" + (" > 0" if positive else ""))
    return f


def _int(v: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise field_error(SceneError, where, v, f"must be an integer in [{lo}, {hi}]")
    return v


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise field_error(SceneError, where, v, f"must be a string, not {_kind(v)}")
    return v


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise field_error(SceneError, where, v, f"must be true or false, not {_kind(v)}")
    return v


def _vec(v: Any, n: int, where: str) -> np.ndarray:
    items = _list(v, where)
    if len(items) != n:
        raise field_error(SceneError, where, v, f"must be {n} numbers")
    return np.array([_num(x, f"{where}[{i}]") for i, x in enumerate(items)])


def _obstacle_pose(o: Dict[str, Any], where: str) -> np.ndarray:
    xyz = _vec(o.get("xyz", [0, 0, 0]), 3, f"{where}.xyz")
    rpy = np.radians(_vec(o.get("rpy_deg", [0, 0, 0]), 3, f"{where}.rpy_deg"))
    return pose(xyz, rpy)


def _add_obstacle(scene: Scene, o: Dict[str, Any], i: int, base_dir: str) -> None:
    where = f"obstacles[{i}]"
    name = _str(o.get("name", f"obstacle{i}"), f"{where}.name")
    shape = _str(_get(o, "shape", where), f"{where}.shape")
    if shape in SHAPE_KEYS:
        check_keys(o, OBSTACLE_KEYS | SHAPE_KEYS[shape], where, f"a {shape} obstacle")
    p = _obstacle_pose(o, where)
    num = lambda key: _num(_get(o, key, where), f"{where}.{key}", positive=True)  # noqa: E731
    if shape == "box":
        size = _vec(_get(o, "size", where), 3, f"{where}.size")
        scene.add_shape(name, Box((float(size[0]), float(size[1]), float(size[2]))), p)
    elif shape == "sphere":
        scene.add_shape(name, Sphere(num("radius")), p)
    elif shape == "cylinder":
        scene.add_shape(name, Cylinder(num("radius"), num("length")), p)
    elif shape == "capsule":
        scene.add_shape(name, Capsule(num("radius"), num("length")), p)
    elif shape == "mesh":
        from .pmpl import read_mesh

        path = os.path.join(base_dir, _str(_get(o, "file", where), f"{where}.file"))
        scene.add_mesh(name, read_mesh(path, SceneError), p)
    else:
        raise field_error(SceneError, f"{where}.shape", shape, "unknown shape (box, sphere, cylinder, capsule, mesh)")


def scene_from_dict(d: Any, base_dir: str = ".") -> Scene:
    d = _obj(d, "scene")
    if d.get("format") != FORMAT:
        raise field_error(SceneError, "format", d.get("format"), f"expected {FORMAT!r}")
    check_keys(d, SCENE_KEYS, "", "a scene file")
    b = _obj(_get(d, "bounds", "scene"), "bounds")
    check_keys(b, BOUNDS_KEYS, "bounds", "bounds")
    planar = _bool(d.get("planar", False), "planar")
    name = _str(d.get("name", "scene"), "name")
    scene = Scene(_vec(_get(b, "lower", "bounds"), 3, "bounds.lower"), _vec(_get(b, "upper", "bounds"), 3, "bounds.upper"), name=name, planar=planar)
    for i, o in enumerate(_list(_get(d, "obstacles", "scene"), "obstacles")):
        _add_obstacle(scene, _obj(o, f"obstacles[{i}]"), i, base_dir)
    return scene


def robot_from_dict(r: Any, base_dir: str = ".", where: str = "robot") -> Robot:
    r = _obj(r, where)
    kind = _str(_get(r, "kind", where), f"{where}.kind")
    if kind in ROBOT_KEYS:
        check_keys(r, ROBOT_KEYS[kind] | ({"bounds"} if where == "moving_obstacles" else set()), where, f"a {kind} robot")
    name = _str(r.get("name", kind), f"{where}.name")
    if kind == "planar_box":
        return Robot.planar_box(_vec(_get(r, "size", where), 3, f"{where}.size"), name=name)
    if kind == "free_box":
        return Robot.free_box(_vec(_get(r, "size", where), 3, f"{where}.size"), name=name)
    if kind == "free_chain":
        links = _int(r.get("links", 4), f"{where}.links", 1, 1000)
        limit = _num(r.get("limit", math.pi), f"{where}.limit", positive=True)
        return Robot.free_chain(links, _vec(r.get("link_size", [1.6, 0.2, 0.2]), 3, f"{where}.link_size"), limit, name=name)
    if kind == "urdf":
        pairs: List[Tuple[str, str]] = []
        for k, p in enumerate(_list(r.get("ignore_pairs", []), f"{where}.ignore_pairs")):
            pair = _list(p, f"{where}.ignore_pairs[{k}]")
            if len(pair) != 2:
                raise field_error(SceneError, f"{where}.ignore_pairs[{k}]", p, "must be two link names")
            pairs.append((_str(pair[0], f"{where}.ignore_pairs[{k}][0]"), _str(pair[1], f"{where}.ignore_pairs[{k}][1]")))
        srdf = os.path.join(base_dir, _str(r["srdf"], f"{where}.srdf")) if r.get("srdf") is not None else None
        group = None if r.get("group") is None else _str(r["group"], f"{where}.group")
        state = None if r.get("group_state") is None else _str(r["group_state"], f"{where}.group_state")
        locked = None
        if r.get("locked") is not None:
            locked = {_str(k, f"{where}.locked"): _num(v, f"{where}.locked.{k}") for k, v in _obj(r["locked"], f"{where}.locked").items()}
        return Robot.from_urdf(os.path.join(base_dir, _str(_get(r, "file", where), f"{where}.file")), srdf=srdf, ignore_pairs=pairs, group=group, locked=locked, group_state=state)
    if kind == "pmpl":
        return Robot.from_pmpl(os.path.join(base_dir, _str(_get(r, "file", where), f"{where}.file")))
    raise field_error(SceneError, f"{where}.kind", kind, "unknown robot kind (planar_box, free_box, free_chain, urdf, pmpl)")


def load(path: str) -> Tuple[Scene, Robot, Dict[str, Any]]:
    """(scene, robot, the whole document) of a scene file."""
    check_input_file("scene file", path, SceneError)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        d = parse_json(text, path)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise field_error(SceneError, "scene file", path, f"malformed JSON: {e}") from e
    except RecursionError:
        raise field_error(SceneError, "scene file", path, "malformed JSON: nested too deeply") from None
    except OSError as e:
        raise field_error(SceneError, "scene file", path, f"could not be read: {e.strerror or e}") from e
    base = os.path.dirname(os.path.abspath(path))
    d = _obj(d, "scene")
    return scene_from_dict(d, base), robot_from_dict(_get(d, "robot", "scene"), base), d


def moving_obstacles_from_dict(d: Optional[Any], base_dir: str = ".") -> Tuple[Optional[Robot], Optional[Tuple[np.ndarray, np.ndarray]]]:
    """(body robot or None, (lower, upper) bounds or None) of a scene's "moving_obstacles";
    relative files are read from `base_dir` (the scene file's folder), as the robot's are."""
    if not d:
        return None, None
    d = _obj(d, "moving_obstacles")
    body = robot_from_dict(d, base_dir, where="moving_obstacles")
    b = d.get("bounds")
    if b is None:
        return body, None
    b = _obj(b, "moving_obstacles.bounds")
    check_keys(b, BOUNDS_KEYS, "moving_obstacles.bounds", "bounds")
    bounds = (_vec(_get(b, "lower", "moving_obstacles.bounds"), 3, "moving_obstacles.bounds.lower"), _vec(_get(b, "upper", "moving_obstacles.bounds"), 3, "moving_obstacles.bounds.upper"))
    return body, bounds
