"""Paths returned by queries."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _core
from ._validate import as_real_array
from .errors import ConfigError, QueryError, field_error

#: The most samples ``Path.sample`` (and ``to_joint_trajectory(dt)``) makes: a smaller `dt`
#: over the path's duration is refused (ConfigError) rather than filling memory.
MAX_SAMPLES = 10**7


@dataclass(eq=False)
class Path:
    """A path through configuration space.

    ``configs`` are the waypoints (n x dof); consecutive waypoints are joined by straight
    C-space segments (angles the short way round). ``vertices`` holds the roadmap vertex id of
    each waypoint (-1 for the query's start and goal, and for the nodes of a local tree that
    joined them where straight links could not: docs/decisions.md, "Local growth"). A failed
    query has ``success=False``,
    no waypoints and a ``reason``. Diverse paths carry their critical-point ``signature`` and,
    for planar robots, ``homotopy``: the winding numbers, around ``Roadmap.homotopy_points()``,
    of the path closed by the straight line back to its start (paths with different tuples are
    not homotopic; None for other robots).

    A planned path among moving obstacles is timed: the robot reaches waypoint k at
    ``times[k]`` and leaves it at ``departures[k]`` (later where it waits), moving at its speed
    in between. With ``acceleration`` (the per-DOF limits it was planned with, DOF units per
    second squared) every motion is rest to rest: it starts and ends at velocity 0 and follows
    a trapezoidal speed profile along its straight segment (docs/conventions.md, "Time and
    waiting"); without, the robot moves at constant velocity between waypoints. A timed path is a trajectory: ``at(t)`` gives the configuration and joint
    velocity at any time, ``sample(dt)`` samples it at a control rate and
    ``to_joint_trajectory()`` gives the shape of a ROS ``trajectory_msgs/JointTrajectory``.
    ``dof_names`` names the DOFs (``Robot.dof_names``) when the planner knew the robot;
    ``sampler`` is the roadmap core that interpolates the path (set by the roadmap and the
    planners; a hand-made Path without one cannot be sampled).
    """

    configs: np.ndarray
    length: float
    vertices: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    success: bool = True
    reason: str = ""
    signature: Tuple[int, ...] = ()
    homotopy: Optional[Tuple[int, ...]] = None
    rank_scores: Dict[str, float] = field(default_factory=dict)
    times: Optional[np.ndarray] = None
    departures: Optional[np.ndarray] = None
    dof_names: List[str] = field(default_factory=list)
    sampler: Any = field(default=None, repr=False)
    acceleration: Optional[np.ndarray] = None

    @property
    def waits(self) -> List[Tuple[int, float, float]]:
        """(waypoint index, arrival time, seconds waited) of every wait."""
        if self.times is None or self.departures is None:
            return []
        return [(k, float(a), float(d - a)) for k, (a, d) in enumerate(zip(self.times, self.departures)) if d > a]

    @property
    def wait_time_s(self) -> float:
        """Total time spent waiting."""
        return float(sum(w for _, _, w in self.waits))

    def timed_waypoints(self) -> Tuple[np.ndarray, np.ndarray]:
        """(configurations, times) with every wait as a repeated waypoint: the path as a
        function of time, linear between consecutive entries."""
        if self.times is None:
            raise ValueError("the path is not timed")
        deps = self.times if self.departures is None else self.departures
        qs, ts = [], []
        for q, a, d in zip(self.configs, self.times, deps):
            qs.append(q)
            ts.append(a)
            if d > a:
                qs.append(q)
                ts.append(d)
        return np.asarray(qs), np.asarray(ts)

    # -- the path as a trajectory (docs/result-format.md, "trajectory")
    def _trajectory_data(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(waypoints with waits repeated, their times, the constant joint velocity of each
        piece between consecutive entries: dq/dt, wrapping angles the short way round; 0 for a
        wait and for a piece that takes no time)."""
        if not self.success or len(self.configs) == 0:
            raise field_error(QueryError, "path", self.reason or "no waypoints", "a failed or empty path has no trajectory")
        if self.times is None or len(self.times) != len(self.configs):
            raise field_error(QueryError, "path.times", None if self.times is None else len(self.times), "the path is not timed (only planned paths among moving obstacles are)")
        if self.sampler is None:
            raise field_error(QueryError, "path.sampler", None, "the path has no roadmap to interpolate it (paths from Roadmap and the planners have one)")
        qs, ts = self.timed_waypoints()
        qs = np.ascontiguousarray(qs, dtype=np.float64)
        ts = np.asarray(ts, dtype=np.float64)
        dq = np.diff(qs, axis=0)
        wrap = np.array([k == "angle-wrap" for k in self.sampler.space().kinds], dtype=bool)
        if wrap.any():
            # The core's wrap_diff: b - a brought into [-pi, pi).
            d = dq[:, wrap]
            dq[:, wrap] = d - 2 * np.pi * np.floor((d + np.pi) / (2 * np.pi))
        dt = np.diff(ts)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(dt[:, None] > 0, dq / np.where(dt > 0, dt, 1.0)[:, None], 0.0)
        return qs, ts, v

    def _rest_to_rest_at(self, t: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) at times t of a path planned under acceleration limits
        (the core's own profile: the one the planner validated)."""
        self._trajectory_data()  # the same checks: a successful, timed path with a sampler
        assert self.times is not None and self.acceleration is not None
        deps = self.times if self.departures is None or len(self.departures) == 0 else self.departures
        pos, vel = self.sampler.sample_motion(
            np.ascontiguousarray(self.configs, dtype=np.float64), [float(x) for x in self.times], [float(x) for x in deps], [float(a) for a in self.acceleration], t.tolist()
        )
        return np.asarray(pos, dtype=np.float64), np.asarray(vel, dtype=np.float64)

    def _at(self, qs: np.ndarray, ts: np.ndarray, v: np.ndarray, t: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        pos = np.asarray(self.sampler.sample_path(qs, ts.tolist(), t.tolist()), dtype=np.float64).reshape(len(t), qs.shape[1])
        # The piece a time lies on, as the core's sample_path picks it: from the last entry at or
        # before t to the first one strictly after it (so a velocity holds from its piece's
        # start up to, not including, its end: the velocity to command from t on).
        k = np.searchsorted(ts, t, side="right")
        inside = (k > 0) & (k < len(ts))
        vel = np.zeros_like(pos)
        vel[inside] = v[k[inside] - 1]
        return pos, vel

    def at(self, t: "Union[float, npt.ArrayLike]") -> Tuple[np.ndarray, np.ndarray]:
        """(configuration, joint velocity) at time ``t`` (seconds; a number or an array of
        them: then (n, dof) arrays). The motion is the planner's: straight C-space segments at
        constant joint velocity dq/dt (wrapping angles the short way round), velocity 0 while
        the robot waits; clamped outside [times[0], times[-1]] (the first or the last
        configuration, velocity 0). At a waypoint's time the velocity is that of the motion
        leaving it (the robot reaches its speed at once: docs/conventions.md, "Time and
        waiting"), so it holds over [t_k, t_k+1) and ``sample`` integrates exactly; at the
        last time it is 0. A path planned with ``acceleration`` limits moves rest to rest: its
        velocity is continuous, 0 at every waypoint. QueryError for NaN or an untimed path."""
        arr = as_real_array("t", t, QueryError, "a number of seconds or an array of them")
        scalar = arr.ndim == 0
        flat = arr.reshape(-1)
        if np.isnan(flat).any():
            raise field_error(QueryError, "t", t, "times must not be NaN")
        if self.acceleration is not None:
            pos, vel = self._rest_to_rest_at(flat)
        else:
            qs, ts, v = self._trajectory_data()
            pos, vel = self._at(qs, ts, v, flat)
        if scalar:
            return pos[0], vel[0]
        return pos, vel

    def sample(self, dt: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, positions, velocities) every ``dt`` seconds from the path's first time, plus
        its last time (the goal, velocity 0): what a controller running at 1/dt Hz commands
        (``at`` at each time). ConfigError for a `dt` that is not a finite number > 0 or that
        would make more than MAX_SAMPLES (10**7) samples."""
        if isinstance(dt, (bool, str, bytes)):  # float("0.1") would take a string
            raise field_error(ConfigError, "dt", dt, "must be a finite number > 0")
        try:
            step = float(dt)
        except (TypeError, ValueError, OverflowError):
            raise field_error(ConfigError, "dt", dt, "must be a finite number > 0") from None
        if not (math.isfinite(step) and step > 0):
            raise field_error(ConfigError, "dt", dt, "must be a finite number > 0")
        qs, ts, v = self._trajectory_data()
        t0, t1 = float(ts[0]), float(ts[-1])
        # Samples strictly before the end (within a millionth of dt: no near-duplicate of it).
        count = (t1 - t0) / step
        if not count < MAX_SAMPLES:
            raise field_error(ConfigError, "dt", dt, f"makes more than {MAX_SAMPLES} samples over the path's {t1 - t0:g} s")
        # The start is always a sample (a dt longer than the whole motion gives start and goal).
        m = max(1, int(math.ceil(count - 1e-6))) if t1 > t0 else 0
        times = np.append(t0 + step * np.arange(m), t1)
        pos, vel = self._rest_to_rest_at(times) if self.acceleration is not None else self._at(qs, ts, v, times)
        return times, pos, vel

    def to_joint_trajectory(self, dt: Optional[float] = None) -> Dict[str, Any]:
        """The path as a ROS ``trajectory_msgs/JointTrajectory`` (numpy arrays):
        ``joint_names`` (``dof_names``; "dof0", "dof1", ... when unknown), ``positions`` and
        ``velocities`` (n x dof) and ``time_from_start`` (n, seconds from the path's first
        time).

        With ``dt`` the points are ``sample(dt)``: each velocity is the one that holds until
        the next point (``at``). With ``dt=None`` the points are the waypoints, a wait being
        two points at the same position (its arrival and its departure), and the convention
        for a point's velocity is: 0 where the robot is at rest on either side of it (the
        start, the goal, both ends of a wait), else (a corner it passes without stopping) the
        velocity of the segment leaving it. Waypoints at a repeated time are merged, the later
        kept (time_from_start increases strictly, as ROS requires). A controller that
        interpolates linearly between points follows the plan exactly; a cubic one only where
        consecutive points share a velocity: sample with a small ``dt`` for it. Planned
        without acceleration limits, the velocity jumps at waypoints. Planned with them
        (``RecoveryPlanner.plan(acceleration=...)``), every point of ``dt=None`` is a stop
        (velocity 0) and the motion between two is the trapezoidal profile the planner
        validated, which a controller interpolating the points (linearly or by cubics) does
        not reproduce in time: give such a controller ``dt`` (e.g. its control period)."""
        if dt is None and self.acceleration is not None:
            qs, ts, _ = self._trajectory_data()
            keep = np.append(ts[1:] > ts[:-1], True) if len(ts) > 1 else np.ones(1, dtype=bool)
            times, pos, vel = ts[keep], qs[keep], np.zeros_like(qs[keep])
        elif dt is not None:
            times, pos, vel = self.sample(dt)
        else:
            qs, ts, v = self._trajectory_data()
            n = len(ts)
            moving = np.any(v != 0, axis=1)  # per piece
            into = np.concatenate([[False], moving])  # moving into point i
            out = np.concatenate([moving, [False]])  # moving out of point i
            vel = np.zeros_like(qs)
            corner = into & out
            vel[corner] = v[np.flatnonzero(corner)]
            keep = np.append(ts[1:] > ts[:-1], True) if n > 1 else np.ones(1, dtype=bool)
            times, pos, vel = ts[keep], qs[keep], vel[keep]
        dof = pos.shape[1]
        names = list(self.dof_names) if len(self.dof_names) == dof else [f"dof{i}" for i in range(dof)]
        return {"joint_names": names, "positions": pos, "velocities": vel, "time_from_start": times - times[0]}

    @classmethod
    def failed(cls, dof: int, reason: str) -> "Path":
        return cls(np.zeros((0, dof)), float("inf"), success=False, reason=reason)

    @classmethod
    def from_core(cls, p: "_core.StaticPath | _core.DiverseRoute") -> "Path":
        """The Path of the core's static or diverse path."""
        if isinstance(p, _core.StaticPath) and not p.success:
            return cls.failed(int(np.asarray(p.configs).shape[1]), p.reason)
        scores: Dict[str, float] = {}
        signature: Tuple[int, ...] = ()
        homotopy: Optional[Tuple[int, ...]] = None
        if isinstance(p, _core.DiverseRoute):
            r = p.rank_scores
            scores = {"length": r.length, "visibility": r.visibility, "expansiveness": r.expansiveness, "vertices": r.vertices}
            signature = tuple(int(c) for c in p.signature)
            homotopy = None if p.homotopy is None else tuple(int(w) for w in p.homotopy)
        return cls(
            configs=np.asarray(p.configs),
            length=float(p.length),
            vertices=np.asarray(p.vertices, dtype=np.int64),
            signature=signature,
            homotopy=homotopy,
            rank_scores=scores,
        )

    def __len__(self) -> int:
        return len(self.configs)

    def __repr__(self) -> str:
        if not self.success:
            return f"Path(failed: {self.reason})"
        sig = f", signature={self.signature}" if self.signature else ""
        return f"Path({len(self.configs)} waypoints, length={self.length:.3f}{sig})"
