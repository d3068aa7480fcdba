"""Crowds (issue #22, item 4): the built-in `arm` and a mesh arm (example-robot-data's UR5 in
benches/robots.py's cell) among 10, 30, 100 and 300 moving spheres, planned from scratch by T2
(never waits), T2 with waiting and SIPP (the "replan" planner with waiting); every returned path
re-checked by the independent checker (tests/independent.py).

    python benches/crowds.py                                  # the full run (9-10 min on 2 cores)
    python benches/crowds.py --counts 10,30 --seeds 1         # a smoke run
    python benches/crowds.py --arms ur5 --mesh-samples 3000 --spare-base --out DIR

The crowd: spheres of radius 5 to 10 cm (drawn from 11 radii 0.5 cm apart, so that the
independent checker's geometry is prepared once per radius) in the arm's workspace box: the
bounding box of the arm's link origins over its roadmap's vertices, widened by the largest
radius and clipped to the scene's bounds. A sphere starts at a uniform position clear of the
static scene, moves straight at a uniform random velocity (|v| <= 0.35 m/s per axis) and
reflects off the box's walls (its surface stays in the box; it passes through the static
obstacles); its trajectory is timed waypoints, one at every bounce, for 20 s, then it holds its
last position. A sphere that touches the arm at its start during the first 3 s, or at its goal
from 15 s on, is drawn again ("start clear for 3 s, goal from 15 s on"). That test is the
independent checker's (python-fcl against the arm's own geometry placed by
tests/independent.py's kinematics), sampled every 50 ms with the sphere grown by the farthest it
moves in 25 ms, so a contact between samples is caught too. The crowds of one seed are nested:
the first 10 spheres of the crowd of 30 are the crowd of 10.

A sphere that crosses the arm's base (the links that never move) leaves no safe configuration
at that time, so its crowd has no plan whatever the planner; the issue's rules keep such
spheres, and the report counts the crowds that have one. ``--spare-base`` redraws them too.

Per arm, count, seed and planner: success, wall time of the plan() call, arrival time, the
robot-body checks the planner made (the result's metrics["collision_checks"]) and the
re-check's verdict (colliding configurations among the bodies, endpoints). A plan is given
``--max-expansions`` (plan()'s default, 200,000) and ``--plan-cap-s`` seconds of wall time; a
plan stopped by the cap is "no plan" at that time. One roadmap per arm serves every count and
seed; the robot moves at plan()'s default speed (its velocity limits). Reported: medians over
the seeds (wall time over all plans, failures at their time; arrival over the solved ones), CSV
and markdown in ``--out``, a log-log plot of time and checks against bodies, and the log-log
slope of the median time and checks between 30 and 300 bodies.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

import morseplan as mp  # noqa: E402
from common import machine  # noqa: E402
from independent import FclChecker, SpaceTimeChecker, forward_kinematics, timed_motion, wrapping_dofs  # noqa: E402
from morseplan.timing import as_timing, choose_speed  # noqa: E402
from robots import Budget, Deadline, cell_for, problems  # noqa: E402

ARMS = ("arm", "ur5")
#: (label, core planner, wait)
PLANNERS = (("t2", "t2", False), ("t2-wait", "t2", True), ("sipp", "replan", True))
RADII = np.round(np.arange(0.05, 0.1001, 0.005), 4)
MAX_AXIS_SPEED = 0.35
DURATION = 20.0
START_CLEAR_UNTIL = 3.0
GOAL_CLEAR_FROM = 15.0
CLEARANCE_DT = 0.05
#: The farthest a sphere moves in half a clearance sample (|v| <= 0.35 per axis).
CLEARANCE_MARGIN = MAX_AXIS_SPEED * np.sqrt(3) * CLEARANCE_DT / 2
COLUMNS = [
    "arm",
    "samples",
    "bodies",
    "seed",
    "planner",
    "success",
    "capped",
    "plan_s",
    "arrival_s",
    "collision_checks",
    "expansions",
    "strategy",
    "recheck_configs",
    "recheck_collisions",
    "invalid",
    "redraws",
    "start_touched",
    "base_hit",
    "reason",
]


@dataclass
class Arm:
    name: str
    scene: mp.Scene
    robot: mp.Robot
    start: np.ndarray
    goal: np.ndarray
    roadmap: mp.Roadmap
    box: Tuple[np.ndarray, np.ndarray]


# ----------------------------------------------------------------------------- arms


def workspace_box(rm: mp.Roadmap, robot: mp.Robot, scene: mp.Scene) -> Tuple[np.ndarray, np.ndarray]:
    """The bounding box of the arm's link origins over the roadmap's vertices, widened by the
    largest sphere radius (a sphere there can still touch the arm), within the scene."""
    origins = np.asarray(robot.core().link_poses_xyzq(rm.vertices()))[:, :, :3].reshape(-1, 3)
    lo = np.maximum(origins.min(axis=0) - RADII[-1], scene.lower)
    hi = np.minimum(origins.max(axis=0) + RADII[-1], scene.upper)
    return lo, hi


def builtin_arm(samples: int, seed: int) -> Arm:
    b = mp.scenes.load("arm")
    rm = mp.Roadmap.build(b.scene, b.robot, samples=samples, seed=seed)
    return Arm("arm", b.scene, b.robot, np.asarray(b.start), np.asarray(b.goal), rm, workspace_box(rm, b.robot, b.scene))


def mesh_arm(samples: int, seed: int) -> Arm:
    """UR5 in benches/robots.py's cell, its query chosen as robots.py's T2 chooses it."""
    urdf, srdf = mp.robots.example_robot_data("ur5")
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    scene, _ = cell_for(robot)
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=seed)
    pair = problems(rm, 1, seed=7)
    if not pair:
        raise SystemExit("crowds.py: the UR5 roadmap has no two vertices in one component")
    start, goal = pair[0]
    return Arm("ur5", scene, robot, np.asarray(start), np.asarray(goal), rm, workspace_box(rm, robot, scene))


# ----------------------------------------------------------------------------- bouncing spheres


def sphere_robot(radius: float) -> mp.Robot:
    """A free-flying ball (x, y, z, roll, pitch, yaw; the angles stay 0)."""
    return mp.Robot(f"ball{1000 * radius:g}mm", "free", [mp.Link("ball", [mp.Placed(mp.Sphere(float(radius)))])])


def reflected(x0: float, v: float, lo: float, hi: float, t: np.ndarray) -> np.ndarray:
    """Position at times t of a point moving at v from x0 and reflecting off lo and hi: the
    straight motion folded into [lo, hi] (a triangle wave)."""
    span = hi - lo
    u = np.mod(x0 - lo + v * np.asarray(t, dtype=float), 2 * span)
    return lo + np.where(u <= span, u, 2 * span - u)


def bounce_times(x0: float, v: float, lo: float, hi: float, duration: float) -> np.ndarray:
    """Times in (0, duration) at which the point hits a wall: the unfolded coordinate
    x0 - lo + v t crosses a multiple of the span."""
    if v == 0:
        return np.zeros(0)
    span = hi - lo
    reach = abs(v) * duration / span + 2
    k = np.arange(-np.ceil(reach), np.ceil(reach) + 1)
    t = (k * span - (x0 - lo)) / v
    return t[(t > 0) & (t < duration)]


def bouncing_waypoints(x0: np.ndarray, v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(waypoints n x 6, times): the centre at 0, at every bounce on any axis and at
    DURATION; straight in between, so linear interpolation of the waypoints is exact."""
    ts = np.unique(np.concatenate([[0.0, DURATION]] + [bounce_times(x0[k], v[k], lo[k], hi[k], DURATION) for k in range(3)]))
    xyz = np.stack([reflected(x0[k], v[k], lo[k], hi[k], ts) for k in range(3)], axis=1)
    return np.hstack([xyz, np.zeros((len(ts), 3))]), ts


