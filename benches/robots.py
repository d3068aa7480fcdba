"""Public mesh arms as shipped (the PyPI package example-robot-data: UR5, UR3 with gripper,
Panda, xArm7, Unitree Z1, Kinova Jaco), each with its SRDF, standing in a cell of primitives
scaled to its reach (a table in front, a shelf of two boards, two posts), among moving 8 cm
cubes. Per arm:

  (a) load (``Robot.from_urdf``) and model build (``robot.core()``) in a fresh process, then in
      a second fresh process if the first left a disk cache (else "no cache"): the children run
      with MORSEPLAN_CACHE_DIR set to a new empty folder, so a core that caches models on disk
      there is measured cold, then warm;
  (b) configuration checks: per configuration in one batch call (``rm.valid``) on uniform
      random configurations, and per configuration when checking random short edges
      (``rm.motion_valid``). No API reports how many configurations a ``motion_valid`` call
      checks, so that count is estimated from ``rm.space``'s resolution: steps = max_i
      |dq_i| / res_i (a certified check does not step at the resolution: the figure is per
      resolution step);
  (c) roadmap with topology at ``--samples`` (median build time over the seeds);
  (d) static queries between random roadmap vertices of one component;
  (e) T2 among ``--cubes`` moving 8 cm cubes, every returned path re-checked by the exact
      mesh checker (benches/exact_mesh.py) at 1/4 of the resolution with the cubes at the
      same times;
  (f) agreement with the exact mesh checker on ``--agree`` uniform configurations: false-free
      (morseplan free, exact colliding: must be 0) and false-collision counts, and the time
      per configuration of both.

    python benches/robots.py --quick --budget-s 120          # smoke run on every arm
    python benches/robots.py --arms ur5,panda --out DIR      # CSV + markdown table in DIR

An arm's remaining measurements are skipped, with a note, once its ``--budget-s`` is spent (a
long core call is interrupted; the budget starts after (a) and the cell are done). Medians over ``--seeds`` runs.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from typing import Dict, List, Optional, Tuple

import numpy as np

import morseplan as mp

HERE = os.path.dirname(os.path.abspath(__file__))

#: name -> (URDF, SRDF) under example-robot-data's robots/ folder: the package's own table, arms only.
ARMS: Dict[str, Tuple[str, str]] = {k: v for k, v in mp.robots.EXAMPLE_ROBOTS.items() if k not in ("pr2", "baxter")}

CUBE = 0.08
SPEED = 0.3


def robots_dir() -> str:
    """example-robot-data's robots/ folder (SystemExit with the install hint when absent)."""
    try:
        return mp.robots.example_robot_data_dir()
    except mp.RobotError:
        raise SystemExit("robots.py: the arms come from example-robot-data: pip install example-robot-data") from None


def arm_files(name: str) -> Tuple[str, str]:
    root = robots_dir()
    u, s = ARMS[name]
    return os.path.join(root, u), os.path.join(root, s)


def dof_limits(robot) -> Tuple[np.ndarray, np.ndarray]:
    lo = np.array([j.lower for j in robot.joints if j.is_dof], dtype=float)
    hi = np.array([j.upper for j in robot.joints if j.is_dof], dtype=float)
    return lo, hi


def reach(robot, n: int = 200, seed: int = 0) -> float:
    """Largest distance of the arm's geometry from its root link's origin over n random
    configurations (morseplan's link poses; the cell's scale only)."""
    rng = np.random.default_rng(seed)
    lo, hi = dof_limits(robot)
    pts = []
    for ms in robot.link_meshes():
        v = np.concatenate([m.vertices for m in ms]) if ms else np.zeros((0, 3))
        if len(v) > 300:
            v = v[rng.choice(len(v), 300, replace=False)]
        pts.append(v)
    best = 0.0
    for _ in range(n):
        poses = robot.link_poses(lo + rng.random(len(lo)) * (hi - lo))
        root = poses[0][:3, 3]
        for p, v in zip(poses, pts):
            if len(v):
                w = v @ p[:3, :3].T + p[:3, 3]
                best = max(best, float(np.max(np.linalg.norm(w - root, axis=1))))
    return best


