"""The ``morseplan`` command line: list scenes, build and plan (the main job), draw pictures.

Exit codes (README, "Command line"): 0 planned (or done), 1 no path found, 2 usage or input
error, 3 output error (a file could not be written), 130 interrupted (Ctrl-C). User errors
print one line, never a traceback."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import List, Optional, Sequence

from . import scenes
from ._output import check_distinct, check_writable
from .errors import ConfigError, MorseplanError, OutputError, field_error
from .planner import PLANNERS

EXIT_PLANNED, EXIT_NO_PATH, EXIT_INPUT, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def _scene_arg(args: argparse.Namespace):
    """(name, scene, robot, start, goal, samples) for a built-in name or a PMPL .env path."""
    from . import pmpl
    from .robot import Robot
    from .scene import Scene

    if args.scene.endswith(".env"):
        if not args.robot or not args.query:
            raise field_error(ConfigError, "--robot/--query", args.scene, "a PMPL scene needs --robot FILE.robot and --query FILE (.query or PMPL .xml)")
        scene = Scene.from_pmpl(args.scene)
        robot = Robot.from_pmpl(args.robot)
        if getattr(args, "hulls", False):
            robot = robot.simplified()
        if args.query.endswith(".xml"):
            s, g = pmpl.read_xml_query(args.query, robot.dof)
        else:
            q = pmpl.read_query(args.query, robot.dof)
            s, g = q[0], q[1]
        return scene.name, scene, robot, pmpl.denormalise(s, robot.angular_dofs), pmpl.denormalise(g, robot.angular_dofs), 10_000
    b = scenes.load(args.scene)
    return b.name, b.scene, b.robot, b.start, b.goal, b.samples


def _table(rows: Sequence[Sequence[object]]) -> str:
    width = max(len(str(r[0])) for r in rows)
    return "\n".join(f"  {str(k).ljust(width)}  {v}" for k, v in rows)


def cmd_scenes(args: argparse.Namespace) -> int:
    rows = []
    for name in scenes.names():
        b = scenes.load(name)
        lo, hi = b.obstacle_range
        rows.append((name, f"{b.robot.dof:>2} DOF   {lo}-{hi} moving obstacles   {b.description.split(':')[0]}"))
    print(_table(rows))
    return 0


def build_roadmap(args: argparse.Namespace, scene, robot, samples: int, progress: bool = False):
    from .roadmap import Roadmap

    # --samples 0 is an error (from the build), not "the scene's default".
    n = samples if args.samples is None else args.samples
    return Roadmap.build(scene, robot, samples=n, seed=args.seed, progress=progress, validation=args.validation)


def _builtin_obstacles(args: argparse.Namespace):
    """(body, bounds, capacity) of a built-in scene's moving obstacles (Nones for files)."""
    if args.scene.endswith(".env"):
        return None, None, None
    b = scenes.load(args.scene)
    return b.obstacle_robot, b.obstacle_bounds, b.max_obstacles


def cmd_run(args: argparse.Namespace) -> int:
    from .errors import ObstacleError, field_error
    from .obstacles import MovingObstacles
    from .planner import RecoveryPlanner

    # Outputs are checked before the build: a run never ends by losing its result.
    outputs = {"--json": args.json, "--trace": args.trace, "--plot": args.plot}
    check_distinct(outputs, [args.scene if os.path.exists(args.scene) else None, args.robot, args.query])
    for flag, path in outputs.items():
        if path:
            check_writable(flag, path)
    name, scene, robot, start, goal, samples = _scene_arg(args)
    if args.obstacles < 0:
        raise field_error(ObstacleError, "--obstacles", args.obstacles, "the number of moving obstacles must be >= 0")
    body, bounds, capacity = _builtin_obstacles(args)
    if capacity is not None and args.obstacles > capacity:
        raise field_error(ObstacleError, "--obstacles", args.obstacles, f"the '{name}' scene holds at most {capacity} moving obstacles")
    t0 = time.perf_counter()
    rm = build_roadmap(args, scene, robot, samples, progress=sys.stderr.isatty())
    st = rm.build_stats
    topo = rm.topology
    planner = RecoveryPlanner(rm, start, goal, k=args.k)
    obstacles = MovingObstacles.random(rm, args.obstacles, seed=args.seed, speed=args.obstacle_speed or args.speed, body=body, avoid=start, bounds=bounds)
    result = planner.plan(obstacles, args.planner, speed=args.speed)
    m = result.metrics
    print(f"morseplan {name}: {robot.dof}-DOF {robot.name}, {scene.num_obstacles} static and {len(obstacles)} moving obstacles, planner {args.planner}")
    rows = [
        ("roadmap", f"{rm.num_vertices} vertices, {rm.num_edges} edges, radius {rm.radius:.3f} ({'auto' if st['radius_auto'] else 'given'}), {rm.num_components} components"),
        ("topology", f"{len(topo.obstacle_points)} obstacle points, {topo.num_critical} critical points, {topo.num_regions} regions"),
        ("build (DMT) time", f"{st['build_time_s']:.3f} s"),
        ("diverse paths", f"{len(planner.diverse)} (" + ", ".join(f"{p.length:.1f}" for p in planner.diverse) + ")"),
        ("result", f"{result.strategy}" + (f": {result.reason}" if result.reason else "")),
    ]
    if result.success:
        rows += [
            ("length", f"{m['length']:.3f} (original {m['original_length']:.3f})" if m["original_length"] == m["original_length"] else f"{m['length']:.3f}"),
            ("max deflection", f"{m['max_deflection']:.3f}"),
            ("arrival time", f"{result.path.times[-1] if result.path.times is not None else float('nan'):.2f} s at speed {args.speed}"),
        ]
    rows += [
        ("query time", f"{1000 * m['query_time_s']:.2f} ms (diverse paths {1000 * m['prepare_time_s']:.2f} ms, repair {1000 * m['repair_time_s']:.2f} ms)"),
        ("paths tried", f"{m['paths_tried']}, {m['collision_checks']} collision checks"),
        ("wall time", f"{time.perf_counter() - t0:.2f} s"),
    ]
    print(_table(rows))
    if args.json:
        result.to_json(args.json)
        print(f"wrote {args.json}")
    if args.trace:
        if result.success:
            result.write_trace(args.trace)
            print(f"wrote {args.trace}")
        else:
            print(f"no trace written: {result.reason}", file=sys.stderr)
    if args.plot:
        from . import plot

        plot.result_figure(result, out=args.plot)
        print(f"wrote {args.plot}")
    return 0 if result.success else 1