class ArmClearance:
    """The independent checker's tests between spheres and the arm standing at its start or
    goal, or its base alone ("start", "goal", "base": python-fcl against the arm's own
    geometry, placed by tests/independent.py's kinematics as static obstacles, once per pose),
    and of a sphere's start against the static scene. One checker is kept per radius: building
    one for a mesh arm costs tens of milliseconds, and there are 11 radii."""

    def __init__(self, arm: Arm):
        self.scene = arm.scene
        links = range(len(arm.robot.links))
        self.poses = {"start": self._posed(arm, arm.start, links), "goal": self._posed(arm, arm.goal, links), "base": self._posed(arm, arm.start, fixed_links(arm))}
        self._checkers: Dict[Tuple[str, float], FclChecker] = {}

    @staticmethod
    def _posed(arm: Arm, q: np.ndarray, links: Sequence[int]) -> mp.Scene:
        poses = forward_kinematics(arm.robot, q)
        chosen = [(k, arm.robot.links[k]) for k in links if arm.robot.links[k].geometry]
        return mp.Scene(arm.scene.lower, arm.scene.upper, [mp.Obstacle(link.name, list(link.geometry), poses[k]) for k, link in chosen])

    def _checker(self, where: str, radius: float) -> FclChecker:
        key = (where, radius)
        if key not in self._checkers:
            # Clearance of the start and goal must hold between samples too: the sphere grows by
            # the sampling margin. The static scene is tested at one instant, and a sampled
            # contact with the base must be a real one (it proves that no plan exists): there
            # the sphere keeps its size.
            scene = self.scene if where == "static" else self.poses[where]
            r = radius + CLEARANCE_MARGIN if where in ("start", "goal") else radius
            self._checkers[key] = FclChecker(scene, sphere_robot(r))
        return self._checkers[key]

    def free_at_start(self, radius: float, x0: np.ndarray) -> bool:
        return not self._checker("static", radius).collides(np.concatenate([x0, np.zeros(3)]))

    def touching(self, where: str, radius: float, waypoints: np.ndarray, times: np.ndarray, t0: float, t1: float) -> np.ndarray:
        """Per sample (every CLEARANCE_DT over [t0, t1]): does the sphere touch the arm standing
        at `where` ("start" or "goal"), or its base ("base")?"""
        chk = self._checker(where, radius)
        ts = np.linspace(t0, t1, int(round((t1 - t0) / CLEARANCE_DT)) + 1)
        centres = np.stack([np.interp(ts, times, waypoints[:, k]) for k in range(3)], axis=1)
        return np.array([chk.collides(np.concatenate([c, np.zeros(3)])) for c in centres], dtype=bool)

    def clear_of_arm(self, radius: float, waypoints: np.ndarray, times: np.ndarray) -> bool:
        """Start clear for 3 s, goal from 15 s on."""
        return not (self.touching("start", radius, waypoints, times, 0.0, START_CLEAR_UNTIL).any() or self.touching("goal", radius, waypoints, times, GOAL_CLEAR_FROM, DURATION).any())

    def through_base(self, body: mp.MovingBody) -> bool:
        """Does the sphere touch the arm's base (the links that never move) at some time? (It
        holds still after 20 s.) Then no configuration is safe at that time: no plan exists."""
        return bool(self.touching("base", ball_radius(body), np.asarray(body.waypoints), np.asarray(body.times), 0.0, DURATION).any())