def _at(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def cell_for(robot, r: Optional[float] = None):
    """(scene, info) for an arm whose base sits at the origin: a table in front and under its
    reach (top just below the base, starting 0.3 R in front of it), a shelf of two boards at
    the far right, two posts on the left; the base stays clear (no obstacle within 0.3 R of it
    horizontally). R = reach. info: reach, cube bounds."""
    import morseplan as mp

    r = reach(robot) if r is None else r
    s = mp.Scene([-1.3 * r, -1.3 * r, -0.3 * r], [1.3 * r, 1.3 * r, 1.3 * r], name="cell")
    s.add_box("table", (0.7 * r, 1.4 * r, 0.04 * r), _at(0.65 * r, 0.0, -0.05 * r))
    for k, z in enumerate((0.3 * r, 0.65 * r)):
        s.add_box(f"shelf{k}", (0.3 * r, 0.5 * r, 0.02 * r), _at(0.75 * r, -0.45 * r, z))
    for k, y in enumerate((0.55 * r, -0.55 * r)):
        s.add_cylinder(f"post{k}", 0.03 * r, 1.1 * r, _at(-0.5 * r, y, 0.5 * r))
    cubes = (np.array([0.3 * r, -0.6 * r, 0.05 * r]), np.array([0.95 * r, 0.6 * r, 0.9 * r]))
    return s, {"reach": r, "cube_bounds": cubes}


# ----------------------------------------------------------------------------- budget


class Budget(Exception):
    pass


class Deadline:
    """The per-arm time budget: ``guard(step)`` runs a step and raises Budget (a SIGALRM, which
    also interrupts long core calls) when the arm's time is spent."""

    def __init__(self, seconds: Optional[float]):
        self.end = None if not seconds else time.perf_counter() + seconds
        self.seconds = seconds

    def left(self) -> float:
        return float("inf") if self.end is None else self.end - time.perf_counter()

    @contextmanager
    def guard(self):
        if self.end is None:
            yield
            return
        left = self.left()
        if left <= 0:
            raise Budget()

        def fire(*_):
            raise Budget()

        old = signal.signal(signal.SIGALRM, fire)
        signal.setitimer(signal.ITIMER_REAL, left)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)


# ----------------------------------------------------------------------------- measurements


def load_child(name: str) -> None:
    """In a fresh process: time Robot.from_urdf and robot.core() once, print JSON."""
    t0 = time.perf_counter()
    import morseplan as mp

    t1 = time.perf_counter()
    urdf, srdf = arm_files(name)
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    t2 = time.perf_counter()
    core = robot.core()
    t3 = time.perf_counter()
    print(json.dumps({"import_s": t1 - t0, "load_s": t2 - t1, "core_s": t3 - t2, "dof": robot.dof, "spheres": core.num_spheres, "pairs": len(core.self_collision_pairs)}))


def fresh_loads(name: str) -> Tuple[dict, Optional[dict]]:
    """(first, cached or None): the load in two fresh processes sharing an empty cache folder;
    the second only when the first left something in it."""
    with tempfile.TemporaryDirectory(prefix="morseplan-cache-") as cache:
        env = dict(os.environ, MORSEPLAN_CACHE_DIR=cache)

        def run() -> dict:
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "--load-child", name], env=env, capture_output=True, text=True, check=True)
            return json.loads(out.stdout.strip().splitlines()[-1])

        first = run()
        cached = run() if any(os.scandir(cache)) else None
    return first, cached


def uniform(rm, n: int, seed: int) -> np.ndarray:
    lo, hi = np.array(rm.space["lower"]), np.array(rm.space["upper"])
    return lo + np.random.default_rng(seed).random((n, rm.dof)) * (hi - lo)


def batch_check(rm, n: int, repeats: int = 3) -> Tuple[float, float]:
    """(seconds per configuration, median of `repeats` batch calls; free fraction)."""
    qs = uniform(rm, n, 10)
    ts, free = [], 0.0
    for _ in range(repeats):
        t = time.perf_counter()
        free = float(rm.valid(qs).mean())
        ts.append((time.perf_counter() - t) / n)
    return float(np.median(ts)), free


