"""Roadmaps: build once per static scene, query many times."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from .errors import ConfigError, QueryError, field_error
from .path import Path
from .robot import Robot
from .scene import Scene


def as_config(q: object, field: str, dof: int) -> List[float]:
    """A configuration as a list of floats, or a QueryError naming the field."""
    try:
        arr = np.asarray(q, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise field_error(QueryError, field, q, "must be a sequence of numbers") from None
    if arr.shape[0] != dof:
        raise field_error(QueryError, field, arr.tolist(), f"has {arr.shape[0]} values but the robot has {dof} DOF")
    return arr.tolist()


def _positive_int(name: str, v: object, allow_none: bool = False) -> Optional[int]:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) <= 0:
        raise field_error(ConfigError, name, v, "must be an integer > 0")
    return int(v)


def _positive_float(name: str, v: object) -> Optional[float]:
    if v is None:
        return None
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise field_error(ConfigError, name, v, "must be a number > 0") from None
    if not np.isfinite(f) or f <= 0:
        raise field_error(ConfigError, name, v, "must be a finite number > 0")
    return f


#: Diversity rules of diverse paths (see Roadmap.diverse_paths).
DIVERSITY = ("homotopy", "signature")


def _budget(v: object) -> float:
    """A length budget (a multiple of the shortest length): a finite number >= 1."""
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise field_error(ConfigError, "budget", v, "must be a number >= 1") from None
    if not np.isfinite(f) or f < 1.0:
        raise field_error(ConfigError, "budget", v, "must be a finite number >= 1 (a multiple of the shortest length)")
    return f


def _count(name: str, v: object) -> int:
    """An integer >= 0, or a ConfigError naming the field."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < 0:
        raise field_error(ConfigError, name, v, "must be an integer >= 0")
    return int(v)


VALIDATIONS = ("certified", "resolution")


def _validation(v: object) -> str:
    if v not in VALIDATIONS:
        raise field_error(ConfigError, "validation", v, f"unknown validation mode (valid: {', '.join(VALIDATIONS)})")
    return str(v)


def _build_with_progress(args: tuple, validation: str) -> _core.RoadmapCore:
    """Run the core build in a thread (it releases the GIL) and draw its progress."""
    import threading

    from tqdm import tqdm

    prog = _core.ProgressCore()
    box: dict = {}

    def work() -> None:
        try:
            box["core"] = _core.RoadmapCore.build(*args, progress=prog, validation=validation)
        except BaseException as e:  # re-raised in the caller's thread
            box["error"] = e

    th = threading.Thread(target=work, daemon=True)
    th.start()
    stage = -1
    bar = None
    while th.is_alive():
        th.join(0.05)
        idx, name, done, total = prog.read()
        if idx != stage:
            if bar is not None:
                bar.close()
            bar = tqdm(total=max(total, 1), desc=name, leave=False, unit="", dynamic_ncols=True)
            stage = idx
        bar.n = min(done, bar.total)
        bar.refresh()
    if bar is not None:
        bar.close()
    if "error" in box:
        raise box["error"]
    return box["core"]


@dataclass(eq=False)
class Topology:
    """The discrete Morse topology of a roadmap (see docs/design.md for the definitions)."""

    obstacle_points: np.ndarray
    morse_values: np.ndarray
    morse_distance: np.ndarray
    morse_density: np.ndarray
    critical_indices: np.ndarray
    critical_points: np.ndarray
    critical_kinds: List[str]
    feasible: List[np.ndarray]
    regions: np.ndarray
    omega: float
    critical_radius: float
    uobprm_segments: int

    @property
    def num_critical(self) -> int:
        return len(self.critical_indices)

    @property
    def num_regions(self) -> int:
        r = self.regions[self.regions >= 0]
        return int(len(np.unique(r)))


