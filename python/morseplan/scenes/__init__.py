"""Built-in scenes: the project's own re-creations of the paper's environments.

``names()`` lists them; ``load(name)`` returns a :class:`BuiltinScene` with the scene, the
robot, a default query (whose straight line is blocked and which has several homotopy classes
of solutions) and the range of moving-obstacle counts the paper used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from ..errors import ConfigError, SceneError, field_error
from ..robot import Robot
from ..scene import Scene


@dataclass(eq=False)
class BuiltinScene:
    name: str
    scene: Scene
    robot: Robot
    start: np.ndarray
    goal: np.ndarray
    samples: int
    obstacle_range: Tuple[int, int]
    description: str
    #: The moving obstacles' body (None: copies of the robot).
    obstacle_robot: Optional[Robot] = None
    #: Where the moving obstacles' bases may go (None: the scene's bounds).
    obstacle_bounds: Optional[Tuple[np.ndarray, np.ndarray]] = None
    #: More moving obstacles than this is refused (a clear error rather than a crowd that cannot
    #: be placed).
    max_obstacles: int = 200
    extra: Dict[str, object] = field(default_factory=dict)

    def __iter__(self):
        # Allows: scene, robot, start, goal = morseplan.scenes.load("house")
        return iter((self.scene, self.robot, self.start, self.goal))


_REGISTRY: Dict[str, Callable[[], BuiltinScene]] = {}


def register(name: str) -> Callable:
    def deco(fn: Callable[[], BuiltinScene]) -> Callable[[], BuiltinScene]:
        _REGISTRY[name] = fn
        return fn

    return deco


def names() -> List[str]:
    """Names of the built-in scenes."""
    return list(_REGISTRY)


def load(name: str) -> BuiltinScene:
    """A built-in scene by name (see ``names()``)."""
    if name not in _REGISTRY:
        raise field_error(ConfigError, "scene", name, f"unknown built-in scene (valid: {', '.join(names())})")
    return _REGISTRY[name]()


DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")


def from_file(path: str, name: Optional[str] = None, **override) -> BuiltinScene:
    """A morseplan scene file (docs/formats.md) with its robot, default query, defaults and
    optional moving obstacles, as a :class:`BuiltinScene` (named after the file's "name")."""
    from .. import scenefile

    scene, robot, doc = scenefile.load(path)
    q = doc.get("query")
    if not isinstance(q, dict) or "start" not in q or "goal" not in q:
        raise field_error(SceneError, "query", q, f"{path}: a scene file used as a problem needs a query with a start and a goal")
    scenefile.check_keys(q, scenefile.QUERY_KEYS, "query", "a query")
    dflt = scenefile._obj(doc.get("defaults", {}), "defaults")
    scenefile.check_keys(dflt, scenefile.DEFAULTS_KEYS, "defaults", "defaults")
    start = scenefile._vec(q["start"], robot.dof, "query.start")
    goal = scenefile._vec(q["goal"], robot.dof, "query.goal")
    samples = scenefile._int(dflt.get("samples", 10_000), "defaults.samples", 1, 2**64 - 1)
    rng = scenefile._list(dflt.get("obstacle_range", [2, 10]), "defaults.obstacle_range")
    if len(rng) != 2:
        raise field_error(SceneError, "defaults.obstacle_range", rng, "must be two integers [lowest, highest]")
    lo = scenefile._int(rng[0], "defaults.obstacle_range[0]", 0, 10**6)
    hi = scenefile._int(rng[1], "defaults.obstacle_range[1]", lo, 10**6)
    body, bounds = scenefile.moving_obstacles_from_dict(doc.get("moving_obstacles"), os.path.dirname(os.path.abspath(path)))
    b = BuiltinScene(
        name=name or scene.name,
        scene=scene,
        robot=robot,
        start=start,
        goal=goal,
        samples=samples,
        obstacle_range=(lo, hi),
        description=str(doc.get("description", "")),
        obstacle_robot=body,
        obstacle_bounds=bounds,
    )
    for k, v in override.items():
        setattr(b, k, v() if callable(v) else v)
    b.max_obstacles = 4 * b.obstacle_range[1]
    return b


def _from_file(name: str, file: Optional[str] = None, **override) -> Callable[[], BuiltinScene]:
    return lambda: from_file(os.path.join(DATA, f"{file or name}.json"), name, **override)


for _name in ("house", "office", "pipes", "tabletop", "arm"):
    register(_name)(_from_file(_name))
register("pipes-hetero")(
    _from_file(
        "pipes-hetero",
        "pipes",
        obstacle_robot=lambda: Robot.free_box((2.0, 1.8, 2.0), name="block"),
        obstacle_range=(5, 70),
        description="The Pipes network with heterogeneous moving obstacles: 6-DOF rigid 2 x 1.8 x 2 blocks (the authors' boxyz agent size) around the 9-DOF chain robot.",
    )
)
