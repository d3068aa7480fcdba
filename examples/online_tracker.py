"""A robot's control loop driving morseplan's online planner from a simulated tracker.

    python examples/online_tracker.py house              # or office, arm, tabletop, pipes
    python examples/online_tracker.py arm --seconds 60 --deviation 0.3 --seed 2

The bodies really move as ``Execution(...).truth``: their given motion deviating by D (speeds
off by up to D, pauses, detours). Every control period (0.1 s) a tracker observes them with
Gaussian noise, filters each body's velocity and predicts it at constant velocity over a short
horizon (``MovingObstacles.constant_velocity``); the robot calls
``online.update(t, q, predictions)`` with its time and configuration and follows the latest
valid plan it got (a failed update hands out none: it keeps the previous one). At the end the
script prints what the updates did, their latency, and the executed trajectory's size;
tests/test_online.py re-checks such a run independently (python-fcl, its own kinematics).
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

import morseplan as mp

#: Moving bodies per scene by default: the paper's largest counts, 10 cubes for the arm.
COUNTS = {"house": 10, "office": 25, "pipes": 25, "tabletop": 18, "arm": 10}


@dataclass
class Tracker:
    """Noisy observations of the true bodies and constant-velocity predictions from them,
    each body's velocity smoothed by an exponential filter (weight `alpha` on the newest), each
    body predicted `inflate` larger on every side (``Robot.inflated``): a constant velocity
    cannot foresee a turn, and until the next observation a turning body leaves its
    prediction by up to about twice its speed times the period."""

    truth: mp.MovingObstacles
    noise: float
    period: float
    horizon: float
    rng: np.random.Generator
    inflate: float = 0.0
    alpha: float = 0.5
    last: Optional[List[np.ndarray]] = None
    velocity: Optional[List[np.ndarray]] = None
    template: Optional[mp.MovingObstacles] = None

    def __post_init__(self) -> None:
        grown: Dict[int, mp.Robot] = {}
        for b in self.truth.bodies:
            grown.setdefault(id(b.robot), b.robot.inflated(self.inflate) if self.inflate > 0 else b.robot)
        bodies = [mp.MovingBody(b.name, grown[id(b.robot)], b.waypoints, b.times, b.repeat) for b in self.truth.bodies]
        self.template = mp.MovingObstacles(self.truth.scene, bodies)

    def observe(self, t: float) -> List[np.ndarray]:
        return [np.asarray(c) + self.rng.normal(0.0, self.noise, len(c)) for c in self.truth.configs_at(t)]

    def predict(self, t: float) -> mp.MovingObstacles:
        now = self.observe(t)
        if self.last is None or self.velocity is None:
            velocity = [np.zeros_like(c) for c in now]
        else:
            velocity = [self.alpha * (c - p) / self.period + (1 - self.alpha) * v for c, p, v in zip(now, self.last, self.velocity)]
        self.last, self.velocity = now, velocity
        # constant_velocity takes two observations: the one a period back is where the
        # filtered velocity says the body was.
        before = [c - v * self.period for c, v in zip(now, velocity)]
        assert self.template is not None
        return self.template.constant_velocity(t, now, before, self.period, horizon=self.horizon)


@dataclass
class Motion:
    """The motion the robot executed: waypoints with arrival and departure times (it waits at
    a waypoint from arrival to departure), as the plans it followed had them."""

    configs: List[np.ndarray] = field(default_factory=list)
    arrive: List[float] = field(default_factory=list)
    depart: List[float] = field(default_factory=list)

    def stand(self, q: np.ndarray, t0: float, t1: float) -> None:
        """Append standing at q from t0 to t1."""
        if self.configs and np.array_equal(q, self.configs[-1]):
            self.depart[-1] = t1
        else:
            self.configs.append(np.asarray(q, dtype=float))
            self.arrive.append(t0)
            self.depart.append(t1)

    def follow(self, path: mp.Path, t0: float, t1: float) -> None:
        """Append the part of `path` between times t0 and t1."""
        qs, ts = path.timed_waypoints()
        inside = (ts > t0) & (ts < t1)
        points = [(q, t) for q, t in zip(qs[inside], ts[inside])] + [(path.at(t1)[0], t1)]
        if not self.configs:
            points.insert(0, (path.at(t0)[0], t0))
        for q, t in points:
            if self.configs and np.array_equal(q, self.configs[-1]):
                self.depart[-1] = t  # standing still: a wait
            else:
                self.configs.append(np.asarray(q, dtype=float))
                self.arrive.append(t)
                self.depart.append(t)


def simulate(
    planner: mp.RecoveryPlanner,
    given: mp.MovingObstacles,
    *,
    seconds: float = 60.0,
    period: float = 0.1,
    deviation: float = 0.3,
    seed: int = 1,
    noise: float = 0.01,
    horizon: float = 2.0,
    inflate: float = 0.0,
    **online: Any,
) -> Dict[str, Any]:
    """Run the control loop for `seconds` (or until the robot arrives): the first plan against
    the given trajectories, then an update every `period` seconds from the tracker's
    predictions (bodies `inflate` larger). Returns the executed motion, the true bodies, the updates' answers and
    latency, the online planner and whether the robot arrived."""
    truth = mp.Execution(planner, given, deviation=deviation, seed=seed, max_time=seconds + 10.0).truth
    tracker = Tracker(truth, noise, period, horizon, np.random.default_rng(seed), inflate)
    op = planner.online(given, horizon=horizon, **online)
    # Without a plan (the first failed) the robot stands at its start; the updates plan from
    # there.
    plan: Optional[mp.Result] = op.first if op.first.success else None
    motion = Motion()
    answers: Counter = Counter()
    t, arrived = 0.0, False
    while t < seconds:
        q = plan.path.at(t)[0] if plan is not None else np.asarray(planner.start, dtype=float)
        r = op.update(t, q, tracker.predict(t))
        answers[r.online["answer"]] += 1
        if r.online["answer"] == "arrived":
            arrived = True
            break
        if r.success:
            plan = r
        if plan is not None:
            motion.follow(plan.path, t, t + period)
        else:
            motion.stand(q, t, t + period)
        t += period
    return {"motion": motion, "truth": truth, "answers": dict(answers), "latency": op.latency(), "online": op, "arrived": arrived, "last": plan}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default="house", help="a built-in scene (mp.scenes.names())")
    ap.add_argument("--obstacles", type=int, default=None, help="moving bodies (default: the paper's largest count for its scenes, 10 for arm)")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--deviation", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--samples", type=int, default=None, help="roadmap samples (default: the scene's)")
    args = ap.parse_args()
    b = mp.scenes.load(args.scene)
    count = args.obstacles or COUNTS.get(args.scene, b.max_obstacles)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=args.samples or b.samples, seed=args.seed)
    planner = mp.RecoveryPlanner(rm, b.start, b.goal)
    given = mp.MovingObstacles.random(rm, count, seed=args.seed, body=b.obstacle_robot, avoid=b.start, bounds=b.obstacle_bounds)
    out = simulate(planner, given, seconds=args.seconds, deviation=args.deviation, seed=args.seed)
    lat = out["latency"]
    m = out["motion"]
    print(f"{args.scene}: {count} bodies, D = {args.deviation}, {lat['updates']} updates in {m.arrive[-1]:.1f} s of robot time; arrived: {out['arrived']}")
    print(f"  answers: {out['answers']}")
    print(f"  update latency: median {1e3 * lat['median']:.3f} ms, p99 {1e3 * lat['p99']:.3f} ms, max {1e3 * lat['max']:.3f} ms")
    if out["last"] is not None:
        traj = out["last"].path.to_joint_trajectory(0.1)
        print(f"  executed {len(m.configs)} waypoints; the last plan as a 10 Hz joint trajectory: {len(traj['time_from_start'])} points of {len(traj['joint_names'])} joints")


if __name__ == "__main__":
    main()