def fixed_links(arm: Arm, n: int = 20) -> List[int]:
    """Links whose pose is the same at the start, the goal and `n` roadmap vertices (by the
    independent kinematics): the base, which every configuration occupies."""
    qs = [arm.start, arm.goal] + list(arm.roadmap.vertices()[:n])
    poses = [forward_kinematics(arm.robot, q) for q in qs]
    return [k for k in range(len(arm.robot.links)) if all(np.allclose(p[k], poses[0][k]) for p in poses)]


def ball_radius(body: mp.MovingBody) -> float:
    return float(body.robot.links[0].geometry[0].shape.radius)


def draw_crowd(arm: Arm, clearance: ArmClearance, count: int, seed: int, spare_base: bool = False) -> Tuple[List[mp.MovingBody], List[int]]:
    """(bodies, redraws): `count` bouncing spheres, each drawn again until it is clear (the
    module docstring's rules; with `spare_base`, also until it keeps off the arm's base);
    redraws[i]: spheres refused before body i was accepted, in all. Deterministic in the seed,
    and a crowd is a prefix of any larger crowd of its seed."""
    rng = np.random.default_rng(seed)
    robots = {r: sphere_robot(r) for r in RADII}
    bodies: List[mp.MovingBody] = []
    redraws: List[int] = []
    refused = 0
    while len(bodies) < count:
        r = float(rng.choice(RADII))
        lo, hi = arm.box[0] + r, arm.box[1] - r
        x0 = lo + rng.random(3) * (hi - lo)
        v = rng.uniform(-MAX_AXIS_SPEED, MAX_AXIS_SPEED, 3)
        w, ts = bouncing_waypoints(x0, v, lo, hi)
        if not (clearance.free_at_start(r, x0) and clearance.clear_of_arm(r, w, ts)):
            refused += 1
            continue
        body = mp.MovingBody(f"sphere{len(bodies)}", robots[r], w, ts, "hold")
        if spare_base and clearance.through_base(body):
            refused += 1
            continue
        bodies.append(body)
        redraws.append(refused)
    return bodies, redraws


