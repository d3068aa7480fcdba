"""The online planner: what a robot's control loop calls every period (docs/online.md).

    online = planner.online(obstacles)          # plans from the start at t0
    while not done:
        result = online.update(t, q, predictions)  # the plan from (q, t) to the goal
        send(result.path.to_joint_trajectory(dt))

Each update keeps the plan in hand when its rest is still valid against the new predictions
(one space-time check), and otherwise re-recovers from the robot's state (Algorithms 1 and 2
from there, waiting allowed, the space-time search last) within a stated budget of collision
checks and search expansions; a robot found away from its plan is joined to the roadmap where
it is. Every plan handed out has been validated against the predictions it answers; a failed
update hands out none. The work runs in the core without the GIL."""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional

import numpy as np
import numpy.typing as npt

from . import _core
from ._types import Metrics
from ._validate import as_bool, as_given, as_int, as_number, as_opt_number, check_name
from .errors import ConfigError, ObstacleError, field_error
from .execution import percentile
from .failure import GOAL_WINDOW, diagnose, goal_blocked
from .obstacles import MovingObstacles
from .path import Path
from .result import Result
from .roadmap import as_config
from .timing import peak_joint_speed

ONLINE = _core.ONLINE_DEFAULTS
PLAN = _core.PLAN_DEFAULTS
#: What an update did: "kept" (the plan in hand is still valid), "recovered" (a new plan from
#: the robot's state), "failed" (no valid plan within the budget: none handed out), "arrived".
ANSWERS = ("kept", "recovered", "failed", "arrived")


