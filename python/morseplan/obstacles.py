"""Moving obstacles: bodies of any robot model following timed trajectories."""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np

from . import _core
from .errors import ObstacleError, field_error
from .robot import Robot
from .scene import Scene

REPEATS = ("hold", "pingpong", "loop")


@dataclass(eq=False)
class MovingBody:
    """A body (rigid or articulated: any Robot) following timed waypoints in its own
    configuration space, linearly between them. ``repeat``: "pingpong" (back and forth, the
    paper's obstacles), "loop" (start over) or "hold" (stay at the last waypoint)."""

    name: str
    robot: Robot
    waypoints: np.ndarray
    times: np.ndarray
    repeat: str = "pingpong"


class MovingObstacles:
    """The moving bodies of a problem. Build from explicit waypoints, or draw them as the paper
    does with :meth:`random`."""

    def __init__(self, scene: Scene, bodies: Sequence[MovingBody], *, _core_obj: Optional[_core.ObstaclesCore] = None) -> None:
        self.scene = scene
        self.bodies = list(bodies)
        for b in self.bodies:
            if b.repeat not in REPEATS:
                raise field_error(ObstacleError, f"obstacle '{b.name}'.repeat", b.repeat, f"valid: {', '.join(REPEATS)}")
        if _core_obj is None:
            spec = []
            for b in self.bodies:
                w = np.ascontiguousarray(np.atleast_2d(np.asarray(b.waypoints, dtype=np.float64)))
                spec.append((b.name, b.robot.core(), w, [float(t) for t in np.asarray(b.times, dtype=np.float64).reshape(-1)], b.repeat))
            _core_obj = _core.ObstaclesCore.from_waypoints(scene.core(), spec)
        self._core = _core_obj

    @classmethod
    def random(
        cls,
        roadmap,
        count: int,
        seed: int = 0,
        *,
        speed: float = 1.0,
        body: Optional[Robot] = None,
        steps: int = 30,
        prm_samples: int = 2000,
        avoid: Optional[Sequence[float]] = None,
        bounds: Optional[tuple] = None,
    ) -> "MovingObstacles":
        """``count`` bodies, each walking ``steps`` random edges of a roadmap built for it over
        the static scene and going back and forth along the walk at ``speed`` (the robot's speed
        by default, 1.0). ``body`` defaults to a copy of the roadmap's robot, whose roadmap is
        then the one walked on. With ``avoid`` (the robot's start), walks whose body touches the
        robot there before it could cross one roadmap edge are redrawn. ``bounds`` (lower, upper) limits where the bodies'
        bases go (default: the scene's bounds)."""
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise field_error(ObstacleError, "obstacles", count, "the number of moving obstacles must be an integer >= 0")
        body = body or roadmap.robot
        prm = roadmap._core if body is roadmap.robot and bounds is None else None
        avoid_q = None if avoid is None else [float(x) for x in np.asarray(avoid, dtype=np.float64).reshape(-1)]
        world = roadmap.scene if bounds is None else roadmap.scene.with_bounds(*bounds)
        core = _core.ObstaclesCore.random(world.core(), body.core(), int(count), int(seed), float(speed), int(steps), prm, int(prm_samples), avoid_q, roadmap._core if avoid_q else None)
        bodies = [MovingBody(name, body, w, t, rep) for name, (w, t, rep) in zip(core.names(), core.trajectories())]
        return cls(roadmap.scene, bodies, _core_obj=core)

    def __len__(self) -> int:
        return len(self.bodies)

    def configs_at(self, t: float) -> List[np.ndarray]:
        """Configuration of every body at time t."""
        return [np.asarray(q) for q in self._core.configs_at([float(t)])[0]]

    def link_poses_at(self, times: Sequence[float]) -> np.ndarray:
        """(len(times), bodies, links) of [x, y, z, qw, qx, qy, qz] (bodies must share a link
        count for the array form; otherwise use the core call)."""
        return np.asarray(self._core.link_poses_at([float(t) for t in times]))

    def __repr__(self) -> str:
        return f"MovingObstacles({len(self.bodies)} bodies)"