def crowding(clearance: ArmClearance, crowd: Sequence[mp.MovingBody], counts: Sequence[int]) -> Dict[int, Tuple[float, bool]]:
    """Per count, of the crowd's first `count` spheres, whatever the planner: the fraction of
    0..20 s during which one touches the arm standing at its start (sampled, spheres grown by
    the margin), and whether one touches the arm's base at a sample (then no plan exists)."""
    touched = np.zeros(int(round(DURATION / CLEARANCE_DT)) + 1, dtype=bool)
    base = False
    out, done = {}, 0
    for count in sorted(counts):
        for b in crowd[done:count]:
            touched |= clearance.touching("start", ball_radius(b), np.asarray(b.waypoints), np.asarray(b.times), 0.0, DURATION)
            base = base or clearance.through_base(b)
        done = count
        out[count] = (float(touched.mean()), base)
    return out


# ----------------------------------------------------------------------------- plans


def plan_once(planner: mp.RecoveryPlanner, obstacles: mp.MovingObstacles, core: str, wait: bool, max_expansions: int, cap_s: float) -> Tuple[Optional[mp.Result], float]:
    """(result or None when the wall-time cap stopped it, seconds of the plan() call)."""
    t = time.perf_counter()
    try:
        with Deadline(cap_s).guard():
            r = planner.plan(obstacles, core, wait=wait, max_expansions=max_expansions)
    except Budget:
        r = None
    return r, time.perf_counter() - t


def recheck(checker: SpaceTimeChecker, arm: Arm, result: mp.Result, bodies: Sequence[mp.MovingBody]) -> Tuple[int, int, bool]:
    """(configurations re-checked, colliding ones, endpoints right) of a returned path."""
    p = result.path
    spec = [(b.robot, b.waypoints, b.times, b.repeat) for b in bodies]
    hits = checker.moving_collisions(p.configs, p.times, p.departures, spec)
    # The checker does not say how many configurations it tested: its own sampling, again.
    dense, _ = timed_motion(p.configs, p.times, p.departures, wrapping_dofs(arm.robot), checker.resolution, checker.factor)
    ends = bool(np.allclose(p.configs[0], arm.start, atol=1e-9) and np.allclose(p.configs[-1], arm.goal, atol=1e-9))
    return len(dense), hits, ends


def measure(planner: mp.RecoveryPlanner, checker: SpaceTimeChecker, arm: Arm, bodies: Sequence[mp.MovingBody], core: str, wait: bool, args) -> dict:
    """One plan from scratch and the re-check of its path: a row's measured fields."""
    r, wall = plan_once(planner, mp.MovingObstacles(arm.scene, bodies), core, wait, args.max_expansions, args.plan_cap_s)
    row = {"plan_s": wall, **result_fields(r)}
    if r is not None and r.success:
        n, hits, ends = recheck(checker, arm, r, bodies)
        row.update(recheck_configs=n, recheck_collisions=hits, invalid=int(hits > 0 or not ends))
    return row


