"""Closed-loop execution: the robot follows its plan among bodies that do not follow their
prediction, and re-recovers from where it is when the rest of its plan stops being valid
(docs/execution.md).

The loop (observe the true bodies every control period, predict them, check the rest of the
plan, re-recover) runs entirely in the core, without the GIL and without Python callbacks; the
predictor is chosen by name (``PREDICTORS``)."""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional

import numpy as np

from . import _core
from ._core import LIMIT_DEFAULTS
from ._validate import INPUT_LIMITS, as_bool, as_float, as_given, as_int, as_opt_number, check_memory
from .errors import ConfigError, ObstacleError, field_error
from .obstacles import MovingBody, MovingObstacles
from .path import Path
from .planner import PLAN, RecoveryPlanner
from .result import Result
from .timing import peak_joint_speed

#: Re-recovery strategies: "t2" (Algorithms 1 and 2 from the current state, then the
#: fallback), "replan" (SIPP from scratch in the same loop), "none" (the first plan only).
STRATEGIES = tuple(_core.EXECUTION_STRATEGIES)
#: Predictors: "retimed" (the given trajectory re-timed from the observed state) and
#: "constant-velocity" (the last observed velocity held over the horizon).
PREDICTORS = tuple(_core.PREDICTORS)
EXECUTION = _core.EXECUTION_DEFAULTS
#: How long an execution may last by default (seconds of robot time); the true bodies are
#: generated over this window.
DEFAULT_MAX_TIME = 600.0


def check_control_steps(name: str, control_period: float, max_time: float) -> int:
    """The number of control periods of an execution (max_time / control_period), checked
    against ``INPUT_LIMITS["max_control_steps"]`` (10**7) before the run: ConfigError naming
    `name` (the control period) and the count beyond it."""
    steps = max_time / control_period
    limit = INPUT_LIMITS["max_control_steps"]
    if not steps <= limit:
        raise field_error(
            ConfigError,
            name,
            control_period,
            f"max_time / control_period = {max_time:g} / {control_period:g} = {steps:.3g} control steps, above the limit of {limit:,} (INPUT_LIMITS['max_control_steps']): a longer control period or a shorter max_time",
        )
    return int(math.ceil(steps))


def truth_bytes(bodies: List[MovingBody], deviation: float, max_time: float) -> int:
    """An upper estimate of the memory of the true bodies' trajectories over [0, max_time]
    (``Execution.truth``): per body, each piece of its given trajectory (between two
    waypoints) becomes at most 3 timed waypoints ((DOF + 1) x 8 bytes each), and over
    max_time it runs through max_time x (1 + deviation) / (mean piece duration) pieces (a
    deviating body runs up to 1 + deviation times faster), all of them for a repeating body
    and those of one pass for a holding one."""
    total = 0
    for b in bodies:
        t = np.asarray(b.times, dtype=np.float64).reshape(-1)
        w = np.atleast_2d(np.asarray(b.waypoints, dtype=np.float64))
        n = max(len(t) - 1, 1)
        span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        if b.repeat == "hold" or span <= 0:
            pieces = float(n)
        else:
            pieces = max_time * (1.0 + deviation) / (span / n) + 2 * n
        total += int(min(3 * pieces + 1, 2.0**62) * (w.shape[1] + 1) * 8)
    return total


def _name(field: str, v: object, choices: "tuple[str, ...]") -> str:
    """`v` as the name the core takes (which the core judges, naming `field`)."""
    if not isinstance(v, str):
        raise field_error(ConfigError, field, v, f"must be one of {', '.join(choices)} (a string)")
    return v


def percentile(xs: List[float], q: float) -> float:
    """The q-th percentile (nearest rank) of xs; NaN when empty."""
    if not xs:
        return float("nan")
    s = sorted(xs)
    return float(s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))])