def edge_check(rm, n_edges: int, steps: int, time_cap: float) -> dict:
    """Random short edges (each `steps` resolution steps long in its largest DOF, from a free
    configuration): time per edge and per (estimated) configuration checked."""
    res = np.array(rm.space["resolution"])
    lo, hi = np.array(rm.space["lower"]), np.array(rm.space["upper"])
    rng = np.random.default_rng(11)
    qs = uniform(rm, max(64, 4 * n_edges), 12)
    starts = qs[rm.valid(qs)]
    total_t, total_cfg, done, ok = 0.0, 0, 0, 0
    for a in starts[:n_edges]:
        d = rng.normal(size=rm.dof) * res
        d *= steps / np.max(np.abs(d) / res)
        b = np.clip(a + d, lo, hi)
        cfgs = int(np.ceil(np.max(np.abs(b - a) / res))) + 1
        t = time.perf_counter()
        ok += bool(rm.motion_valid(a, b))
        total_t += time.perf_counter() - t
        total_cfg += cfgs
        done += 1
        if total_t > time_cap:
            break
    return {"edges": done, "edge_s": total_t / max(done, 1), "edge_config_s": total_t / max(total_cfg, 1), "edge_valid": ok / max(done, 1), "configs_per_edge": total_cfg / max(done, 1)}


def problems(rm, count: int, seed: int = 1) -> List[Tuple[np.ndarray, np.ndarray]]:
    """Random pairs of roadmap vertices in one component, farther apart than 2 radii when the
    roadmap allows (benches/arm.py's rule), else any distinct pair of one component."""
    verts = rm.vertices()
    comp = rm.components()
    rng = np.random.default_rng(seed)
    out: List[Tuple[np.ndarray, np.ndarray]] = []
    for tries in range(20_000):
        if len(out) >= count:
            break
        i, j = rng.integers(len(verts), size=2)
        if i != j and comp[i] == comp[j] and (tries > 10_000 or rm.distance(verts[i], verts[j]) > 2 * rm.radius):
            out.append((verts[i], verts[j]))
    return out


def agreement(rm, chk, n: int) -> dict:
    qs = uniform(rm, n, 20)
    t = time.perf_counter()
    free = rm.valid(qs)
    mp_s = (time.perf_counter() - t) / n
    t = time.perf_counter()
    hit = np.array([chk.collides(q) for q in qs], dtype=bool)
    ex_s = (time.perf_counter() - t) / n
    return {
        "agree_n": n,
        "false_free": int(np.sum(free & hit)),
        "false_collision": int(np.sum(~free & ~hit)),
        "agree_free_mp": int(free.sum()),
        "agree_free_exact": int((~hit).sum()),
        "mp_config_s": mp_s,
        "exact_config_s": ex_s,
    }


def t2_runs(rm, robot, chk, seeds: int, cubes: int, cube_bounds, dl: Deadline, note) -> dict:
    import morseplan as mp
    from exact_mesh import recheck_path

    pair = problems(rm, 1, seed=7)
    if not pair:
        note("T2: no pair of vertices in one component")
        return {}
    start, goal = pair[0]
    body = mp.Robot.free_box((CUBE, CUBE, CUBE), name="cube")
    wrapping = [k == "angle-wrap" for k in rm.space["kinds"]]
    step = np.array(rm.space["resolution"]) / 4
    planner = mp.RecoveryPlanner(rm, start, goal)
    rows = []
    for seed in range(1, seeds + 1):
        obstacles = mp.MovingObstacles.random(rm, cubes, seed=seed, speed=SPEED, body=body, avoid=start, bounds=cube_bounds)
        r = planner.plan(obstacles, "t2", speed=SPEED)
        row = {"solved": bool(r.success), "query_s": r.metrics["query_time_s"], "strategy": r.strategy, "recheck": "-"}
        if r.success:
            p = r.path
            deps = p.times if p.departures is None else p.departures
            cs = [(np.asarray(b.robot.links[0].geometry[0].shape.size, dtype=float), np.asarray(b.waypoints), np.asarray(b.times), b.repeat) for b in r.obstacles.bodies]
            t = time.perf_counter()
            bad, n = recheck_path(chk, p.configs, p.times, deps, wrapping, step, cs)
            row["recheck"] = f"{bad}/{n}"
            row["recheck_s"] = time.perf_counter() - t
            if bad:
                note(f"T2 seed {seed}: {bad} of {n} re-checked configurations collide (exact mesh checker)")
        rows.append(row)
        print(
            f"    T2 seed {seed}: {'solved' if row['solved'] else 'not solved'} ({row['strategy']}), query {1e3 * row['query_s']:.1f} ms, exact re-check colliding/checked {row['recheck']}", flush=True
        )
    return {"t2_solved": f"{sum(x['solved'] for x in rows)}/{len(rows)}", "t2_query_s": float(np.median([x["query_s"] for x in rows])), "t2_recheck": ";".join(x["recheck"] for x in rows)}