def run_arm(arm: Arm, samples: int, counts: Sequence[int], seeds: int, args) -> List[dict]:
    clearance = ArmClearance(arm)
    space = arm.roadmap.space
    checker = SpaceTimeChecker(arm.scene, arm.robot, space["weights"], space["resolution"], factor=args.factor)
    planner = mp.RecoveryPlanner(arm.roadmap, arm.start, arm.goal)
    rows = []
    for seed in range(1, seeds + 1):
        t = time.perf_counter()
        crowd, redraws = draw_crowd(arm, clearance, max(counts), seed, args.spare_base)
        crowded = crowding(clearance, crowd, counts)
        print(
            f"  seed {seed}: {max(counts)} spheres drawn in {time.perf_counter() - t:.1f} s ({redraws[-1]} redrawn); start pose touched "
            + ", ".join(f"{100 * f:.0f}%{' (base hit)' if hit else ''} ({c})" for c, (f, hit) in crowded.items())
            + " of 0-20 s",
            flush=True,
        )
        for count in counts:
            for label, core, wait in PLANNERS:
                row = {
                    "arm": arm.name,
                    "samples": samples,
                    "bodies": count,
                    "seed": seed,
                    "planner": label,
                    "redraws": redraws[count - 1],
                    "start_touched": crowded[count][0],
                    "base_hit": int(crowded[count][1]),
                }
                row.update(measure(planner, checker, arm, crowd[:count], core, wait, args))
                rows.append(row)
                print(
                    f"    {count:4d} bodies {label:8s} {'solved' if row['success'] else 'no plan':8s} {row['plan_s']:7.2f} s  arrival {row['arrival_s']:6.2f} s  checks {row['collision_checks']:>10}  re-check {row['recheck_collisions']}/{row['recheck_configs']}",
                    flush=True,
                )
    return rows


def plan_speed(arm: Arm) -> float:
    """The speed plan() moves the arm at by default (its velocity limits bind)."""
    robot = arm.robot
    return choose_speed(robot, arm.roadmap.space["weights"], None, 1.0, as_timing(None, robot))["speed"]


def result_fields(r: Optional[mp.Result]) -> dict:
    """A plan's CSV fields (None: stopped by the wall-time cap; the re-check's are filled in later)."""
    if r is None:
        return {
            "success": 0,
            "capped": 1,
            "arrival_s": float("nan"),
            "collision_checks": "",
            "expansions": "",
            "strategy": "",
            "reason": "wall-time cap",
            "recheck_configs": "",
            "recheck_collisions": "",
            "invalid": "",
        }
    m = r.metrics
    return {
        "success": int(r.success),
        "capped": 0,
        "arrival_s": m["arrival_time_s"],
        "collision_checks": m["collision_checks"],
        "expansions": m["expansions"],
        "strategy": r.strategy,
        "reason": r.reason,
        "recheck_configs": "",
        "recheck_collisions": "",
        "invalid": "",
    }


# ----------------------------------------------------------------------------- report


def median(xs) -> float:
    xs = [x for x in xs if x == x]  # NaN: an arrival that did not happen
    return float(np.median(xs)) if xs else float("nan")


def summarise(rows: List[dict]) -> List[dict]:
    """One line per arm x bodies x planner: solved, medians over the seeds (time over every
    plan, failures at their time; arrival over the solved ones; checks over the plans that
    ended by themselves, a capped plan reports none) and the re-check's invalid paths."""
    out = []
    keys = dict.fromkeys((r["arm"], r["bodies"], r["planner"]) for r in rows)
    for arm, bodies, planner in keys:
        rs = [r for r in rows if (r["arm"], r["bodies"], r["planner"]) == (arm, bodies, planner)]
        solved = [r for r in rs if r["success"]]
        out.append(
            {
                "arm": arm,
                "bodies": bodies,
                "planner": planner,
                "runs": len(rs),
                "solved": len(solved),
                "capped": sum(r["capped"] for r in rs),
                "plan_s": median([r["plan_s"] for r in rs]),
                "arrival_s": median([r["arrival_s"] for r in solved]),
                "checks": median([r["collision_checks"] for r in rs if not r["capped"]]),
                "invalid": sum(r["invalid"] or 0 for r in solved),
                "rechecked": len(solved),
                "us_per_check": median([1e6 * r["plan_s"] / r["collision_checks"] for r in rs if not r["capped"] and r["collision_checks"]]),
                "start_touched": median([r["start_touched"] for r in rs]),
                "base_hit": sum(r["base_hit"] for r in rs),
            }
        )
    return out