class Roadmap:
    """A Vietoris-Rips roadmap of a static scene, with its Morse topology."""

    def __init__(self, core: _core.RoadmapCore, scene: Scene, robot: Robot, params: Dict[str, object]) -> None:
        self._core = core
        self.scene = scene
        self.robot = robot
        self.params = params
        self._topology: Optional[Topology] = None
        #: The file this roadmap was loaded from (None when built), and how long loading took.
        self.source: Optional[str] = None
        self.load_time_s: Optional[float] = None

    @classmethod
    def build(
        cls,
        scene: Scene,
        robot: Robot,
        samples: int = 10_000,
        seed: int = 0,
        radius: Optional[float] = None,
        *,
        neighbours: Optional[int] = None,
        resolution: Optional[Tuple[float, float]] = None,
        weights: Optional[Sequence[float]] = None,
        topology: bool = True,
        omega: Optional[float] = None,
        critical_radius: Optional[float] = None,
        obstacle_points: Optional[int] = None,
        segment_length: Optional[float] = None,
        progress: bool = False,
        validation: str = "certified",
    ) -> "Roadmap":
        """Sample ``samples`` free configurations (seeded), join those within ``radius`` (chosen
        from the data when None: the median distance to the PRM* k-th neighbour) by validated
        straight edges, and compute the Morse topology unless ``topology=False``.
        ``progress=True`` draws a progress bar on stderr while the core works.

        ``validation`` says when a motion is valid, for every motion the roadmap and its
        planners use: ``"certified"`` (default) when every point of it is proven collision-free
        (clearance against how far the robot can move; unprovable near-contacts are refused);
        ``"resolution"`` when every configuration at the resolution is (the paper's rule, used
        by the experiments). See docs/conventions.md."""
        samples = _positive_int("samples", samples)  # type: ignore[assignment]
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
            raise field_error(ConfigError, "seed", seed, "must be an integer >= 0")
        params = dict(samples=samples, seed=int(seed), radius=_positive_float("radius", radius), neighbours=_positive_int("neighbours", neighbours, True),
                      omega=_positive_float("omega", omega), critical_radius=_positive_float("critical_radius", critical_radius),
                      obstacle_points=_positive_int("obstacle_points", obstacle_points, True), segment_length=_positive_float("segment_length", segment_length),
                      topology=bool(topology), validation=_validation(validation))
        res = None
        if resolution is not None:
            if len(resolution) != 2:
                raise field_error(ConfigError, "resolution", resolution, "must be (position step, angle step)")
            res = (_positive_float("resolution[0]", resolution[0]), _positive_float("resolution[1]", resolution[1]))
        w = None if weights is None else [float(x) for x in weights]
        if w is not None and len(w) != robot.dof:
            raise field_error(ConfigError, "weights", w, f"needs {robot.dof} values")
        args = (scene.core(), robot.core(), samples, int(seed), params["radius"], params["neighbours"], res, w,
                params["topology"], params["omega"], params["critical_radius"], params["obstacle_points"], params["segment_length"])
        core = _build_with_progress(args, validation) if progress else _core.RoadmapCore.build(*args, validation=validation)
        return cls(core, scene, robot, dict(core.params()))

    # -- saved roadmaps (format: docs/formats.md)
    def save(self, path: Union[str, os.PathLike]) -> None:
        """Write the roadmap, its topology, build parameters and statistics, and the
        fingerprints of the scene, robot and configuration space it was built for, to a
        binary file (written atomically: a temporary file beside it, renamed into place)."""
        self._core.save(os.fspath(path), self.scene.name)

    @classmethod
    def load(cls, path: Union[str, os.PathLike], scene: Scene, robot: Robot) -> "Roadmap":
        """Read a roadmap saved by :meth:`save` for this scene and robot. A missing,
        truncated or corrupted file raises RoadmapFileError; a roadmap built for another
        scene, robot or configuration space raises SceneError, RobotError or ConfigError.
        Queries on the loaded roadmap give exactly the results of the roadmap saved."""
        t0 = time.perf_counter()
        core, _meta = _core.RoadmapCore.load(os.fspath(path), scene.core(), robot.core())
        params = dict(core.params())
        rm = cls(core, scene, robot, params)
        rm.source = os.fspath(path)
        rm.load_time_s = time.perf_counter() - t0
        return rm

    @property
    def fingerprints(self) -> Dict[str, int]:
        """Fingerprints (64-bit) of the scene, robot and configuration space of the roadmap."""
        w, r, s = self._core.fingerprints()
        return {"scene": w, "robot": r, "space": s}

    # -- size and timings
    @property
    def dof(self) -> int:
        return self._core.dof

    @property
    def num_vertices(self) -> int:
        return self._core.num_vertices

    @property
    def num_edges(self) -> int:
        return self._core.num_edges

    @property
    def num_components(self) -> int:
        return self._core.num_components

    @property
    def validation(self) -> str:
        """The motion validation rule: "certified" or "resolution"."""
        return self._core.validation

    @property
    def radius(self) -> float:
        """The connection radius used (the automatic choice when none was given)."""
        return self._core.radius

    @property
    def build_stats(self) -> Dict[str, float]:
        """Timings (sampling, complex, obstacle points, Morse + critical points, regions, total)
        and counts of the build."""
        return dict(self._core.stats())

    @property
    def build_time_s(self) -> float:
        return float(self._core.stats()["build_time_s"])

    @property
    def space(self) -> Dict[str, list]:
        """The configuration space: DOF kinds, bounds, metric weights and resolution."""
        return dict(self._core.space())

    def num_triangles(self) -> int:
        return self._core.num_triangles()

    def vertices(self) -> np.ndarray:
        return self._core.vertices()

    def edges(self) -> np.ndarray:
        return self._core.edges()

    def edge_lengths(self) -> np.ndarray:
        return self._core.edge_lengths()

    def components(self) -> np.ndarray:
        return self._core.components()

    # -- checks
    def is_valid(self, q: Sequence[float]) -> bool:
        return self._core.is_valid(as_config(q, "q", self.dof))

    def valid(self, configs: object) -> np.ndarray:
        """Validity of many configurations at once: (n, dof) in, n booleans out (one core call;
        far cheaper per configuration than ``is_valid`` in a loop)."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(configs, dtype=np.float64)))
        if arr.ndim != 2 or arr.shape[1] != self.dof:
            raise field_error(QueryError, "configs", arr.shape, f"must be an (n, {self.dof}) array")
        return np.asarray(self._core.valid_configs(arr))

    def motion_valid(self, a: Sequence[float], b: Sequence[float]) -> bool:
        return self._core.motion_valid(as_config(a, "a", self.dof), as_config(b, "b", self.dof))

    def distance(self, a: Sequence[float], b: Sequence[float]) -> float:
        return self._core.distance(as_config(a, "a", self.dof), as_config(b, "b", self.dof))

    # -- queries
    def query(self, start: Sequence[float], goal: Sequence[float]) -> Path:
        """Shortest path in the roadmap (A*). A path that cannot be found is a Path with
        ``success=False`` and a reason; a bad or colliding start/goal raises QueryError."""
        d = self._core.query(as_config(start, "start", self.dof), as_config(goal, "goal", self.dof))
        return Path.from_core(d) if d["success"] else Path.failed(self.dof, d["reason"])

    def diverse_paths(self, start: Sequence[float], goal: Sequence[float], k: int = 10, *, ranking: str = "paper", tolerance: float = 0.02, max_searches: Optional[int] = None, diversity: str = "homotopy", budget: float = 1.5, min_classes: int = 3) -> List[Path]:
        """Up to k diverse paths, ranked (paper's ranking: length, then node visibility within
        ``tolerance``, then edge expansiveness; or ``ranking="vertex_count"``, the authors' code).

        ``diversity="homotopy"`` (default): the paths kept first are in pairwise different
        homotopy classes and no longer than ``budget`` times the shortest; variants with new
        signatures fill the remaining slots, after them. For a planar robot the classes are
        exact (winding numbers around the obstacles, ``Path.homotopy``): the first
        min(``min_classes``, N) paths are pairwise non-homotopic, N the classes of roadmap paths
        within the budget (an exhaustive search runs when cheaper candidates give fewer;
        ``min_classes=k`` makes the first min(k, N) the cheapest classes). In other dimensions a
        candidate that can be deformed into a kept path (visibility deformation) is a variant.
        ``diversity="signature"``: the paper's plain rule, every new critical-point signature in
        cost order. An empty list when start and goal cannot be joined."""
        k = _positive_int("k", k)  # type: ignore[assignment]
        if max_searches is not None:
            max_searches = _positive_int("max_searches", max_searches)
        if diversity not in DIVERSITY:
            raise field_error(ConfigError, "diversity", diversity, f"unknown diversity (valid: {', '.join(DIVERSITY)})")
        budget = _budget(budget)
        min_classes = _count("min_classes", min_classes)
        d = self._core.diverse_paths(as_config(start, "start", self.dof), as_config(goal, "goal", self.dof), k, ranking, float(tolerance), max_searches, diversity, budget, min_classes)
        return [Path.from_core(p) for p in d["paths"]]

    def homotopy_points(self) -> Optional[np.ndarray]:
        """The points (m, 2) in the plane of a planar robot's (x, y) around which
        ``Path.homotopy`` counts winding numbers: one inside each static obstacle piece that
        blocks the robot at every orientation. None for other robots."""
        return self._core.homotopy_points()

    @property
    def topology(self) -> Topology:
        if self._topology is None:
            c = self._core
            obstacle_points = c.obstacle_points()
            idx = c.critical_indices()
            self._topology = Topology(
                obstacle_points=obstacle_points,
                morse_values=c.morse_values(),
                morse_distance=c.morse_distance(),
                morse_density=c.morse_density(),
                critical_indices=idx,
                critical_points=obstacle_points[idx] if len(idx) else np.zeros((0, self.dof)),
                critical_kinds=list(c.critical_kinds()),
                feasible=list(c.feasible()),
                regions=c.regions(),
                omega=c.omega,
                critical_radius=c.critical_radius,
                uobprm_segments=c.uobprm_segments,
            )
        return self._topology

    def __repr__(self) -> str:
        return f"Roadmap({self.num_vertices} vertices, {self.num_edges} edges, radius={self.radius:.3f})"