def bench_arm(name: str, args, out_row: dict) -> None:
    import morseplan as mp
    from exact_mesh import ExactMeshChecker

    urdf, srdf = arm_files(name)
    row = out_row
    notes: List[str] = []
    row["notes"] = notes

    def note(s: str) -> None:
        notes.append(s)
        print(f"  note: {s}", flush=True)

    print(f"\n== {name}: {os.path.relpath(urdf, robots_dir())} + {os.path.basename(srdf)}", flush=True)
    # (a) load, fresh processes first (before this process has read the files).
    try:
        first, cached = fresh_loads(name)
    except subprocess.CalledProcessError as e:
        row["status"] = "load failed"
        note(f"load failed: {(e.stderr or '').strip().splitlines()[-1:]}")
        return
    row.update(load_s=first["load_s"], core_s=first["core_s"], load_cached_s=None if cached is None else cached["load_s"] + cached["core_s"])
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    core = robot.core()
    lo, hi = dof_limits(robot)
    row.update(dof=robot.dof, links=len(robot.links), spheres=core.num_spheres, self_pairs=len(core.self_collision_pairs))
    print(f"  {robot.dof} DOF {robot.dof_names}, {len(robot.links)} links, {len(core.self_collision_pairs)} self-collision pairs, {core.num_spheres} spheres in the core's model", flush=True)
    cache = "no cache" if cached is None else f"cached (second fresh process) {cached['load_s']:.3f} s + {cached['core_s']:.3f} s"
    print(f"  (a) fresh process: Robot.from_urdf {first['load_s']:.3f} s, robot.core() {first['core_s']:.3f} s (import morseplan {first['import_s']:.2f} s); {cache}", flush=True)
    scene, info = cell_for(robot)
    row["reach_m"] = info["reach"]
    print(f"  cell: reach {info['reach']:.3f} m, {scene.num_obstacles} primitives (table, 2 shelf boards, 2 posts)", flush=True)
    dl = Deadline(args.budget_s)
    step = "probe"
    try:
        with dl.guard():
            # A one-sample roadmap without topology: the space and the check APIs.
            probe = mp.Roadmap.build(scene, robot, samples=1, seed=0, topology=False, validation=args.validation)
            step = "(b) config check"
            per, free = batch_check(probe, args.checks)
            row.update(config_s=per, free_fraction=free)
            print(f"  (b) config check: {1e6 * per:.2f} us per configuration in one batch of {args.checks} ({100 * free:.0f}% free)", flush=True)
            step = "(f) agreement"
            chk = ExactMeshChecker(urdf, srdf, scene, robot.dof_names)
            if chk.visual_fallback:
                note(f"links checked with their visual geometry (no collision element): {chk.visual_fallback}")
            ag = agreement(probe, chk, args.agree)
            row.update(ag)
            print(
                f"  (f) agreement on {args.agree} uniform configurations: false-free {ag['false_free']} (must be 0), false-collision {ag['false_collision']}; free: morseplan {ag['agree_free_mp']}, exact {ag['agree_free_exact']}; per configuration morseplan {1e6 * ag['mp_config_s']:.2f} us, python-fcl {1e6 * ag['exact_config_s']:.0f} us ({chk.num_triangles} triangles, {len(chk.pairs)} self pairs)",
                flush=True,
            )
            if ag["false_free"]:
                note(f"{ag['false_free']} false-free configurations (morseplan free, exact mesh checker colliding)")
            step = "(b) edge check"
            ed = edge_check(probe, args.edges, args.edge_steps, time_cap=max(1.0, min(60.0, dl.left() / 4)))
            row.update(ed)
            print(
                f"  (b) edge check ({args.validation}): {ed['edges']} edges of {args.edge_steps} resolution steps ({100 * ed['edge_valid']:.0f}% valid): {1e3 * ed['edge_s']:.2f} ms per edge, {1e6 * ed['edge_config_s']:.1f} us per configuration (estimated: max_i |dq_i|/res_i + 1 per edge; no API counts them)",
                flush=True,
            )
            step = "(c) roadmap"
            builds, rm = [], None
            for seed in range(1, args.seeds + 1):
                rm = mp.Roadmap.build(scene, robot, samples=args.samples, seed=seed, validation=args.validation)
                builds.append(rm.build_time_s)
            st = rm.build_stats
            row.update(
                build_s=float(np.median(builds)), vertices=rm.num_vertices, edges_rm=rm.num_edges, components=rm.num_components, critical=rm.topology.num_critical, build_checks=st["collision_checks"]
            )
            print(
                f"  (c) roadmap {args.samples} samples: build with topology {np.median(builds):.2f} s (median of {len(builds)}; complex {st['complex_s']:.2f} s, UOBPRM {st['obstacle_points_s']:.2f} s), {rm.num_vertices} vertices, {rm.num_edges} edges, {rm.num_components} components, {rm.topology.num_critical} critical points, {st['collision_checks']} collision checks (build_stats; {1e3 * st['complex_s'] / max(st['collision_checks'], 1):.2f} ms of the complex's time each)",
                flush=True,
            )
            step = "(d) static query"
            qs = []
            for s, g in problems(rm, args.queries):
                t = time.perf_counter()
                rm.query(s, g)
                qs.append(time.perf_counter() - t)
            row["query_s"] = float(np.median(qs)) if qs else float("nan")
            print(f"  (d) static query, median of {len(qs)}: {1e3 * row['query_s']:.2f} ms", flush=True)
            step = "(e) T2"
            print(f"  (e) T2 among {args.cubes} cubes:", flush=True)
            row.update(t2_runs(rm, robot, chk, args.seeds, args.cubes, info["cube_bounds"], dl, note))
            if "t2_solved" in row:
                print(f"  (e) T2: solved {row['t2_solved']}, query median {1e3 * row['t2_query_s']:.1f} ms", flush=True)
        row["status"] = "ok"
    except Budget:
        row["status"] = f"budget at {step}"
        note(f"budget of {args.budget_s:g} s spent during {step}: remaining measurements of {name} skipped")
    except mp.MorseplanError as e:
        row["status"] = f"error at {step}"
        note(f"{step}: {type(e).__name__}: {e}")


