"""Planning among moving obstacles: T2 (the paper's recovery planner), T1 (traffic density
baseline) and full space-time replanning."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .errors import ConfigError, field_error
from .obstacles import MovingObstacles
from .path import Path
from .result import Result, obstacle_points_2d, winding
from .roadmap import DIVERSITY, Roadmap, _budget, _count, as_config

PLANNERS = ("t2", "t1", "replan")


class RecoveryPlanner:
    """One query on a roadmap: connects start and goal and computes the ranked diverse paths
    once (the static part), then plans against any number of obstacle situations."""

    def __init__(self, roadmap: Roadmap, start: Sequence[float], goal: Sequence[float], k: int = 10, *, ranking: str = "paper", tolerance: float = 0.02, diversity: str = "homotopy", budget: float = 1.5, min_classes: int = 3) -> None:
        """``diversity``, ``budget`` and ``min_classes`` choose the diverse paths as in
        Roadmap.diverse_paths ("homotopy": pairwise different homotopy classes first;
        "signature": the paper's rule)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k <= 0:
            raise field_error(ConfigError, "k", k, "must be an integer > 0")
        if diversity not in DIVERSITY:
            raise field_error(ConfigError, "diversity", diversity, f"unknown diversity (valid: {', '.join(DIVERSITY)})")
        self.roadmap = roadmap
        self.start = np.asarray(as_config(start, "start", roadmap.dof))
        self.goal = np.asarray(as_config(goal, "goal", roadmap.dof))
        self.diversity = diversity
        self._q = roadmap._core.prepare_query(self.start.tolist(), self.goal.tolist(), int(k), ranking, float(tolerance), diversity, _budget(budget), _count("min_classes", min_classes))
        info = self._q.diverse_info()
        self.diverse = [
            Path(np.asarray(c), float(i["length"]), signature=tuple(i["signature"]), homotopy=None if i["homotopy"] is None else tuple(i["homotopy"]))
            for c, i in zip(self._q.diverse_configs(), info)
        ]

    @property
    def prepare_time_s(self) -> float:
        """Time to connect the query and compute its diverse paths."""
        return self._q.prepare_time_s

    def plan(self, obstacles: MovingObstacles, planner: str = "t2", *, speed: float = 1.0, wait: bool = True, horizon: Optional[float] = None, wait_step: Optional[float] = None, fallback: bool = True, labels_per_node: int = 3, max_expansions: int = 200_000, early_stop: bool = True, deflect_labels: int = 1, deflect_budget: int = 2000) -> Result:
        """Plan among `obstacles` with `planner` ("t2", "t1" or "replan"); the robot moves at
        `speed` (its maximum speed, metric units per second) and, with ``wait=True`` (the
        default), may stand still at roadmap vertices while bodies pass: deflection and the
        fallback are then safe-interval searches (SIPP) whose cost is the arrival time, and a
        waiting robot is kept safe while it waits. ``wait=False`` is the paper's model (uniform
        motion, never waiting), which the experiments use. Waiting planners plan arrivals up to
        `horizon` seconds and try departures `wait_step` seconds apart (both chosen from the
        problem when None). A failure is a Result with ``success=False`` and a reason, never an
        exception.

        Deflection's search keeps up to `deflect_labels` arrival times per roadmap vertex and
        declares a segment congested after validating `deflect_budget` edges; the
        space-time search (`fallback`, called when no diverse path works, and the "replan"
        planner) up to `labels_per_node`, stopping after `max_expansions`; `early_stop=False`
        scans every diverse path (same cost, slower)."""
        if planner not in PLANNERS:
            raise field_error(ConfigError, "planner", planner, f"unknown planner (valid: {', '.join(PLANNERS)})")
        d = self._q.plan(obstacles._core, planner, float(speed), bool(fallback), int(labels_per_node), int(max_expansions), bool(early_stop), int(deflect_labels), int(deflect_budget), bool(wait),
                         None if horizon is None else float(horizon), None if wait_step is None else float(wait_step))
        rm = self.roadmap
        path = Path(np.asarray(d["configs"]), float(d["length"]), np.asarray(d["vertices"]), success=d["success"], reason=d["reason"], times=np.asarray(d["times"]), departures=np.asarray(d["departures"]))
        original = self.diverse[d["original"]] if d["original"] is not None else None
        metrics = {
            "query_time_s": d["query_time_s"],
            "prepare_time_s": d["prepare_time_s"],
            "repair_time_s": d["repair_time_s"],
            "build_time_s": rm.build_time_s,
            "length": d["length"],
            "original_length": d["original_length"] if d["original_length"] is not None else float("nan"),
            "max_deflection": d["max_deflection"],
            "collision_checks": d["collision_checks"],
            "paths_tried": d["paths_tried"],
            "expansions": d["expansions"],
            "obstacles": len(obstacles),
            "wait": bool(wait),
            "arrival_time_s": float(path.times[-1]) if d["success"] else float("nan"),
            "wait_time_s": path.wait_time_s if d["success"] else 0.0,
        }
        if rm.scene.planar and d["success"]:
            pts = obstacle_points_2d(rm.scene)
            xy = path.configs[:, :2]
            metrics["winding_numbers"] = {name: round(winding(xy, p), 6) for name, p in pts}
            if original is not None:
                oxy = original.configs[:, :2]
                loop = np.vstack([xy, oxy[::-1]])
                metrics["winding_change"] = {name: int(round(winding(np.vstack([loop, loop[:1]]), p))) for name, p in pts}
        return Result(
            success=bool(d["success"]),
            strategy=d["strategy"],
            planner=planner,
            reason=d["reason"],
            path=path,
            original=original,
            diverse=self.diverse,
            tried=[dict(t) for t in d["tried"]],
            metrics=metrics,
            speed=float(speed),
            scene=rm.scene,
            robot=rm.robot,
            obstacles=obstacles,
            roadmap=rm,
        )


def plan(roadmap: Roadmap, start: Sequence[float], goal: Sequence[float], obstacles: MovingObstacles, planner: str = "t2", *, speed: float = 1.0, k: int = 10, **kwargs) -> Result:
    """One-shot planning: RecoveryPlanner(roadmap, start, goal, k).plan(obstacles, planner)."""
    return RecoveryPlanner(roadmap, start, goal, k).plan(obstacles, planner, speed=speed, **kwargs)
