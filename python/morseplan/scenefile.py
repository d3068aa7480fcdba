"""morseplan scene files (JSON, ``"format": "morseplan.scene/1"``), documented in
docs/formats.md: a boundary, obstacles as primitives or mesh files, a robot, a default query.
The built-in 2D scenes ship in this format (``morseplan/data/*.json``)."""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict, Optional, Tuple

import numpy as np

from .errors import SceneError, field_error
from .geometry import Box, Capsule, Cylinder, Sphere, pose
from .robot import Robot
from .scene import Scene

FORMAT = "morseplan.scene/1"


def _get(d: Dict[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise field_error(SceneError, f"{where}.{key}", None, "missing")
    return d[key]


def _vec(v: Any, n: int, where: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise field_error(SceneError, where, v, f"must be {n} numbers") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise field_error(SceneError, where, v, f"must be {n} finite numbers")
    return a


def _obstacle_pose(o: Dict[str, Any], where: str) -> np.ndarray:
    xyz = _vec(o.get("xyz", [0, 0, 0]), 3, f"{where}.xyz")
    rpy = np.radians(_vec(o.get("rpy_deg", [0, 0, 0]), 3, f"{where}.rpy_deg"))
    return pose(xyz, rpy)


def scene_from_dict(d: Dict[str, Any], base_dir: str = ".") -> Scene:
    if d.get("format") != FORMAT:
        raise field_error(SceneError, "format", d.get("format"), f"expected {FORMAT!r}")
    b = _get(d, "bounds", "scene")
    scene = Scene(_vec(_get(b, "lower", "bounds"), 3, "bounds.lower"), _vec(_get(b, "upper", "bounds"), 3, "bounds.upper"), name=str(d.get("name", "scene")), planar=bool(d.get("planar", False)))
    for i, o in enumerate(_get(d, "obstacles", "scene")):
        where = f"obstacles[{i}]"
        name = str(o.get("name", f"obstacle{i}"))
        p = _obstacle_pose(o, where)
        shape = _get(o, "shape", where)
        if shape == "box":
            scene.add_shape(name, Box(tuple(_vec(_get(o, "size", where), 3, f"{where}.size"))), p)
        elif shape == "sphere":
            scene.add_shape(name, Sphere(float(_get(o, "radius", where))), p)
        elif shape == "cylinder":
            scene.add_shape(name, Cylinder(float(_get(o, "radius", where)), float(_get(o, "length", where))), p)
        elif shape == "capsule":
            scene.add_shape(name, Capsule(float(_get(o, "radius", where)), float(_get(o, "length", where))), p)
        elif shape == "mesh":
            from .pmpl import read_mesh

            path = os.path.join(base_dir, str(_get(o, "file", where)))
            scene.add_mesh(name, read_mesh(path, SceneError), p)
        else:
            raise field_error(SceneError, f"{where}.shape", shape, "unknown shape (box, sphere, cylinder, capsule, mesh)")
    return scene


def robot_from_dict(r: Dict[str, Any], base_dir: str = ".") -> Robot:
    kind = _get(r, "kind", "robot")
    name = str(r.get("name", kind))
    if kind == "planar_box":
        return Robot.planar_box(_vec(_get(r, "size", "robot"), 3, "robot.size"), name=name)
    if kind == "free_box":
        return Robot.free_box(_vec(_get(r, "size", "robot"), 3, "robot.size"), name=name)
    if kind == "free_chain":
        return Robot.free_chain(int(r.get("links", 4)), _vec(r.get("link_size", [1.6, 0.2, 0.2]), 3, "robot.link_size"), float(r.get("limit", math.pi)), name=name)
    if kind == "urdf":
        pairs = [tuple(p) for p in r.get("ignore_pairs", [])]
        srdf = os.path.join(base_dir, str(r["srdf"])) if r.get("srdf") is not None else None
        return Robot.from_urdf(os.path.join(base_dir, str(_get(r, "file", "robot"))), srdf=srdf, ignore_pairs=pairs)
    if kind == "pmpl":
        return Robot.from_pmpl(os.path.join(base_dir, str(_get(r, "file", "robot"))))
    raise field_error(SceneError, "robot.kind", kind, "unknown robot kind (planar_box, free_box, free_chain, urdf, pmpl)")


def load(path: str) -> Tuple[Scene, Robot, Dict[str, Any]]:
    """(scene, robot, the whole document) of a scene file."""
    if not os.path.isfile(path):
        raise field_error(SceneError, "scene file", path, "file not found")
    try:
        with open(path, "r", encoding="utf-8") as fh:
            d = json.load(fh)
    except json.JSONDecodeError as e:
        raise field_error(SceneError, "scene file", path, f"malformed JSON: {e}") from e
    base = os.path.dirname(os.path.abspath(path))
    return scene_from_dict(d, base), robot_from_dict(_get(d, "robot", "scene"), base), d


def moving_obstacles_from_dict(d: Optional[Dict[str, Any]]):
    """(body robot or None, (lower, upper) bounds or None) of a scene's "moving_obstacles"."""
    if not d:
        return None, None
    body = robot_from_dict(d)
    b = d.get("bounds")
    bounds = None if b is None else (_vec(_get(b, "lower", "moving_obstacles.bounds"), 3, "moving_obstacles.bounds.lower"), _vec(_get(b, "upper", "moving_obstacles.bounds"), 3, "moving_obstacles.bounds.upper"))
    return body, bounds
