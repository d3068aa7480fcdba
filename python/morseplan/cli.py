"""The ``morseplan`` command line: list scenes, build and plan (the main job), draw pictures."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import List, Optional, Sequence

import numpy as np

from . import scenes
from .errors import MorseplanError


def _scene_arg(args: argparse.Namespace):
    """(name, scene, robot, start, goal, samples) for a built-in name or a PMPL .env path."""
    from . import pmpl
    from .robot import Robot
    from .scene import Scene

    if args.scene.endswith(".env"):
        if not args.robot or not args.query:
            raise SystemExit("a PMPL scene needs --robot FILE.robot and --query FILE (.query or PMPL .xml)")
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


def build_roadmap(args: argparse.Namespace, scene, robot, samples: int):
    from .roadmap import Roadmap

    return Roadmap.build(scene, robot, samples=args.samples or samples, seed=args.seed)


def cmd_run(args: argparse.Namespace) -> int:
    name, scene, robot, start, goal, samples = _scene_arg(args)
    t0 = time.perf_counter()
    rm = build_roadmap(args, scene, robot, samples)
    st = rm.build_stats
    topo = rm.topology
    path = rm.query(start, goal)
    diverse = rm.diverse_paths(start, goal, k=args.k)
    print(f"morseplan {name}: {robot.dof}-DOF {robot.name}, {scene.num_obstacles} static obstacles")
    rows = [
        ("roadmap", f"{rm.num_vertices} vertices, {rm.num_edges} edges, radius {rm.radius:.3f} ({'auto' if st['radius_auto'] else 'given'}), {rm.num_components} components"),
        ("topology", f"{len(topo.obstacle_points)} obstacle points, {topo.num_critical} critical points, {topo.num_regions} regions"),
        ("build (DMT) time", f"{st['build_time_s']:.3f} s (sampling {st['sampling_s']:.3f}, complex {st['complex_s']:.3f}, obstacle points {st['obstacle_points_s']:.3f}, Morse {st['morse_s']:.3f}, regions {st['regions_s']:.3f})"),
        ("shortest path", f"length {path.length:.3f}, {len(path)} waypoints" if path.success else f"none: {path.reason}"),
        ("diverse paths", ", ".join(f"{p.length:.1f}" for p in diverse) or "none"),
        ("wall time", f"{time.perf_counter() - t0:.2f} s"),
    ]
    print(_table(rows))
    return 0 if path.success else 1


def cmd_show(args: argparse.Namespace) -> int:
    from . import plot

    name, scene, robot, start, goal, samples = _scene_arg(args)
    if not scene.planar:
        raise SystemExit(f"'{name}' is not a 2D scene: --topology pictures are drawn from above for planar scenes")
    rm = build_roadmap(args, scene, robot, samples)
    paths = rm.diverse_paths(start, goal, k=args.k)
    plot.topology_figure(rm, start, goal, paths, out=args.topology)
    print(f"wrote {args.topology}")
    return 0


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

    run = sub.add_parser("run", help="build the roadmap and plan the scene's query (the main job)")
    common(run)
    run.set_defaults(func=cmd_run)
    show = sub.add_parser("show", help="draw a 2D scene with its roadmap, Morse topology and diverse paths")
    common(show)
    show.add_argument("--topology", required=True, metavar="OUT.png", help="where to write the picture")
    show.set_defaults(func=cmd_show)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.func(args))
    except MorseplanError as e:
        print(f"morseplan: error: {e}", file=sys.stderr)
        return 2