def cmd_show(args: argparse.Namespace) -> int:
    from . import plot

    name, scene, robot, start, goal, samples = _scene_arg(args)
    check_distinct({"--topology": args.topology}, [args.scene if os.path.exists(args.scene) else None, args.robot, args.query])
    check_writable("--topology", args.topology)
    if not scene.planar:
        raise field_error(ConfigError, "scene", name, "not a 2D scene: --topology pictures are drawn from above for planar scenes")
    rm = build_roadmap(args, scene, robot, samples)
    paths = rm.diverse_paths(start, goal, k=args.k)
    plot.topology_figure(rm, start, goal, paths, out=args.topology)
    print(f"wrote {args.topology}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from . import experiments

    return experiments.main(args.rest)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="morseplan", description="Topology-driven recovery path planning among moving obstacles.")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("scenes", help="list the built-in scenes").set_defaults(func=cmd_scenes)

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scene", help="a built-in scene name (see 'morseplan scenes') or a PMPL .env file")
        sp.add_argument("--robot", help="PMPL .robot file (with a .env scene)")
        sp.add_argument("--query", help="PMPL .query or run-configuration .xml (with a .env scene)")
        sp.add_argument("--hulls", action="store_true", help="check robot links as their convex hulls (faster for detailed meshes; conservative)")
        sp.add_argument("--samples", type=int, default=None, help="roadmap samples (default: the scene's)")
        sp.add_argument("--seed", type=int, default=1)
        sp.add_argument("-k", type=int, default=10, help="number of diverse paths")
        sp.add_argument("--validation", choices=["certified", "resolution"], default="certified", help="certified: every motion proven collision-free over its whole continuum (default); resolution: every configuration at the resolution valid (the paper's rule)")

    run = sub.add_parser("run", help="build the roadmap and plan the scene's query among moving obstacles (the main job)")
    common(run)
    run.add_argument("--obstacles", type=int, default=0, help="number of moving obstacles (random walks, as in the paper)")
    run.add_argument("--planner", choices=list(PLANNERS), default=PLANNERS[0], help="t2: the paper's recovery planner; t1: traffic-density baseline; replan: space-time search from scratch")
    run.add_argument("--speed", type=float, default=1.0, help="robot speed (metric units per second)")
    run.add_argument("--obstacle-speed", type=float, default=None, help="moving obstacles' speed (default: the robot's)")
    run.add_argument("--json", metavar="FILE", help="write the result (docs/result-format.md)")
    run.add_argument("--trace", metavar="FILE", help="write the motion trace (docs/result-format.md)")
    run.add_argument("--plot", metavar="FILE", help="draw the scene, the paths and the obstacles' trajectories")
    run.set_defaults(func=cmd_run)
    show = sub.add_parser("show", help="draw a 2D scene with its roadmap, Morse topology and diverse paths")
    common(show)
    show.add_argument("--topology", required=True, metavar="OUT.png", help="where to write the picture")
    show.set_defaults(func=cmd_show)
    bench = sub.add_parser("bench", help="the paper's experiments: CSV, Figures 5-7, Table 1 (see 'morseplan bench --help')", add_help=False)
    bench.add_argument("rest", nargs=argparse.REMAINDER)
    bench.set_defaults(func=cmd_bench)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:
        # Everything after "bench" belongs to the benchmark's own parser (argparse's REMAINDER
        # does not take options such as --quick when they come first).
        args = argparse.Namespace(func=cmd_bench, rest=argv[1:])
    else:
        args = parser().parse_args(argv)
    try:
        return int(args.func(args))
    except OutputError as e:
        print(f"morseplan: error: {e}", file=sys.stderr)
        return EXIT_OUTPUT
    except MorseplanError as e:
        print(f"morseplan: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("morseplan: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
