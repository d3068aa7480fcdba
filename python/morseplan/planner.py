"""Planning among moving obstacles: T2 (the paper's recovery planner), T1 (traffic density
baseline) and full space-time replanning."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, List, Optional

import numpy as np
import numpy.typing as npt

from . import _core
from ._types import Metrics
from ._validate import as_bool, as_float, as_given, as_int, as_number, as_opt_number, as_real_array, check_name
from .errors import ConfigError, ObstacleError, field_error
from .failure import GOAL_WINDOW, diagnose, goal_blocked
from .obstacles import MovingObstacles
from .path import Path
from .result import Result, obstacle_points_2d, winding
from .roadmap import DIVERSE, DIVERSITY, Roadmap, as_config
from .timing import as_timing, as_velocity_scale, choose_speed, peak_joint_speed

if TYPE_CHECKING:
    from .online import OnlinePlanner

#: Planner names, the default first (from the core's enum).
PLANNERS = tuple(_core.PLANNERS)
PLAN = _core.PLAN_DEFAULTS


class RecoveryPlanner:
    """One query on a roadmap: connects start and goal and computes the ranked diverse paths
    once (the static part), then plans against any number of obstacle situations."""

    def __init__(
        self,
        roadmap: Roadmap,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        k: int = DIVERSE["k"],
        *,
        ranking: str = DIVERSE["ranking"],
        tolerance: float = DIVERSE["tolerance"],
        diversity: str = DIVERSITY[0],
        budget: float = DIVERSE["budget"],
        min_classes: int = DIVERSE["min_classes"],
    ) -> None:
        """``diversity``, ``budget`` and ``min_classes`` choose the diverse paths as in
        Roadmap.diverse_paths ("homotopy": pairwise different homotopy classes first;
        "signature": the paper's rule). A start or goal that straight links cannot join to the
        roadmap is joined by a local tree, as in Roadmap.query; every planner may use its nodes
        (vertex -1 in the paths)."""
        if not isinstance(roadmap, Roadmap):
            raise field_error(ConfigError, "roadmap", type(roadmap).__name__, "must be a morseplan Roadmap")
        roadmap.require_topology("RecoveryPlanner's diverse paths (every planner: t2, t1 and replan start from them)")
        kk = as_int("k", k)
        diversity = check_name("diversity", diversity, "diversity", ConfigError)
        self.roadmap = roadmap
        self.start = np.asarray(as_config(start, "start", roadmap.dof))
        self.goal = np.asarray(as_config(goal, "goal", roadmap.dof))
        self.diversity = diversity
        tol = as_number("tolerance", tolerance)
        ranking = check_name("ranking", ranking, "ranking", ConfigError)
        with as_given(k=k, tolerance=tolerance, budget=budget, min_classes=min_classes):
            settings = _core.DiverseSettings(k=kk, ranking=ranking, tolerance=tol, diversity=diversity, budget=as_number("budget", budget), min_classes=as_int("min_classes", min_classes))
        with as_given(start=start, goal=goal):
            self._q = roadmap._core.prepare_query(self.start.tolist(), self.goal.tolist(), settings)
        self.diverse = [roadmap._own(Path.from_core(d)) for d in self._q.diverse()]

    @property
    def prepare_time_s(self) -> float:
        """Time to connect the query and compute its diverse paths."""
        return self._q.prepare_time_s

    def plan(
        self,
        obstacles: MovingObstacles,
        planner: str = PLAN["planner"],
        *,
        speed: Optional[float] = None,
        velocity_scale: float = 1.0,
        timing: Optional[str] = None,
        wait: bool = PLAN["wait"],
        horizon: Optional[float] = None,
        wait_step: Optional[float] = None,
        improve_effort: float = PLAN["improve_effort"],
        fallback: bool = PLAN["fallback"],
        labels_per_node: int = PLAN["labels_per_node"],
        max_expansions: int = PLAN["max_expansions"],
        early_stop: bool = PLAN["early_stop"],
        deflect_labels: int = PLAN["deflect_labels"],
        deflect_budget: int = PLAN["deflect_budget"],
        smooth: bool = PLAN["smooth"],
        acceleration: "Optional[float | npt.ArrayLike]" = None,
    ) -> Result:
        """Plan among `obstacles` with `planner` ("t2", "t1" or "replan"); the robot moves at
        `speed` (its maximum speed, metric units per second; see below) and, with ``wait=True`` (the
        default), may stand still at roadmap vertices while bodies pass: deflection and the
        fallback are then safe-interval searches (SIPP) whose cost is the arrival time, and a
        waiting robot is kept safe while it waits. ``wait=False`` is the paper's model (uniform
        motion, never waiting), which the experiments use. Waiting planners plan arrivals up to
        `horizon` seconds and try departures `wait_step` seconds apart (both chosen from the
        problem when None). T2 with waiting first repairs each path as the robot that never
        waits does, waiting only where that fails, then looks for an earlier arrival by
        waiting with at most `improve_effort` times the collision checks that first pass made
        (the default 0.5: about 1.5x T2's time where it finds nothing earlier;
        ``float("inf")``: unbounded, the earliest arrival its deflections find; 0: no such
        search). A failure is a Result with ``success=False`` and a reason, never an
        exception.

        Deflection's search keeps up to `deflect_labels` arrival times per roadmap vertex and
        declares a segment congested after validating `deflect_budget` edges (with waiting,
        where nothing is repaired yet, after `max_expansions`: waiting is how a robot gets
        through a crowd); the space-time search (`fallback`, called when no diverse path works, and the "replan"
        planner) up to `labels_per_node`, stopping after `max_expansions`; `early_stop=False`
        scans every diverse path (same cost, slower). The obstacles must move in this
        roadmap's scene (ObstacleError otherwise); Ctrl-C stops planning (KeyboardInterrupt).

        Velocity limits: with ``timing="limits"`` (the default for a robot with joint velocity
        limits, ``Robot.velocity_limits``) the speed is min(`speed`, `velocity_scale` * min_i
        w_i v_i) over the limited DOFs (w: the roadmap's metric weights), so every joint keeps
        within `velocity_scale` times its limit on every motion; without `speed` it is that
        bound (1.0 for a robot without limits). ``timing="uniform"`` is exactly `speed`
        (default 1.0), limits or not: the paper's rule, which its experiments use. The metrics
        say the effective ``speed``, ``speed_requested``, ``timing``, ``speed_limited_by`` (the
        DOF that binds, or None) and the ``peak_joint_speed`` the plan reaches.

        Smoothing (``smooth=True``, the default; the paper's experiments turn it off): the
        plan found is shortened by straight shortcuts between its waypoints that stay valid
        among the bodies at their new times, in the plan's homotopy class, at the same speed
        (so within the velocity limits); ``metrics["smoothing"]`` gives the length and arrival
        before, the shortcuts taken and their collision checks (None when not smoothed), and
        ``metrics["smoothing_time_s"]`` its time (part of ``query_time_s``).

        Acceleration limits (``acceleration``: one number for every DOF or one per DOF, DOF
        units per second squared, ``inf`` for an unlimited DOF; None, the default, is the
        paper's uniform timing): every motion is then rest to rest, the fastest trapezoidal
        profile along its straight segment within those limits and the speed above, and the
        planners, their validation among the moving bodies, smoothing and the returned path's
        ``at`` / ``sample`` / ``to_joint_trajectory`` all use that timing. The metrics give
        ``acceleration_limits`` and the ``peak_joint_acceleration`` reached. ConfigError
        names a bad entry (``acceleration[i]``)."""
        planner = check_name("planner", planner, "planner", ConfigError)
        if not isinstance(obstacles, MovingObstacles):
            raise field_error(ObstacleError, "obstacles", type(obstacles).__name__, "must be a MovingObstacles")
        chosen = self._speed(speed, velocity_scale, timing)
        eff = chosen["speed"]
        given = dict(
            labels_per_node=labels_per_node,
            max_expansions=max_expansions,
            deflect_labels=deflect_labels,
            deflect_budget=deflect_budget,
            horizon=horizon,
            wait_step=wait_step,
            improve_effort=improve_effort,
            acceleration=acceleration,
            **({} if speed is None else {"speed": speed}),
        )
        with as_given(**given):
            d = self._q.plan(
                obstacles._core,
                planner,
                self._settings(eff, fallback, labels_per_node, max_expansions, early_stop, deflect_labels, deflect_budget, wait, horizon, wait_step, improve_effort, smooth, acceleration),
            )
        return self._result(d, obstacles, planner, chosen, bool(wait), 0.0, _acceleration(acceleration))

    @staticmethod
    def _settings(
        speed: float,
        fallback: object,
        labels_per_node: object,
        max_expansions: object,
        early_stop: object,
        deflect_labels: object,
        deflect_budget: object,
        wait: object,
        horizon: object,
        wait_step: object,
        improve_effort: object,
        smooth: object,
        acceleration: object,
    ) -> _core.PlanSettings:
        """The plan's settings as the core takes them (each argument coerced; the core judges)."""
        return _core.PlanSettings(
            speed=speed,
            fallback=as_bool("fallback", fallback),
            labels_per_node=as_int("labels_per_node", labels_per_node),
            max_expansions=as_int("max_expansions", max_expansions),
            early_stop=as_bool("early_stop", early_stop),
            deflect_labels=as_int("deflect_labels", deflect_labels),
            deflect_budget=as_int("deflect_budget", deflect_budget),
            wait=as_bool("wait", wait),
            horizon=as_opt_number("horizon", horizon),
            wait_step=as_opt_number("wait_step", wait_step),
            improve_effort=as_number("improve_effort", improve_effort),
            smooth=as_bool("smooth", smooth),
            acceleration=_acceleration(acceleration),
        )

    def online(self, obstacles: MovingObstacles, **kwargs: Any) -> "OnlinePlanner":
        """An online planner for this query (morseplan.OnlinePlanner: its keywords, e.g.
        ``t0``, ``strategy``, ``speed``, ``horizon``, ``margin``, ``tolerance``, the recovery
        budgets): plans from the start at ``t0`` against `obstacles`, then answers
        ``update(t, q, predictions)`` from a control loop."""
        from .online import OnlinePlanner

        return OnlinePlanner(self, obstacles, **kwargs)

    def _result(self, d: _core.PlanOutcome, obstacles: MovingObstacles, planner: str, chosen: "dict[str, Any]", wait: bool, t0: float, acceleration: Optional[List[float]] = None) -> Result:
        """The Result of a core plan (QueryCore.plan's) of a plan leaving the start at `t0`
        (its motions rest to rest under `acceleration` when given), its metrics computed
        here."""
        rm = self.roadmap
        eff = chosen["speed"]
        acc = None if acceleration is None else np.asarray(acceleration if len(acceleration) == rm.dof else acceleration * rm.dof, dtype=np.float64)
        path = rm._own(
            Path(
                np.asarray(d.configs),
                float(d.length),
                np.asarray(d.vertices),
                success=d.success,
                reason=d.reason,
                times=np.asarray(d.times),
                departures=np.asarray(d.departures),
                acceleration=acc,
            )
        )
        peaks = _motion_peaks(rm, path) if d.success else ([], [])
        original = self.diverse[d.original] if d.original is not None else None
        strategy = d.strategy
        failure = None if d.success else diagnose(rm, d.reason, d.failure, d.failure_body, d.failure_time, self.start, self.goal)
        if failure is not None and failure["cause"] in ("no_path", "budget"):
            first, spans = self._q.goal_occupied(obstacles._core, t0, eff, GOAL_WINDOW)
            failure = goal_blocked(first, spans, d.reason) or failure
        sm = d.smoothing
        metrics: Metrics = {
            "query_time_s": d.query_time_s,
            "prepare_time_s": d.prepare_time_s,
            "repair_time_s": d.repair_time_s,
            "build_time_s": rm.build_time_s,
            "length": d.length,
            "original_length": d.original_length if d.original_length is not None else float("nan"),
            "max_deflection": d.max_deflection,
            "collision_checks": d.collision_checks,
            "paths_tried": d.paths_tried,
            "expansions": d.expansions,
            "obstacles": len(obstacles),
            "wait": wait,
            "arrival_time_s": float(path.times[-1]) if d.success and path.times is not None else float("nan"),
            "wait_time_s": path.wait_time_s if d.success else 0.0,
            "speed": eff,
            "speed_requested": chosen["speed_requested"],
            "timing": chosen["timing"],
            "speed_limited_by": chosen["speed_limited_by"],
            "velocity_scale": chosen["velocity_scale"],
            "velocity_limits": chosen["velocity_limits"],
            "peak_joint_speed": peaks[0] if acc is not None else (peak_joint_speed(path.configs, path.times, path.departures, rm.space["kinds"]) if d.success else []),
            "acceleration_limits": None if acc is None else [float(a) if math.isfinite(a) else None for a in acc],
            "peak_joint_acceleration": peaks[1] if acc is not None else [],
            "smoothing": None if sm is None else {"length_before": sm.length_before, "arrival_before": sm.arrival_before, "shortcuts": sm.shortcuts, "collision_checks": sm.collision_checks},
            "smoothing_time_s": d.smoothing_time_s,
        }
        if rm.scene.planar and d.success:
            pts = obstacle_points_2d(rm.scene)
            xy = path.configs[:, :2]
            metrics["winding_numbers"] = {name: round(winding(xy, p), 6) for name, p in pts}
            if original is not None:
                oxy = original.configs[:, :2]
                loop = np.vstack([xy, oxy[::-1]])
                metrics["winding_change"] = {name: int(round(winding(np.vstack([loop, loop[:1]]), p))) for name, p in pts}
        return Result(
            success=bool(d.success),
            strategy=strategy,
            planner=planner,
            reason=d.reason,
            path=path,
            original=original,
            diverse=self.diverse,
            tried=[{"index": t.index, "valid": t.valid, "deflected_length": t.deflected_length, "density": t.density} for t in d.tried],
            metrics=metrics,
            speed=eff,
            scene=rm.scene,
            robot=rm.robot,
            obstacles=obstacles,
            roadmap=rm,
            failure=failure,
        )

    def _speed(self, speed: Optional[float], velocity_scale: float, timing: Optional[str]) -> "dict[str, Any]":
        """The effective speed and how it was chosen (timing.choose_speed), arguments checked."""
        rm = self.roadmap
        req = None if speed is None else as_float("speed", speed)
        return choose_speed(rm.robot, rm.space["weights"], req, as_velocity_scale(velocity_scale), as_timing(timing, rm.robot))


def _acceleration(v: object) -> Optional[List[float]]:
    """`acceleration` as the core takes it: None, or a list of numbers (one, or one per DOF;
    the core checks the values and the count, naming the field)."""
    if v is None:
        return None
    arr = as_real_array("acceleration", v, ConfigError, "a number or one number per DOF (DOF units per second squared)")
    if arr.ndim > 1:
        raise field_error(ConfigError, "acceleration", arr.shape, "must be a number or a flat list of one number per DOF")
    return [float(x) for x in arr.reshape(-1)]


def _motion_peaks(rm: Roadmap, path: Path) -> "tuple[list, list]":
    """Per DOF, the largest |velocity| and |acceleration| along a timed path, under its timing
    rule (the core's profile)."""
    if path.times is None or len(path.configs) < 2:
        return [0.0] * rm.dof, [0.0] * rm.dof
    deps = path.times if path.departures is None or len(path.departures) == 0 else path.departures
    acc = None if path.acceleration is None else [float(a) for a in path.acceleration]
    speed, accel = rm._core.motion_peaks(np.ascontiguousarray(path.configs, dtype=np.float64), [float(t) for t in path.times], [float(t) for t in deps], acc)
    return [float(x) for x in speed], [float(x) for x in accel]


def plan(
    roadmap: Roadmap, start: npt.ArrayLike, goal: npt.ArrayLike, obstacles: MovingObstacles, planner: str = PLAN["planner"], *, speed: Optional[float] = None, k: int = DIVERSE["k"], **kwargs: Any
) -> Result:
    """One-shot planning: RecoveryPlanner(roadmap, start, goal, k).plan(obstacles, planner,
    speed=speed, **kwargs) (``velocity_scale`` and ``timing`` among them)."""
    return RecoveryPlanner(roadmap, start, goal, k).plan(obstacles, planner, speed=speed, **kwargs)