def loglog_slope(summary: List[dict], arm: str, planner: str, field: str, lo: int = 30, hi: int = 300) -> float:
    """Least-squares slope of log(median `field`) against log(bodies) over lo..hi bodies."""
    pts = [(s["bodies"], s[field]) for s in summary if s["arm"] == arm and s["planner"] == planner and lo <= s["bodies"] <= hi and s[field] > 0]
    if len(pts) < 2:
        return float("nan")
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def slopes(summary: List[dict]) -> List[dict]:
    pairs = dict.fromkeys((s["arm"], s["planner"]) for s in summary)
    return [{"arm": a, "planner": p, "time": loglog_slope(summary, a, p, "plan_s"), "checks": loglog_slope(summary, a, p, "checks")} for a, p in pairs]


def table(summary: List[dict]) -> str:
    lines = [
        "| arm | bodies | start pose touched | crowds through the base | planner | solved | median plan (s) | median arrival (s) | median robot-body checks | us per check | re-checked paths: invalid |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        capped = f" ({s['capped']} capped)" if s["capped"] else ""
        arrival = "-" if s["arrival_s"] != s["arrival_s"] else f"{s['arrival_s']:.2f}"
        checks = "-" if s["checks"] != s["checks"] else f"{s['checks']:,.0f}"
        per_check = "-" if s["us_per_check"] != s["us_per_check"] else f"{s['us_per_check']:.2f}"
        lines.append(
            f"| {s['arm']} | {s['bodies']} | {100 * s['start_touched']:.0f}% | {s['base_hit']}/{s['runs']} | {s['planner']} | {s['solved']}/{s['runs']}{capped} | {s['plan_s']:.3f} | {arrival} | {checks} | {per_check} | {s['rechecked']}: {s['invalid']} |"
        )
    return "\n".join(lines)


def slope_table(rows: List[dict]) -> str:
    lines = ["| arm | planner | slope of median plan time | slope of median checks |", "|---|---|---|---|"]
    lines += [f"| {r['arm']} | {r['planner']} | {r['time']:.2f} | {r['checks']:.2f} |" for r in rows]
    return "\n".join(lines)


def plot(summary: List[dict], path: str) -> bool:
    """Median plan time and checks against bodies, log-log; a hollow marker: not every seed
    solved. False when matplotlib is not installed."""
    try:
        import matplotlib
    except ImportError:
        return False
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for (arm, planner), style in zip(dict.fromkeys((s["arm"], s["planner"]) for s in summary), ("o-", "s-", "^-", "o--", "s--", "^--")):
        ss = [s for s in summary if (s["arm"], s["planner"]) == (arm, planner)]
        for ax, field in zip(axes, ("plan_s", "checks")):
            (line,) = ax.plot([s["bodies"] for s in ss], [s[field] for s in ss], style, label=f"{arm} {planner}")
            hollow = [s for s in ss if s["solved"] < s["runs"]]
            ax.plot([s["bodies"] for s in hollow], [s[field] for s in hollow], style[0], color="white", markeredgecolor=line.get_color(), linestyle="none")
    counts = sorted({s["bodies"] for s in summary})
    for ax, label in zip(axes, ("median wall time of plan() (s)", "median robot-body checks")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(counts, [str(c) for c in counts])
        ax.set_xlabel("moving spheres")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Planning from scratch among bouncing spheres (hollow: not every seed solved)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_csv(rows: List[dict], path: str) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


# ----------------------------------------------------------------------------- main


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arms", default=",".join(ARMS), help=f"comma-separated, of {', '.join(ARMS)}")
    ap.add_argument("--counts", default="10,30,100,300", help="numbers of moving spheres")
    ap.add_argument("--seeds", type=int, default=3, help="crowds per count (seeds 1..N)")
    ap.add_argument("--samples", type=int, default=10_000, help="roadmap samples of the built-in arm")
    ap.add_argument("--mesh-samples", type=int, default=10_000, help="roadmap samples of the mesh arm")
    ap.add_argument("--roadmap-seed", type=int, default=1)
    ap.add_argument("--max-expansions", type=int, default=200_000, help="space-time search budget of a plan (plan()'s max_expansions)")
    ap.add_argument("--plan-cap-s", type=float, default=60.0, help="wall-time cap of one plan() call")
    ap.add_argument("--factor", type=float, default=4.0, help="re-check this many times finer than the roadmap's resolution")
    ap.add_argument("--spare-base", action="store_true", help="also redraw spheres that touch the arm's base (the links that never move) at some time: without, such a crowd has no plan")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "docs", "results"), help="folder for crowds.csv, crowds.md, crowds.png")
    args = ap.parse_args(argv)
    args.arms = [a.strip() for a in args.arms.split(",") if a.strip()]
    args.counts = sorted(int(c) for c in args.counts.split(","))
    if set(args.arms) - set(ARMS):
        ap.error(f"unknown arms {sorted(set(args.arms) - set(ARMS))} (valid: {', '.join(ARMS)})")
    return args


