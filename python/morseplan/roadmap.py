"""Roadmaps: build once per static scene, query many times."""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Tuple, Union, cast

import numpy as np
import numpy.typing as npt

from . import _core
from ._output import check_output_path
from ._types import BuildStats, SpaceInfo
from ._validate import as_bool, as_given, as_int, as_number, as_opt_int, as_opt_number, as_path, as_real_array, check_input_file, check_name, require_instance
from .errors import ConfigError, OutputError, QueryError, RoadmapFileError, RobotError, SceneError, field_error
from .path import Path
from .robot import Robot
from .scene import Scene

DIVERSE = _core.DIVERSE_DEFAULTS
BUILD = _core.BUILD_DEFAULTS
LIMITS = _core.LIMIT_DEFAULTS


def as_config(q: npt.ArrayLike, field: str, dof: int) -> List[float]:
    """A configuration as a list of floats (real numbers only: _validate.as_real_array), or a
    QueryError naming the field."""
    arr = as_real_array(field, q, QueryError).reshape(-1)
    if arr.shape[0] != dof:
        raise field_error(QueryError, field, arr.tolist(), f"has {arr.shape[0]} values but the robot has {dof} DOF")
    return [float(x) for x in arr]


#: Motion validation rules, the default first (from the core's enum).
VALIDATIONS = tuple(_core.VALIDATIONS)


#: Diversity rules of diverse paths, the default first (see Roadmap.diverse_paths).
DIVERSITY = tuple(_core.DIVERSITIES)


def _params(p: _core.RoadmapParams) -> Dict[str, Any]:
    """``Roadmap.params``: the build parameters as given (None where the default was used)."""
    return {
        "samples": p.samples,
        "seed": p.seed,
        "radius": p.radius,
        "neighbours": p.neighbours,
        "omega": p.omega,
        "critical_radius": p.critical_radius,
        "obstacle_points": p.obstacle_points,
        "segment_length": p.segment_length,
        "topology": p.topology,
        "resolution": p.resolution,
        "weights": p.weights,
    }


