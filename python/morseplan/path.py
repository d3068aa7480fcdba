"""Paths returned by queries."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np


@dataclass(eq=False)
class Path:
    """A path through configuration space.

    ``configs`` are the waypoints (n x dof); consecutive waypoints are joined by straight
    C-space segments (angles the short way round). ``vertices`` holds the roadmap vertex id of
    each waypoint (-1 for the query's start and goal). A failed query has ``success=False``,
    no waypoints and a ``reason``. Diverse paths carry their critical-point ``signature`` and,
    for planar robots, ``homotopy``: the winding numbers, around ``Roadmap.homotopy_points()``,
    of the path closed by the straight line back to its start (paths with different tuples are
    not homotopic; None for other robots).

    A planned path among moving obstacles is timed: the robot reaches waypoint k at
    ``times[k]`` and leaves it at ``departures[k]`` (later where it waits), moving at its speed
    in between.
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

    @classmethod
    def failed(cls, dof: int, reason: str) -> "Path":
        return cls(np.zeros((0, dof)), float("inf"), success=False, reason=reason)

    @classmethod
    def from_core(cls, d: dict) -> "Path":
        if not d.get("success", True):
            return cls.failed(0, d.get("reason", ""))
        return cls(
            configs=np.asarray(d["configs"]),
            length=float(d["length"]),
            vertices=np.asarray(d["vertices"], dtype=np.int64),
            signature=tuple(int(c) for c in d.get("signature", ())),
            homotopy=None if d.get("homotopy") is None else tuple(int(w) for w in d["homotopy"]),
            rank_scores=dict(d.get("rank_scores", {})),
        )

    def __len__(self) -> int:
        return len(self.configs)

    def __repr__(self) -> str:
        if not self.success:
            return f"Path(failed: {self.reason})"
        sig = f", signature={self.signature}" if self.signature else ""
        return f"Path({len(self.configs)} waypoints, length={self.length:.3f}{sig})"