class Execution:
    """One closed-loop execution of a query among moving obstacles.

    The robot plans once against the bodies' given trajectories (``obstacles``), then follows
    its plan while the bodies really move as ``truth``: the same bodies deviating from their
    trajectories by ``deviation`` D >= 0 (speeds off by up to D, pauses and detours of a
    comparable share of the trajectory, drawn from ``seed``; D = 0 is the given motion exactly,
    see docs/execution.md). Every ``control_period`` seconds it observes the true bodies,
    predicts them (``predictor``: "retimed" or "constant-velocity", over ``horizon`` seconds,
    the predictor's default when None), checks the rest of its plan against the prediction
    and, when it is no longer valid, re-recovers from its current configuration and time with
    ``strategy``: "t2" (deflection inside the regions, waiting allowed, then the fallback),
    "replan" (the space-time search from scratch) or "none" (never). It gives up at
    ``max_time`` seconds. Each predicted body is also checked ``margin`` seconds late and early
    (default: two control periods; 0 for none), the prediction's error until the next
    observation. A re-recovery's searches stop after ``recovery_expansions`` expansions or
    ``recovery_checks`` collision checks (it must answer within about a control period); after a failed one the next is tried 1, 2, 4,
    up to 8 control periods later (after 16 failures in a row, doubling on up to 256). The
    Before anything runs, ``max_time / control_period`` must be at most
    ``INPUT_LIMITS["max_control_steps"]`` (10**7) control steps, and the true bodies'
    trajectories over ``max_time`` must fit in ``max_memory_bytes`` (default
    ``_core.LIMIT_DEFAULTS``; estimated by ``truth_bytes``): ConfigError otherwise, naming
    ``deviation`` when the given trajectories would fit (a body deviating by D runs up to
    1 + D times its speed), else ``max_time``. The
    robot's speed is chosen as in RecoveryPlanner.plan from ``speed``, ``velocity_scale`` and
    ``timing`` (its joint velocity limits hold by default) and is the same for the first plan,
    every re-recovery and the executed motion. Bad values are ConfigError (ObstacleError for
    a ``deviation`` that is not a number >= 0) naming the field and the value."""

    def __init__(
        self,
        planner: RecoveryPlanner,
        obstacles: MovingObstacles,
        *,
        deviation: float = 0.0,
        seed: int = 0,
        strategy: str = EXECUTION["strategy"],
        predictor: str = EXECUTION["predictor"],
        control_period: float = EXECUTION["control_period"],
        horizon: Optional[float] = None,
        max_time: float = DEFAULT_MAX_TIME,
        speed: Optional[float] = None,
        velocity_scale: float = 1.0,
        timing: Optional[str] = None,
        wait: bool = PLAN["wait"],
        margin: Optional[float] = None,
        recovery_expansions: int = EXECUTION["recovery_expansions"],
        recovery_checks: int = EXECUTION["recovery_checks"],
        max_memory_bytes: int = LIMIT_DEFAULTS["max_memory_bytes"],
        acceleration: None = None,
    ) -> None:
        if acceleration is not None:
            # Said, not ignored: see OnlinePlanner (the closed loop is a loop over it).
            raise field_error(ConfigError, "acceleration", acceleration, "closed-loop execution times motions uniformly: acceleration limits apply to RecoveryPlanner.plan only")
        if not isinstance(planner, RecoveryPlanner):
            raise field_error(ConfigError, "planner", type(planner).__name__, "must be a RecoveryPlanner")
        if not isinstance(obstacles, MovingObstacles):
            raise field_error(ObstacleError, "obstacles", type(obstacles).__name__, "must be a MovingObstacles")
        d = as_float("deviation", deviation, positive=False, cls=ObstacleError)
        if d < 0:
            raise field_error(ObstacleError, "deviation", deviation, "must be a finite number >= 0")
        self.planner = planner
        self.obstacles = obstacles
        self.deviation = d
        self.seed = as_int("seed", seed)
        self.strategy = _name("strategy", strategy, STRATEGIES)
        self.predictor = _name("predictor", predictor, PREDICTORS)
        self.control_period = as_float("control_period", control_period)
        self.horizon = as_opt_number("horizon", horizon)
        self.max_time = as_float("max_time", max_time)
        # Loops and allocations that max_time and control_period drive, checked before any
        # of them starts: the control loop's steps, the true bodies' trajectories.
        check_control_steps("control_period", self.control_period, self.max_time)
        limit = as_int("max_memory_bytes", max_memory_bytes, lo=1)
        need = truth_bytes(obstacles.bodies, d, self.max_time)
        # A body deviating by D runs up to 1 + D times its speed: through that many more pieces
        # of its trajectory. Blamed on the deviation when the given trajectories would fit.
        blame = ("deviation", deviation) if d > 0 and need > limit and truth_bytes(obstacles.bodies, 0.0, self.max_time) <= limit else ("max_time", self.max_time)
        check_memory(
            blame[0],
            blame[1],
            need,
            limit,
            "the true bodies' trajectories over max_time at the deviation (a body runs up to 1 + deviation times its speed): per body, 3 waypoints of (DOF + 1) x 8 bytes per piece of its trajectory it runs through",
        )
        self.speed_choice = planner._speed(speed, velocity_scale, timing)
        self.speed = float(self.speed_choice["speed"])
        self.wait = as_bool("wait", wait)
        with as_given(**({} if speed is None else {"speed": speed})):
            self._plan_settings = _core.PlanSettings(speed=self.speed, wait=self.wait)
            planner._q.check(obstacles._core, self._plan_settings)
        self.margin = as_opt_number("margin", margin)
        self.recovery_expansions = as_int("recovery_expansions", recovery_expansions)
        self.recovery_checks = as_int("recovery_checks", recovery_checks)
        # Checked by the core now, not when run() starts.
        with as_given(
            strategy=strategy,
            predictor=predictor,
            control_period=control_period,
            horizon=horizon,
            max_time=max_time,
            margin=margin,
            recovery_expansions=recovery_expansions,
            recovery_checks=recovery_checks,
        ):
            self._settings = _core.ExecutionSettings(
                strategy=self.strategy,
                predictor=self.predictor,
                control_period=self.control_period,
                horizon=self.horizon,
                max_time=self.max_time,
                margin=self.margin,
                recovery_expansions=self.recovery_expansions,
                recovery_checks=self.recovery_checks,
            )
        self._truth: Optional[MovingObstacles] = None

    @property
    def truth(self) -> MovingObstacles:
        """The bodies as they really move (timed waypoints over [0, max_time], held after)."""
        if self._truth is None:
            rm = self.planner.roadmap
            core = self.obstacles._core.deviated(rm._core, self.deviation, self.seed, self.max_time)
            bodies = [MovingBody(b.name, b.robot, w, t, rep) for b, (w, t, rep) in zip(self.obstacles.bodies, core.trajectories())]
            self._truth = MovingObstacles(self.obstacles.scene, bodies, _core_obj=core)
        return self._truth

    def run(self) -> Result:
        """Execute: a Result whose ``path`` is the executed motion, whose ``obstacles`` are the
        true bodies (so ``write_trace`` writes what really happened), and whose ``execution``
        holds success, collisions with the true bodies, the re-recoveries and the arrival
        (docs/result-format.md)."""
        truth = self.truth
        d = self.planner._q.execute(self.obstacles._core, truth._core, self._settings, self._plan_settings)
        rm = self.planner.roadmap
        configs = np.asarray(d.configs)
        length = float("nan")
        if len(configs) > 1:
            _, arc = rm._core.densify(np.ascontiguousarray(configs, dtype=np.float64))
            length = float(arc[-1])
        elif len(configs) == 1:
            length = 0.0
        times, departures = np.asarray(d.times), np.asarray(d.departures)
        executed = len(configs) > 0
        path = rm._own(Path(configs, length, -np.ones(len(configs), dtype=np.int64), success=executed, reason=d.reason, times=times, departures=departures))
        initial = d.initial
        recoveries: List[Dict[str, Any]] = [
            {
                "t": r.t,
                "strategy": r.strategy,
                "planner": self.strategy,
                "source": r.source,
                "time_s": r.time_s,
                "collision_checks": r.collision_checks,
                "arrival_time_s": r.arrival_time_s if math.isfinite(r.arrival_time_s) else None,
                "reason": r.reason,
            }
            for r in d.recoveries
        ]
        rtimes = [r.time_s for r in d.recoveries]
        execution: Dict[str, Any] = {
            "success": bool(d.success),
            "arrived": bool(d.arrived),
            "reason": d.reason,
            "deviation": self.deviation,
            "seed": self.seed,
            "strategy": self.strategy,
            "predictor": self.predictor,
            "control_period": self.control_period,
            "horizon": d.horizon,
            "margin": d.margin,
            "collisions": len(d.contacts),
            "contacts": [{"body": c.body, "t0": c.t0, "t1": c.t1} for c in d.contacts],
            "recoveries": recoveries,
            "recovery_time_s": {"median": percentile(rtimes, 50) if rtimes else None, "p99": percentile(rtimes, 99) if rtimes else None, "max": max(rtimes) if rtimes else None},
            "arrival_time_s": d.arrival_time_s if math.isfinite(d.arrival_time_s) else None,
            "planned_arrival_time_s": float(initial.times[-1]) if initial.success else None,
            "initial_strategy": initial.strategy,
            "initial_time_s": initial.repair_time_s,
            "steps": d.steps,
            "check_time_s": d.check_time_s,
        }
        metrics = {
            "query_time_s": initial.query_time_s,
            "prepare_time_s": initial.prepare_time_s,
            "repair_time_s": initial.repair_time_s,
            "build_time_s": rm.build_time_s,
            "length": length,
            "original_length": float("nan"),
            "max_deflection": 0.0,
            "collision_checks": initial.collision_checks + sum(r.collision_checks for r in d.recoveries),
            "paths_tried": initial.paths_tried,
            "expansions": initial.expansions,
            "obstacles": len(self.obstacles),
            "wait": self.wait,
            "arrival_time_s": d.arrival_time_s,
            "wait_time_s": path.wait_time_s if executed else 0.0,
            **self.speed_choice,
            "peak_joint_speed": peak_joint_speed(configs, times, departures, rm.space["kinds"]) if executed else [],
        }
        return Result(
            success=bool(d.success),
            strategy=initial.strategy,
            planner=initial.planner,
            reason=d.reason,
            path=path,
            original=None,
            diverse=self.planner.diverse,
            tried=[],
            metrics=metrics,  # type: ignore[arg-type]
            speed=self.speed,
            scene=rm.scene,
            robot=rm.robot,
            obstacles=truth,
            roadmap=rm,
            execution=execution,
        )