READING = """Columns: *start pose touched*: the fraction of 0-20 s during which some sphere of the crowd touches the arm standing at its start (every 50 ms, spheres grown by 1.5 cm), how crowded the arm's surroundings are whatever the planner; *crowds through the base*: seeds whose crowd has a sphere touching the arm's base (the links that never move) at some time, when no configuration is safe and no plan can exist; *median plan*: wall time of plan(), failed plans at their time (a capped plan at the cap); *median arrival*: over the solved seeds; *robot-body checks*: the result's `metrics["collision_checks"]` (robot-vs-moving-body tests), medians over the plans that were not capped; *us per check*: plan time / checks; *re-checked paths: invalid*: solved paths re-checked by the independent checker and those found colliding or not joining start and goal. A failed t2 (never waits) that says "no space-time path exists in the roadmap" searched everything it could reach; the waiting searches' reason does not say whether their validation budget ran out (a failed "replan" also reports 0 expansions)."""


def arm_note(arm: Arm, samples: int) -> str:
    rm = arm.roadmap
    return (
        f"{arm.name}: roadmap of {samples} samples built in {rm.build_time_s:.1f} s ({rm.num_vertices} vertices, {rm.num_edges} edges, {rm.validation}); "
        f"sphere box {np.round(arm.box[0], 2).tolist()} .. {np.round(arm.box[1], 2).tolist()} m; robot speed {plan_speed(arm):.3f} (its velocity limits, plan()'s default timing)"
    )


def report(args, notes: List[str], summary: List[dict], wall_s: float) -> str:
    rules = "spheres through the arm's base redrawn too (--spare-base)" if args.spare_base else "the issue's crowd rules (spheres through the arm's base kept)"
    return (
        "\n\n".join(
            [
                "# Crowds: planning from scratch among 10 to 300 bouncing spheres (issue #22, item 4)",
                f"machine: {machine()}. `{' '.join(['python benches/crowds.py'] + sys.argv[1:])}`; {rules}; seeds 1-{args.seeds}, figures are medians over the seeds; "
                f"per plan at most {args.max_expansions:,} expansions and {args.plan_cap_s:g} s; re-check by tests/independent.py at {args.factor:g}x the resolution; whole run {wall_s / 60:.1f} min.",
                "\n".join(f"- {n}" for n in notes),
                table(summary),
                f"Paths re-checked: {sum(s['rechecked'] for s in summary)}, invalid: {sum(s['invalid'] for s in summary)}.",
                READING,
                "Log-log slopes between 30 and 300 bodies (least squares over the medians above, failed plans included):",
                slope_table(slopes(summary)),
            ]
        )
        + "\n"
    )


def main(argv=None) -> None:
    args = parse_args(argv)
    print(f"machine: {machine()}", flush=True)
    rows: List[dict] = []
    notes = []
    t_all = time.perf_counter()
    for name in args.arms:
        samples = args.samples if name == "arm" else args.mesh_samples
        arm = (builtin_arm if name == "arm" else mesh_arm)(samples, args.roadmap_seed)
        notes.append(arm_note(arm, samples))
        print(f"\n== {notes[-1]}", flush=True)
        rows += run_arm(arm, samples, args.counts, args.seeds, args)
    summary = summarise(rows)
    md = report(args, notes, summary, time.perf_counter() - t_all)
    os.makedirs(args.out, exist_ok=True)
    write_csv(rows, os.path.join(args.out, "crowds.csv"))
    with open(os.path.join(args.out, "crowds.md"), "w", encoding="utf-8") as fh:
        fh.write(md)
    drawn = plot(summary, os.path.join(args.out, "crowds.png"))
    print("\n" + md)
    print(f"wrote crowds.csv, crowds.md{', crowds.png' if drawn else ' (matplotlib not installed: no plot)'} in {os.path.abspath(args.out)}")


if __name__ == "__main__":
    main()