COLUMNS = [
    "arm",
    "status",
    "dof",
    "links",
    "self_pairs",
    "spheres",
    "reach_m",
    "load_s",
    "core_s",
    "load_cached_s",
    "config_s",
    "free_fraction",
    "edges",
    "edge_s",
    "edge_config_s",
    "configs_per_edge",
    "edge_valid",
    "build_s",
    "vertices",
    "edges_rm",
    "components",
    "critical",
    "build_checks",
    "query_s",
    "t2_solved",
    "t2_query_s",
    "t2_recheck",
    "agree_n",
    "false_free",
    "false_collision",
    "agree_free_mp",
    "agree_free_exact",
    "mp_config_s",
    "exact_config_s",
    "notes",
]


def fmt(x, scale: float = 1.0, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-"
    return f"{x * scale:.{digits}f}"


def markdown(rows: List[dict], header: str) -> str:
    lines = [
        header,
        "",
        "| arm | DOF | load + core (s) | cached | config (us) | edge config (us) | build (s) | V / E / comp / crit | query (ms) | T2 solved, query (ms), re-check | false-free / false-coll / n | fcl (us) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        g = r.get
        lines.append(
            f"| {r['arm']} | {g('dof', '-')} | {fmt(g('load_s'))} + {fmt(g('core_s'))} | {fmt(g('load_cached_s')) if g('load_cached_s') is not None else 'no cache'} | {fmt(g('config_s'), 1e6)} | {fmt(g('edge_config_s'), 1e6, 1)} | {fmt(g('build_s'))} | {g('vertices', '-')} / {g('edges_rm', '-')} / {g('components', '-')} / {g('critical', '-')} | {fmt(g('query_s'), 1e3)} | {g('t2_solved', '-')}, {fmt(g('t2_query_s'), 1e3, 1)}, {g('t2_recheck', '-')} | {g('false_free', '-')} / {g('false_collision', '-')} / {g('agree_n', '-')} | {fmt(g('exact_config_s'), 1e6, 0)} | {g('status', '-')} |"
        )
    notes = [f"- {r['arm']}: {n}" for r in rows for n in r.get("notes", [])]
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arms", default=",".join(ARMS), help=f"comma-separated, of {', '.join(ARMS)}")
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--cubes", type=int, default=6)
    ap.add_argument("--agree", type=int, default=10_000)
    ap.add_argument("--seeds", type=int, default=3, help="roadmap seeds (median build) and T2 obstacle seeds")
    ap.add_argument("--checks", type=int, default=20_000, help="configurations in the batch check")
    ap.add_argument("--edges", type=int, default=200, help="random short edges for the edge check")
    ap.add_argument("--edge-steps", type=int, default=20, help="length of an edge in resolution steps")
    ap.add_argument("--queries", type=int, default=7)
    ap.add_argument("--validation", default="certified", choices=["certified", "resolution"])
    ap.add_argument("--budget-s", type=float, default=None, help="per-arm time budget; the rest of an arm's measurements are skipped when spent")
    ap.add_argument("--out", default=None, help="folder for robots.csv and robots.md")
    ap.add_argument("--quick", action="store_true", help="samples 300, agree 500, 1 seed, fewer checks: a smoke run")
    ap.add_argument("--load-child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.load_child:
        load_child(args.load_child)
        return
    if args.quick:
        args.samples, args.agree, args.seeds, args.checks, args.edges, args.queries = 300, 500, 1, 2000, 20, 3
    names = [a.strip() for a in args.arms.split(",") if a.strip()]
    unknown = [a for a in names if a not in ARMS]
    if unknown:
        ap.error(f"unknown arms {unknown} (valid: {', '.join(ARMS)})")
    robots_dir()
    from common import machine

    print(f"machine: {machine()}")
    print(f"example-robot-data: {robots_dir()}")
    print(f"samples {args.samples}, cubes {args.cubes}, agree {args.agree}, seeds {args.seeds}, validation {args.validation}, budget {args.budget_s or 'none'} s per arm")
    rows = []
    for name in names:
        row: dict = {"arm": name}
        t = time.perf_counter()
        bench_arm(name, args, row)
        print(f"  [{name}: {row.get('status')}, {time.perf_counter() - t:.0f} s]", flush=True)
        rows.append(row)
    header = f"# Mesh arms (example-robot-data)\n\nmachine: {machine()}; samples {args.samples}, cubes {args.cubes}, agree {args.agree}, seeds {args.seeds}, validation {args.validation}, budget {args.budget_s or 'none'} s per arm. `python benches/robots.py {' '.join(sys.argv[1:])}`"
    md = markdown(rows, header)
    print("\n" + md)
    if args.out:
        from common import write_text

        os.makedirs(args.out, exist_ok=True)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({**r, "notes": " | ".join(r.get("notes", []))})

        write_text(os.path.join(args.out, "robots.csv"), buf.getvalue())
        write_text(os.path.join(args.out, "robots.md"), md)
        print(f"wrote {os.path.join(args.out, 'robots.csv')} and robots.md")


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    main()