class OnlinePlanner:
    """A query's online planner (``RecoveryPlanner.online``); see the module.

    ``update(t, q, predictions)`` takes the robot's time `t` (seconds, never going back),
    its configuration `q` (None: where its plan has it) and the latest predicted bodies (a
    MovingObstacles in absolute time, e.g. ``template.constant_velocity(...)``), and returns
    a Result whose ``path`` runs from (q, t) to the goal, timed in absolute time; its
    ``online`` dict says what the update did (docs/result-format.md)."""

    def __init__(
        self,
        planner: Any,
        obstacles: MovingObstacles,
        *,
        t0: float = 0.0,
        strategy: str = ONLINE["strategies"][0],
        speed: Optional[float] = None,
        velocity_scale: float = 1.0,
        timing: Optional[str] = None,
        wait: bool = PLAN["wait"],
        horizon: Optional[float] = None,
        margin: float = ONLINE["margin"],
        tolerance: Optional[float] = None,
        recovery_expansions: int = ONLINE["recovery_expansions"],
        recovery_checks: int = ONLINE["recovery_checks"],
        acceleration: None = None,
    ) -> None:
        from .planner import RecoveryPlanner

        if acceleration is not None:
            # Said, not ignored: re-recovering a moving robot under acceleration limits needs its
            # braking motion planned too (docs/conventions.md, "Acceleration limits").
            raise field_error(ConfigError, "acceleration", acceleration, "the online planner times motions uniformly: acceleration limits apply to RecoveryPlanner.plan only")

        if not isinstance(planner, RecoveryPlanner):
            raise field_error(ConfigError, "planner", type(planner).__name__, "must be a RecoveryPlanner")
        if not isinstance(obstacles, MovingObstacles):
            raise field_error(ObstacleError, "obstacles", type(obstacles).__name__, "must be a MovingObstacles")
        strategy = check_name("planner", strategy, "strategy", ConfigError)
        self.planner = planner
        self.strategy = strategy
        self.wait = as_bool("wait", wait)
        self.horizon = as_opt_number("horizon", horizon)
        self.margin = as_number("margin", margin)
        self.speed_choice = planner._speed(speed, velocity_scale, timing)
        self.speed = float(self.speed_choice["speed"])
        self.updates = 0
        self._last_q: Optional[np.ndarray] = None
        #: Seconds each update took (the core's own measure, GIL released).
        self.latencies_s: List[float] = []
        tol = as_opt_number("tolerance", tolerance)
        start = as_number("t0", t0)
        budgets = (as_int("recovery_expansions", recovery_expansions), as_int("recovery_checks", recovery_checks))
        try:
            with as_given(tolerance=tolerance, recovery_expansions=recovery_expansions, recovery_checks=recovery_checks, horizon=horizon, margin=margin):
                self._core, first = planner._q.online(
                    obstacles._core,
                    strategy,
                    _core.PlanSettings(speed=self.speed, wait=self.wait),
                    t0=start,
                    tolerance=tol,
                    recovery_expansions=budgets[0],
                    recovery_checks=budgets[1],
                    horizon=self.horizon,
                    margin=self.margin,
                )
        except ConfigError as e:
            # The core's names for the start time and the planner; this API says t0 and strategy.
            renamed = {"start_time": ("t0", t0), "t": ("t0", t0), "planner": ("strategy", strategy)}.get(e.field or "")
            if renamed is None:
                raise
            raise field_error(ConfigError, renamed[0], renamed[1], str(e).split(": ", 1)[-1]) from None
        #: The first plan (from the start at t0, against `obstacles`), as RecoveryPlanner.plan.
        self.first: Result = planner._result(first, obstacles, strategy, self.speed_choice, self.wait, start)

    @property
    def tolerance(self) -> float:
        """How far (configuration-space distance) the robot may be from its plan and still be
        taken to follow it; further, it is joined to the roadmap where it is."""
        return float(self._core.tolerance)

    def update(self, t: float, q: Optional[npt.ArrayLike], predictions: MovingObstacles) -> Result:
        """One control period: see the class. Bad values are ConfigError (``t``), QueryError
        (``q``) or ObstacleError (``predictions``) naming the field; a plan that cannot be repaired is a
        Result with ``success=False`` and a ``failure``, never an exception."""
        if not isinstance(predictions, MovingObstacles):
            raise field_error(ObstacleError, "predictions", type(predictions).__name__, "must be a MovingObstacles")
        rm = self.planner.roadmap
        tt = as_number("t", t)
        qq = None if q is None else as_config(q, "q", rm.dof)
        self._last_q = None if qq is None else np.asarray(qq)
        with as_given(t=t):
            u = self._core.update(tt, qq, predictions._core)
        self.updates += 1
        self.latencies_s.append(u.time_s)
        return self._result(u, predictions)

    def _result(self, u: Any, predictions: MovingObstacles) -> Result:
        rm = self.planner.roadmap
        configs = np.asarray(u.configs)
        ok = u.answer != "failed" and len(configs) > 0
        length = float(rm._core.densify(np.ascontiguousarray(configs))[1][-1]) if len(configs) > 1 else 0.0
        path = rm._own(Path(configs, length if ok else float("nan"), np.asarray(u.vertices), success=ok, reason=u.reason, times=np.asarray(u.times), departures=np.asarray(u.departures)))
        strategy = "kept" if u.answer in ("kept", "arrived") else (u.strategy or "failed")
        online: Dict[str, Any] = {
            "answer": u.answer,
            "t": u.t,
            "conflict_t": u.conflict_t,
            "off_plan": u.off_plan,
            "source": u.source,
            "update_time_s": u.time_s,
            "check_time_s": u.check_time_s,
            "recovery_time_s": u.recovery_time_s,
            "collision_checks": u.collision_checks,
            "paths_tried": u.paths_tried,
            "update": self.updates,
        }
        arrival = float(path.times[-1]) if ok and path.times is not None else float("nan")
        metrics: Metrics = {
            "query_time_s": u.time_s,
            "prepare_time_s": 0.0,
            "repair_time_s": u.recovery_time_s,
            "build_time_s": rm.build_time_s,
            "length": path.length,
            "original_length": float("nan"),
            "max_deflection": 0.0,
            "collision_checks": u.collision_checks,
            "paths_tried": u.paths_tried,
            "expansions": 0,
            "obstacles": len(predictions),
            "wait": self.wait,
            "arrival_time_s": arrival,
            "wait_time_s": path.wait_time_s if ok else 0.0,
            **self.speed_choice,  # type: ignore[typeddict-item]
            "peak_joint_speed": peak_joint_speed(path.configs, path.times, path.departures, rm.space["kinds"]) if ok and len(configs) > 1 else [],
        }
        failure = None if ok else diagnose(rm, u.reason, u.failure, u.failure_body, u.failure_time, self._where(u), self.planner.goal)
        if failure is not None and failure["cause"] in ("no_path", "budget"):
            # As RecoveryPlanner.plan says it: bodies that hold the goal for good.
            first, spans = self.planner._q.goal_occupied(predictions._core, u.t, self.speed, GOAL_WINDOW)
            failure = goal_blocked(first, spans, u.reason) or failure
        return Result(
            success=ok,
            strategy=strategy if ok else "failed",
            planner=self.strategy,
            reason=u.reason,
            path=path,
            original=None,
            diverse=self.planner.diverse,
            tried=[],
            metrics=metrics,
            speed=self.speed,
            scene=rm.scene,
            robot=rm.robot,
            obstacles=predictions,
            roadmap=rm,
            failure=failure,
            online=online,
        )

    def _where(self, u: Any) -> np.ndarray:
        """Where the robot was at an update (for a failure's diagnosis)."""
        return self._last_q if self._last_q is not None else self.planner.start

    def latency(self) -> Dict[str, float]:
        """Median, p99 and max of the updates' times so far (seconds; NaN before any) and
        their count."""
        xs = self.latencies_s
        if not xs:
            return {"median": math.nan, "p99": math.nan, "max": math.nan, "updates": 0}
        return {"median": percentile(xs, 50), "p99": percentile(xs, 99), "max": max(xs), "updates": len(xs)}