def _build_with_progress(kwargs: Dict[str, Any]) -> _core.RoadmapCore:
    """Run the core build in a thread (it releases the GIL) and draw its progress; Ctrl-C in
    the waiting thread cancels the build (the core polls the progress' flag) and is re-raised
    once the build has stopped."""
    from tqdm import tqdm

    prog = _core.ProgressCore()
    box: Dict[str, Any] = {}

    def work() -> None:
        try:
            box["core"] = _core.RoadmapCore.build(progress=prog, **kwargs)
        except BaseException as e:  # re-raised in the caller's thread
            box["error"] = e

    th = threading.Thread(target=work, daemon=True)
    th.start()
    stage = -1
    bar: Any = None
    try:
        while th.is_alive():
            th.join(0.05)
            idx, name, done, total = prog.read()
            if idx != stage or bar is None:
                if bar is not None:
                    bar.close()
                bar = tqdm(total=max(total, 1), desc=name, leave=False, unit="", dynamic_ncols=True)
                stage = idx
            bar.n = min(done, bar.total)
            bar.refresh()
    except BaseException:
        prog.cancel()
        th.join()
        raise
    finally:
        if bar is not None:
            bar.close()
    if "error" in box:
        raise box["error"]
    return cast(_core.RoadmapCore, box["core"])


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

    def __init__(self, core: _core.RoadmapCore, scene: Scene, robot: Robot, params: Dict[str, Any]) -> None:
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
        samples: int = BUILD["samples"],
        seed: int = 0,
        radius: Optional[float] = None,
        *,
        neighbours: Optional[int] = None,
        resolution: Optional[Tuple[float, float]] = None,
        weights: Optional[npt.ArrayLike] = None,
        topology: bool = BUILD["topology"],
        omega: Optional[float] = None,
        critical_radius: Optional[float] = None,
        obstacle_points: Optional[int] = None,
        segment_length: Optional[float] = None,
        progress: bool = False,
        validation: str = BUILD["validation"],
        max_memory_bytes: Optional[int] = None,
        max_steps_per_edge: Optional[int] = None,
    ) -> Roadmap:
        """Sample ``samples`` free configurations (seeded), join those within ``radius`` (chosen
        from the data when None: the median distance to the k-th nearest neighbour, k =
        ``neighbours``, 1 <= k <= samples - 1, PRM*'s k by default) by validated straight edges, and compute the Morse topology unless ``topology=False``.
        ``progress=True`` draws a progress bar on stderr while the core works.

        ``validation`` says when a motion is valid, for every motion the roadmap and its
        planners use: ``"certified"`` (default) when every point of it is proven collision-free
        (clearance against how far the robot can move; unprovable near-contacts are refused);
        ``"resolution"`` when every configuration at the resolution is (the paper's rule, used
        by the experiments). See docs/conventions.md.

        Limits (docs/decisions.md, "Limits"): the build is refused with ConfigError before it
        allocates when its estimated memory exceeds ``max_memory_bytes`` (default 4 GiB) or a
        straight motion it checks (an edge at the radius, a UOBPRM segment) would take more
        than ``max_steps_per_edge`` resolution steps (default 100,000). Ctrl-C stops the build
        within a fraction of a second (KeyboardInterrupt)."""
        require_instance("scene", scene, Scene, "a morseplan Scene", SceneError)
        require_instance("robot", robot, Robot, "a morseplan Robot", RobotError)
        n = as_int("samples", samples)
        params: Dict[str, Any] = dict(
            samples=n,
            seed=as_int("seed", seed),
            radius=as_opt_number("radius", radius),
            neighbours=as_opt_int("neighbours", neighbours),
            omega=as_opt_number("omega", omega),
            critical_radius=as_opt_number("critical_radius", critical_radius),
            obstacle_points=as_opt_int("obstacle_points", obstacle_points),
            segment_length=as_opt_number("segment_length", segment_length),
            topology=as_bool("topology", topology),
            validation=check_name("validation", validation, "validation", ConfigError),
            max_memory_bytes=as_opt_int("max_memory_bytes", max_memory_bytes),
            max_steps_per_edge=as_opt_int("max_steps_per_edge", max_steps_per_edge),
        )
        res = None
        if resolution is not None:
            if isinstance(resolution, (str, bytes)) or not hasattr(resolution, "__len__") or len(resolution) != 2:
                raise field_error(ConfigError, "resolution", resolution, "must be (position step, angle step)")
            res = (as_number("resolution[0]", resolution[0]), as_number("resolution[1]", resolution[1]))
        w = None
        if weights is not None:
            w = [float(x) for x in as_real_array("weights", weights, ConfigError, "numbers").reshape(-1)]
            if len(w) != robot.dof:
                raise field_error(ConfigError, "weights", w, f"needs {robot.dof} values")
        keys = ("seed", "radius", "neighbours", "topology", "omega", "critical_radius", "obstacle_points", "segment_length", "validation", "max_memory_bytes", "max_steps_per_edge")
        kwargs: Dict[str, Any] = dict(scene=scene.core(), robot=robot.core(), samples=n, resolution=res, weights=w, **{k: params[k] for k in keys})
        given = dict(
            samples=samples,
            radius=radius,
            neighbours=neighbours,
            omega=omega,
            critical_radius=critical_radius,
            obstacle_points=obstacle_points,
            segment_length=segment_length,
            max_memory_bytes=max_memory_bytes,
            max_steps_per_edge=max_steps_per_edge,
        )
        with as_given(**given):
            core = _build_with_progress(kwargs) if as_bool("progress", progress) else _core.RoadmapCore.build(**kwargs)
        return cls(core, scene, robot, _params(core.params()))

    def require_topology(self, what: str) -> None:
        """ConfigError, before any work, when the roadmap was built with ``topology=False``:
        `what` (diverse paths, and so every RecoveryPlanner) needs the Morse topology."""
        if not self.params.get("topology", True):
            raise field_error(
                ConfigError, "topology", False, f"the roadmap has no topology (built with topology=False): {what} need it; build the roadmap with topology=True (Roadmap.query plans without it)"
            )

    # -- saved roadmaps (format: docs/formats.md)
    def save(self, path: Union[str, os.PathLike[str]]) -> None:
        """Write the roadmap, its topology, build parameters and statistics, and the
        fingerprints of the scene, robot and configuration space it was built for, to a
        binary file, with the rules of every output (morseplan._output: atomic, a symbolic
        link written through, an existing read-only file or a directory refused); OutputError
        when it cannot be written."""
        path = as_path("path", path)
        target = check_output_path("roadmap", path)
        try:
            self._core.save(target, self.scene.name)
        except RoadmapFileError as e:  # the core's write failed: an output error, not a bad file
            raise field_error(OutputError, "roadmap", os.fspath(path), str(e).split(": ", 1)[-1]) from None

    @classmethod
    def load(cls, path: Union[str, os.PathLike[str]], scene: Scene, robot: Robot) -> Roadmap:
        """Read a roadmap saved by :meth:`save` for this scene and robot. A missing,
        truncated or corrupted file raises RoadmapFileError, as does anything but a regular
        file (a FIFO, a device: refused before it is opened) and a file larger than
        ``LIMIT_DEFAULTS["max_memory_bytes"]``; a roadmap built for another
        scene, robot or configuration space raises SceneError, RobotError or ConfigError.
        Queries on the loaded roadmap give exactly the results of the roadmap saved."""
        t0 = time.perf_counter()
        path = as_path("path", path)
        require_instance("scene", scene, Scene, "a morseplan Scene", SceneError)
        require_instance("robot", robot, Robot, "a morseplan Robot", RobotError)
        # Refused before the core opens it: a FIFO would block (deaf to Ctrl-C), /dev/zero be
        # read without end, a file beyond the memory limit be read whole.
        # (A missing file is left to the core, which says so.)
        if os.path.exists(path):
            check_input_file("roadmap", path, RoadmapFileError, max_bytes=int(_core.LIMIT_DEFAULTS["max_memory_bytes"]))
        core, _meta = _core.RoadmapCore.load(path, scene.core(), robot.core())
        params = _params(core.params())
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
    def build_stats(self) -> BuildStats:
        """Timings (sampling, complex, obstacle points, Morse + critical points, regions, total)
        and counts of the build."""
        s = self._core.stats()
        return {
            "sampling_s": s.sampling_s,
            "complex_s": s.complex_s,
            "obstacle_points_s": s.obstacle_points_s,
            "morse_s": s.morse_s,
            "regions_s": s.regions_s,
            "build_time_s": s.build_time_s,
            "sample_attempts": s.sample_attempts,
            "candidate_edges": s.candidate_edges,
            "collision_checks": s.collision_checks,
            "radius": s.radius,
            "radius_auto": s.radius_auto,
        }

    @property
    def build_time_s(self) -> float:
        return float(self._core.stats().build_time_s)

    @property
    def space(self) -> SpaceInfo:
        """The configuration space: DOF kinds, bounds, metric weights and resolution."""
        s = self._core.space()
        return {"kinds": list(s.kinds), "lower": list(s.lower), "upper": list(s.upper), "weights": list(s.weights), "resolution": list(s.resolution)}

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
    def is_valid(self, q: npt.ArrayLike) -> bool:
        return self._core.is_valid(as_config(q, "q", self.dof))

    def valid(self, configs: npt.ArrayLike) -> np.ndarray:
        """Validity of many configurations at once: (n, dof) in, n booleans out (one core call;
        far cheaper per configuration than ``is_valid`` in a loop)."""
        arr = np.ascontiguousarray(np.atleast_2d(as_real_array("configs", configs, QueryError, "an (n, dof) array of numbers")))
        if arr.ndim != 2 or arr.shape[1] != self.dof:
            raise field_error(QueryError, "configs", arr.shape, f"must be an (n, {self.dof}) array")
        return np.asarray(self._core.valid_configs(arr))

    def motion_valid(self, a: npt.ArrayLike, b: npt.ArrayLike) -> bool:
        return self._core.motion_valid(as_config(a, "a", self.dof), as_config(b, "b", self.dof))

    def distance(self, a: npt.ArrayLike, b: npt.ArrayLike) -> float:
        return self._core.distance(as_config(a, "a", self.dof), as_config(b, "b", self.dof))

    def _own(self, path: Path) -> Path:
        """The path with this roadmap's DOF names and interpolator (Path.at, Path.sample), its
        roadmap edges' motions validated first (a no-op for a roadmap built here; for one read
        from a file, each edge once: RoadmapFileError for an edge through an obstacle, so a
        modified file with recomputed checksums cannot hand out such a motion)."""
        if path.success and len(path.vertices) > 1:
            bad = self._core.verify_path([int(v) for v in path.vertices])
            if bad is not None:
                raise field_error(
                    RoadmapFileError,
                    "roadmap",
                    f"edge {bad[0]}-{bad[1]}",
                    "its motion is not valid in this scene (the file does not hold the roadmap its fingerprints name: modified after it was written?)",
                )
        path.dof_names = list(self.robot.dof_names)
        path.sampler = self._core
        return path

    # -- queries
    def query(self, start: npt.ArrayLike, goal: npt.ArrayLike) -> Path:
        """Shortest path in the roadmap (A*). Where straight links cannot join the start or
        the goal to the roadmap, or join them to different components, a local tree (at most
        2,000 nodes, seeded: the same every time) grows from them until they are connected;
        its nodes are waypoints with vertex -1, and the roadmap is not changed. A path that
        cannot be found is a Path with ``success=False`` and a reason; a bad or colliding
        start/goal raises QueryError."""
        with as_given(start=start, goal=goal):
            d = self._core.query(as_config(start, "start", self.dof), as_config(goal, "goal", self.dof))
        return self._own(Path.from_core(d))

    def diverse_paths(
        self,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        k: int = DIVERSE["k"],
        *,
        ranking: str = DIVERSE["ranking"],
        tolerance: float = DIVERSE["tolerance"],
        max_searches: Optional[int] = None,
        diversity: str = DIVERSITY[0],
        budget: float = DIVERSE["budget"],
        min_classes: int = DIVERSE["min_classes"],
    ) -> List[Path]:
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
        cost order. ``max_searches`` caps the shortest-path searches (default 25 per path asked
        for). An empty list when start and goal cannot be joined. Ctrl-C stops it
        (KeyboardInterrupt)."""
        self.require_topology("diverse paths")
        kk = as_int("k", k)
        ms = as_opt_int("max_searches", max_searches)
        tol = as_number("tolerance", tolerance)
        diversity = check_name("diversity", diversity, "diversity", ConfigError)
        ranking = check_name("ranking", ranking, "ranking", ConfigError)
        with as_given(k=k, tolerance=tolerance, max_searches=max_searches, budget=budget, min_classes=min_classes):
            settings = _core.DiverseSettings(
                k=kk, ranking=ranking, tolerance=tol, max_searches=ms, diversity=diversity, budget=as_number("budget", budget), min_classes=as_int("min_classes", min_classes)
            )
        with as_given(start=start, goal=goal):
            d = self._core.diverse_paths(as_config(start, "start", self.dof), as_config(goal, "goal", self.dof), settings)
        return [self._own(Path.from_core(p)) for p in d.paths]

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
