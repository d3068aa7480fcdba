"""Moving obstacles: bodies of any robot model following timed trajectories."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import LIMIT_DEFAULTS
from ._validate import INPUT_LIMITS, as_float, as_given, as_int, as_number, as_real_array, as_vector, check_memory, check_name, require_instance
from .errors import ConfigError, ObstacleError, QueryError, field_error
from .robot import Robot
from .scene import Scene

if TYPE_CHECKING:
    from .roadmap import Roadmap

#: Repeat modes (canonical names; the core also accepts the aliases in REPEAT_ALIASES).
REPEATS = tuple(_core.REPEATS)
REPEAT_ALIASES = dict(_core.REPEAT_ALIASES)
OBSTACLES = _core.OBSTACLE_DEFAULTS


@dataclass(eq=False)
class MovingBody:
    """A body (rigid or articulated: any Robot) following timed waypoints in its own
    configuration space, linearly between them. ``repeat``: "pingpong" (back and forth, the
    paper's obstacles), "loop" (start over) or "hold" (stay at the last waypoint)."""

    name: str
    robot: Robot
    waypoints: npt.ArrayLike
    times: npt.ArrayLike
    repeat: str = "pingpong"


class MovingObstacles:
    """The moving bodies of a problem. Build from explicit waypoints, or draw them as the paper
    does with :meth:`random`."""

    def __init__(self, scene: Scene, bodies: Sequence[MovingBody], *, _core_obj: Optional[_core.ObstaclesCore] = None) -> None:
        require_instance("scene", scene, Scene, "a morseplan Scene", ObstacleError)
        self.scene = scene
        if isinstance(bodies, (str, bytes)) or not hasattr(bodies, "__iter__"):
            raise field_error(ObstacleError, "bodies", bodies, "must be a list of MovingBody")
        self.bodies = list(bodies)
        for i, b in enumerate(self.bodies):
            if not isinstance(b, MovingBody):
                raise field_error(ObstacleError, f"bodies[{i}]", b, "must be a MovingBody")
        for b in self.bodies:
            # The core's parser decides (aliases included); the body keeps the canonical name.
            b.repeat = check_name("repeat", b.repeat, f"obstacle '{b.name}'.repeat", ObstacleError)
        if _core_obj is None:
            spec = []
            seen = set()
            for b in self.bodies:
                # Traces, replays and animations key each body's motion by its name: two bodies
                # of one name would lose one body's motion there.
                if not isinstance(b.name, str):
                    raise field_error(ObstacleError, "obstacle name", b.name, "must be a string")
                if b.name in seen:
                    raise field_error(ObstacleError, f"obstacle '{b.name}'.name", b.name, "two moving bodies have this name (names must be unique: traces and animations tell bodies apart by name)")
                seen.add(b.name)
                if not isinstance(b.robot, Robot):
                    raise field_error(ObstacleError, f"obstacle '{b.name}'.robot", b.robot, "must be a morseplan Robot")
                w = np.ascontiguousarray(np.atleast_2d(as_real_array(f"obstacle '{b.name}'.waypoints", b.waypoints, ObstacleError, "a list of configurations of numbers")))
                t_arr = as_real_array(f"obstacle '{b.name}'.times", b.times, ObstacleError, "a list of times (numbers)")
                if w.ndim != 2:
                    raise field_error(ObstacleError, f"obstacle '{b.name}'.waypoints", w.shape, "must be a list of configurations (a 2-D array: waypoints x DOF)")
                if t_arr.ndim > 1:
                    raise field_error(ObstacleError, f"obstacle '{b.name}'.times", t_arr.shape, "must be a flat list of times")
                times = [float(t) for t in t_arr.reshape(-1)]
                spec.append((b.name, b.robot.core(), w, times, b.repeat))
            _core_obj = _core.ObstaclesCore.from_waypoints(scene.core(), spec)
        self._core = _core_obj

    @classmethod
    def random(
        cls,
        roadmap: Roadmap,
        count: int,
        seed: int = 0,
        *,
        speed: float = OBSTACLES["speed"],
        body: Optional[Robot] = None,
        steps: int = OBSTACLES["steps"],
        prm_samples: int = OBSTACLES["prm_samples"],
        avoid: Optional[npt.ArrayLike] = None,
        bounds: Optional[Tuple[npt.ArrayLike, npt.ArrayLike]] = None,
    ) -> MovingObstacles:
        """``count`` bodies, each walking ``steps`` random edges of a roadmap built for it over
        the static scene and going back and forth along the walk at ``speed`` (the robot's speed
        by default, 1.0). ``body`` defaults to a copy of the roadmap's robot, whose roadmap is
        then the one walked on. With ``avoid`` (the robot's start: a valid configuration of the
        roadmap's robot, QueryError otherwise), walks whose body touches the robot there before
        it could cross one roadmap edge are redrawn. ``bounds`` (lower, upper) limits where the
        bodies' bases go (default: the scene's bounds). The roadmap's limits apply to the body's
        own roadmap and to the walks; ``count`` is at most
        ``INPUT_LIMITS["max_moving_obstacles"]`` (10,000); Ctrl-C stops it (KeyboardInterrupt)."""
        # Each body costs its walk's waypoints here and a trajectory in every later check:
        # a stated limit, not a draw of 10**6 bodies that runs for minutes and fills memory.
        from .roadmap import Roadmap

        require_instance("roadmap", roadmap, Roadmap, "a morseplan Roadmap", ObstacleError)
        n = as_int("obstacles", count, cls=ObstacleError)
        if n > INPUT_LIMITS["max_moving_obstacles"]:  # a limit: a ConfigError, as all limits
            raise field_error(ConfigError, "obstacles", count, f"above the limit of {INPUT_LIMITS['max_moving_obstacles']:,} moving obstacles (INPUT_LIMITS['max_moving_obstacles'])")
        seed_ = as_int("seed", seed)
        steps_ = as_int("steps", steps, cls=ObstacleError)
        prm_n = as_int("prm_samples", prm_samples, cls=ObstacleError)
        speed_ = as_number("speed", speed, cls=ObstacleError)
        body = roadmap.robot if body is None else body
        if not isinstance(body, Robot):
            raise field_error(ObstacleError, "body", body, "must be a morseplan Robot")
        prm = roadmap._core if body is roadmap.robot and bounds is None else None
        avoid_q = None if avoid is None else as_vector("avoid", avoid, cls=QueryError)
        if bounds is not None and (isinstance(bounds, (str, bytes)) or not hasattr(bounds, "__len__") or len(bounds) != 2):
            raise field_error(ObstacleError, "bounds", bounds, "must be (lower, upper): two points of 3 coordinates")
        world = roadmap.scene if bounds is None else roadmap.scene.with_bounds(*bounds)
        with as_given(speed=speed, steps=steps, prm_samples=prm_samples):
            core = _core.ObstaclesCore.random(world.core(), body.core(), n, seed_, speed=speed_, steps=steps_, prm=prm, prm_samples=prm_n, avoid=avoid_q, robot=roadmap._core)
        bodies = [MovingBody(name, body, w, t, rep) for name, (w, t, rep) in zip(core.names(), core.trajectories())]
        return cls(roadmap.scene, bodies, _core_obj=core)

    def constant_velocity(self, t: float, now: npt.ArrayLike, before: npt.ArrayLike, dt: float, horizon: float = _core.ONLINE_DEFAULTS["constant_velocity_horizon"]) -> "MovingObstacles":
        """Predictions of these bodies from a tracker's last two observations: `before` (one
        configuration per body, in order), then `now` `dt` seconds later at time `t`; each body
        goes on at the velocity between them (angles the short way round) for `horizon`
        seconds, and is unknown after (the planners ignore it then). The bodies keep their
        names and robots; positions outside the scene's bounds are allowed (a person walking
        in). ObstacleError names a bad value."""
        n = len(self.bodies)
        rows = []
        for name, v in (("now", now), ("before", before)):
            rows.append([as_real_array(f"{name}[{i}]", c, ObstacleError, "a configuration of numbers").reshape(-1).tolist() for i, c in enumerate(_per_body(name, v, n))])
        with as_given(t=t, dt=dt, horizon=horizon):
            core = self._core.constant_velocity(as_number("t", t, cls=ObstacleError), rows[0], rows[1], as_number("dt", dt, cls=ObstacleError), as_number("horizon", horizon, cls=ObstacleError))
        bodies = [MovingBody(b.name, b.robot, w, ts, rep) for b, (w, ts, rep) in zip(self.bodies, core.trajectories())]
        return MovingObstacles(self.scene, bodies, _core_obj=core)

    def __len__(self) -> int:
        return len(self.bodies)

    def configs_at(self, t: float) -> List[np.ndarray]:
        """Configuration of every body at time t (a finite number; QueryError otherwise)."""
        tt = as_float("t", t, positive=False, cls=QueryError)
        return [np.asarray(q) for q in self._core.configs_at([tt])[0]]

    def link_poses_at(self, times: npt.ArrayLike, *, max_memory_bytes: int = LIMIT_DEFAULTS["max_memory_bytes"]) -> np.ndarray:
        """(len(times), bodies, links) of [x, y, z, qw, qx, qy, qz] (bodies must share a link
        count for the array form; otherwise use the core call). The answer's size (times x
        bodies x links x 7 x 8 bytes, and as much again while it is converted) is checked
        against ``max_memory_bytes`` (default ``_core.LIMIT_DEFAULTS``) first: ConfigError
        naming ``times`` beyond it."""
        limit = as_int("max_memory_bytes", max_memory_bytes, lo=1)
        arr = as_real_array("times", times, QueryError, "a sequence of times (numbers)").reshape(-1)
        links = sum(len(b.robot.links) for b in self.bodies)
        # The core's nested lists (a Python float per value, 32 bytes with its list slot) and
        # the array made of them: 40 bytes per value at the peak.
        estimate = int(arr.shape[0]) * links * 7 * 40
        check_memory("times", f"{arr.shape[0]:,} times", estimate, limit, f"{arr.shape[0]:,} times x {links:,} links of {len(self.bodies):,} bodies x 7 values x 40 bytes")
        if not np.all(np.isfinite(arr)):
            raise field_error(QueryError, "times", arr.tolist() if arr.shape[0] <= 10 else f"{arr.shape[0]} times", "must be finite numbers")
        return np.asarray(self._core.link_poses_at([float(x) for x in arr]))

    def __repr__(self) -> str:
        return f"MovingObstacles({len(self.bodies)} bodies)"


def _per_body(name: str, v: npt.ArrayLike, n: int) -> list:
    """One configuration per body (a sequence of n rows), else ObstacleError naming `name`."""
    try:
        rows = list(v)  # type: ignore[arg-type]
    except TypeError:
        raise field_error(ObstacleError, name, v, "must be a list of configurations, one per body") from None
    if len(rows) != n:
        raise field_error(ObstacleError, name, f"{len(rows)} configurations", f"needs one configuration per body ({n})")
    return rows
