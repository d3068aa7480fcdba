"""The ``morseplan`` command line: list scenes, build and plan (the main job), draw pictures.

Exit codes (README, "Command line"): 0 planned (or done), 1 no path found, 2 usage or input
error, 3 output error (a file or standard output could not be written: /dev/full), 130
interrupted (Ctrl-C); 1 too, quietly, when standard output is closed (a broken pipe, or started
with it closed: ``>&-``). User errors print one line, never a traceback; user text in what is
printed (names, paths) has its control characters escaped (errors.printable)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Dict, List, NoReturn, Optional, Sequence

from . import _core, scenes
from ._core import PLAN_DEFAULTS
from ._output import check_distinct, check_writable
from ._validate import INPUT_LIMITS, as_float, as_int, recording_inputs
from .errors import ConfigError, MorseplanError, OutputError, field_error, printable
from .planner import PLANNERS
from .roadmap import BUILD, DIVERSE, DIVERSITY, VALIDATIONS
from .timing import TIMINGS

EXIT_PLANNED, EXIT_NO_PATH, EXIT_INPUT, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: Standard output closed by its reader (`morseplan run ... | head -1`): a quiet exit 1, as
#: Python's own tools do (the recipe of the signal module's documentation).
EXIT_BROKEN_PIPE = 1


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line usage errors the README promises: ``morseplan: error: ...``
    and a hint, exit 2 (argparse's own prints the whole usage block)."""

    #: The subcommands' parsers by name (for errors about a subcommand's arguments).
    subcommands: "dict[str, argparse.ArgumentParser]" = {}

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"morseplan: error: {printable(message)} (try '{self.prog} --help')\n")


def _path_arg(text: str) -> str:
    """A path option's value: an empty string is refused (it was ignored: `--json ""` wrote
    nothing and said nothing)."""
    if not text:
        raise argparse.ArgumentTypeError("a file path is needed, not an empty string")
    return text


class _ClosedStdout:
    """Standard output when the process started with it closed (``morseplan scenes >&-``):
    writing is a broken pipe, handled as one (a quiet exit 1)."""

    def write(self, s: str) -> int:
        raise BrokenPipeError(9, "standard output is closed")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


class _Stdout:
    """Standard output whose write failures (other than a closed pipe) are OutputErrors:
    ``morseplan run ... > /dev/full`` exits 3 with one line, not a traceback."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def _fail(self, e: OSError) -> OutputError:
        return OutputError(f"standard output could not be written: {e.strerror or e}", "standard output", None)

    def write(self, s: str) -> int:
        try:
            return self._stream.write(s)
        except BrokenPipeError:
            raise
        except OSError as e:
            raise self._fail(e) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as e:
            raise self._fail(e) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null, so that Python's flush at exit cannot fail again (the standard
    recipe for a broken pipe)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


def _pmpl_problem(args: argparse.Namespace) -> "scenes.BuiltinScene":
    """A PMPL .env scene with its --robot and --query, as a problem."""
    from . import pmpl
    from .robot import Robot
    from .scene import Scene

    if not args.robot or not args.query:
        raise field_error(ConfigError, "--robot/--query", args.scene, "a PMPL scene needs --robot FILE.robot and --query FILE (.query or PMPL .xml)")
    scene = Scene.from_pmpl(args.scene)
    robot = Robot.from_pmpl(args.robot)
    if args.query.endswith(".xml"):
        s, g = pmpl.read_xml_query(args.query, robot.dof)
    else:
        q = pmpl.read_query(args.query, robot.dof)
        s, g = q[0], q[1]
    start, goal = pmpl.denormalise(s, robot.angular_dofs), pmpl.denormalise(g, robot.angular_dofs)
    return scenes.BuiltinScene(scene.name, scene, robot, start, goal, 10_000, (0, 0), "", max_obstacles=10**9)


def _problem(args: argparse.Namespace) -> "scenes.BuiltinScene":
    """The problem SCENE names: a built-in scene, a morseplan scene file (.json) or a PMPL .env
    (with --robot and --query); robots are checked as convex hulls with --hulls."""
    if args.scene.endswith(".env"):
        b = _pmpl_problem(args)
    elif args.scene.endswith(".json"):
        b = scenes.from_file(args.scene)
    else:
        b = scenes.load(args.scene)
    if getattr(args, "hulls", False):
        b.robot = b.robot.simplified()
    return b


def _scene_arg(args: argparse.Namespace):
    """(name, scene, robot, start, goal, samples) of SCENE (see _problem)."""
    b = _problem(args)
    return b.name, b.scene, b.robot, b.start, b.goal, b.samples


def _table(rows: Sequence[Sequence[object]]) -> str:
    width = max(len(str(r[0])) for r in rows)
    return "\n".join(f"  {str(k).ljust(width)}  {printable(v)}" for k, v in rows)


def cmd_scenes(args: argparse.Namespace) -> int:
    rows = []
    for name in scenes.names():
        b = scenes.load(name)
        lo, hi = b.obstacle_range
        rows.append((name, f"{b.robot.dof:>2} DOF   {lo}-{hi} moving obstacles   {b.description.split(':')[0]}"))
    print(_table(rows))
    return 0


def build_roadmap(args: argparse.Namespace, scene, robot, samples: int, progress: bool = False):
    """Load --roadmap FILE when given (refused unless built for this scene and robot, and with
    --samples if that is given too), else build one."""
    from .roadmap import Roadmap

    path = getattr(args, "roadmap", None)
    if not path:
        # --samples 0 is an error (from the build), not "the scene's default".
        n = samples if args.samples is None else args.samples
        return Roadmap.build(scene, robot, samples=n, seed=args.seed, progress=progress, validation=args.validation)
    rm = Roadmap.load(path, scene, robot)
    if args.samples is not None and args.samples != rm.params["samples"]:
        raise field_error(ConfigError, "--samples", args.samples, f"the roadmap in {path} was built with {rm.params['samples']} samples (drop --samples or rebuild it)")
    if args.validation != rm.validation:
        raise field_error(ConfigError, "--validation", args.validation, f"the roadmap in {path} was built with validation={rm.validation!r} (pass --validation {rm.validation} or rebuild it)")
    return rm


def _acceleration_arg(args: argparse.Namespace, dof: int) -> Optional[List[float]]:
    """--acceleration as numbers (None when not given), checked by the core's rule for a robot
    of `dof` DOFs; ConfigError naming the flag."""
    if args.acceleration is None:
        return None
    try:
        values = [float(x) for x in str(args.acceleration).split(",")]
    except ValueError:
        raise field_error(ConfigError, "--acceleration", args.acceleration, "must be a number or comma-separated numbers, one per DOF (DOF units per second squared)") from None
    try:
        return list(_core.check_acceleration(dof, values))
    except ConfigError as err:
        # The core's reason (a limit <= 0, none finite, the wrong count), for the flag.
        raise field_error(ConfigError, "--acceleration", args.acceleration, str(err)) from None


def _builtin_obstacles(args: argparse.Namespace):
    """(body, bounds, capacity) of the moving obstacles of SCENE (Nones for PMPL files)."""
    if args.scene.endswith(".env"):
        return None, None, None
    b = scenes.from_file(args.scene) if args.scene.endswith(".json") else scenes.load(args.scene)
    return b.obstacle_robot, b.obstacle_bounds, b.max_obstacles


def _inputs(args: argparse.Namespace) -> List[Optional[str]]:
    """The files a run reads (its outputs must be other files)."""
    scene = args.scene if os.path.exists(args.scene) else None
    return [scene, getattr(args, "robot", None), getattr(args, "query", None), getattr(args, "roadmap", None)]


def _scene_arg_reading(args: argparse.Namespace, outputs: Dict[str, Optional[str]]):
    """`_scene_arg`, then the outputs checked against every file it read (a scene file's
    meshes, URDF and SRDF, a PMPL environment's meshes): never written over."""
    with recording_inputs() as read:
        loaded = _scene_arg(args)
    check_distinct(outputs, read)
    return loaded


def cmd_build(args: argparse.Namespace) -> int:
    """Build a roadmap once and save it, for any number of later runs (--roadmap FILE)."""
    check_distinct({"--out": args.out}, _inputs(args))
    check_writable("--out", args.out)
    name, scene, robot, _, _, samples = _scene_arg_reading(args, {"--out": args.out})
    # The same build as 'run' makes (its --validation, --samples and --seed included).
    rm = build_roadmap(args, scene, robot, samples, progress=sys.stderr.isatty())
    rm.save(args.out)
    topo = rm.topology
    print(printable(f"morseplan build {name}: {robot.dof}-DOF {robot.name}, seed {args.seed}"))
    print(
        _table(
            [
                ("roadmap", f"{rm.num_vertices} vertices, {rm.num_edges} edges, radius {rm.radius:.3f}, {rm.num_components} components, {rm.validation} motions"),
                ("topology", f"{len(topo.obstacle_points)} obstacle points, {topo.num_critical} critical points, {topo.num_regions} regions"),
                ("build (DMT) time", f"{rm.build_time_s:.3f} s"),
                ("file", f"{args.out} ({os.path.getsize(args.out) / 1e6:.1f} MB)"),
            ]
        )
    )
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .errors import ObstacleError, field_error
    from .obstacles import MovingObstacles
    from .planner import RecoveryPlanner

    # Outputs are checked before the build: a run never ends by losing its result.
    outputs = {"--json": args.json, "--trace": args.trace, "--plot": args.plot, "--animate": args.animate}
    check_distinct(outputs, _inputs(args))
    for flag, path in outputs.items():
        if path:
            check_writable(flag, path)
    # Every option of the outputs and of the motion fails before the work, not after it.
    as_int("--trace-stride", args.trace_stride, lo=1)
    if args.animate:
        from .animate import check_options, check_output

        check_options(args.fps, args.frames, names=("--fps", "--frames", "max_frames"))
        check_output(args.animate)
    if args.plot:
        from .plot import picture_format

        picture_format(args.plot, "--plot", ConfigError)
    from .timing import DEFAULT_SPEED, as_velocity_scale

    if args.speed is not None:
        as_float("--speed", args.speed)
    try:
        as_velocity_scale(args.velocity_scale)
    except ConfigError as err:
        raise field_error(ConfigError, "--velocity-scale", args.velocity_scale, str(err).split(": ", 1)[-1]) from None
    # The bodies move at the speed asked for (1.0 by default), not at the one the robot's
    # velocity limits leave it.
    obstacle_speed = (DEFAULT_SPEED if args.speed is None else args.speed) if args.obstacle_speed is None else as_float("--obstacle-speed", args.obstacle_speed, cls=ObstacleError)
    name, scene, robot, start, goal, samples = _scene_arg_reading(args, outputs)
    acceleration = _acceleration_arg(args, robot.dof)
    if args.plot and not scene.planar:
        raise field_error(ConfigError, "--plot", args.plot, f"'{name}' is not a 2D scene: --plot pictures are drawn from above for planar scenes (--animate draws 3D scenes)")
    if args.obstacles < 0:
        raise field_error(ObstacleError, "--obstacles", args.obstacles, "the number of moving obstacles must be >= 0")
    # Closed-loop settings are checked before the build too (typed errors naming the flag).
    if args.deviation is not None and not (args.deviation >= 0 and args.deviation != float("inf")):
        raise field_error(ObstacleError, "--deviation", args.deviation, "must be a finite number >= 0")
    if args.control_period is not None and not (args.control_period > 0 and args.control_period != float("inf")):
        raise field_error(ConfigError, "--control-period", args.control_period, "must be a finite number > 0")
    if (args.deviation is not None or args.control_period is not None) and acceleration is not None:
        raise field_error(ConfigError, "--acceleration", args.acceleration, "closed-loop execution (--deviation, --control-period) times motions uniformly: acceleration limits apply to plans only")
    if (args.deviation is not None or args.control_period is not None) and args.planner == "t1":
        raise field_error(ConfigError, "--planner", args.planner, "closed-loop execution (--deviation) re-recovers with t2 or replans with replan (SIPP); t1 has no re-recovery")
    if args.obstacles > INPUT_LIMITS["max_moving_obstacles"]:
        raise field_error(ConfigError, "--obstacles", args.obstacles, f"above the limit of {INPUT_LIMITS['max_moving_obstacles']:,} moving obstacles (INPUT_LIMITS['max_moving_obstacles'])")
    if args.control_period is not None:
        from .execution import DEFAULT_MAX_TIME, check_control_steps

        check_control_steps("--control-period", args.control_period, DEFAULT_MAX_TIME)
    body, bounds, capacity = _builtin_obstacles(args)
    if capacity is not None and args.obstacles > capacity:
        raise field_error(ObstacleError, "--obstacles", args.obstacles, f"the '{name}' scene holds at most {capacity} moving obstacles")
    t0 = time.perf_counter()
    rm = build_roadmap(args, scene, robot, samples, progress=sys.stderr.isatty())
    st = rm.build_stats
    topo = rm.topology
    planner = RecoveryPlanner(rm, start, goal, k=args.k, diversity=args.diversity)
    obstacles = MovingObstacles.random(rm, args.obstacles, seed=args.seed, speed=obstacle_speed, body=body, avoid=start, bounds=bounds)
    execution = None
    if args.deviation is not None or args.control_period is not None:
        from .execution import EXECUTION, Execution

        period = EXECUTION["control_period"] if args.control_period is None else args.control_period
        deviation = 0.0 if args.deviation is None else args.deviation
        strategy = "none" if args.no_replan else args.planner
        execution = Execution(
            planner,
            obstacles,
            deviation=deviation,
            seed=args.seed,
            strategy=strategy,
            control_period=period,
            speed=args.speed,
            velocity_scale=args.velocity_scale,
            timing=args.timing,
            wait=not args.no_wait,
        )
        result = execution.run()
    else:
        result = planner.plan(
            obstacles,
            args.planner,
            speed=args.speed,
            velocity_scale=args.velocity_scale,
            timing=args.timing,
            wait=not args.no_wait,
            improve_effort=args.improve_effort,
            smooth=not args.no_smooth,
            acceleration=acceleration,
        )
    m = result.metrics
    print(printable(f"morseplan {name}: {robot.dof}-DOF {robot.name}, {scene.num_obstacles} static and {len(obstacles)} moving obstacles, planner {args.planner}"))
    rows = [("loaded", f"{rm.source} in {1000 * rm.load_time_s:.1f} ms")] if rm.source else []
    rows += [
        ("roadmap", f"{rm.num_vertices} vertices, {rm.num_edges} edges, radius {rm.radius:.3f} ({'auto' if st['radius_auto'] else 'given'}), {rm.num_components} components"),
        ("topology", f"{len(topo.obstacle_points)} obstacle points, {topo.num_critical} critical points, {topo.num_regions} regions"),
        ("build (DMT) time", f"{st['build_time_s']:.3f} s"),
        ("diverse paths", f"{len(planner.diverse)} (" + ", ".join(f"{p.length:.1f}" for p in planner.diverse) + ")"),
        ("result", f"{result.strategy}" + (f": {result.reason}" if result.reason else "")),
        ("speed", _speed_row(m)),
    ]
    if result.failure is not None:
        rows.insert(-1, ("failure", f"{result.failure['cause']}: {result.failure['detail']}"))
    if result.success and result.execution is None:
        rows += [
            ("length", f"{m['length']:.3f} (original {m['original_length']:.3f})" if m["original_length"] == m["original_length"] else f"{m['length']:.3f}"),
            ("max deflection", f"{m['max_deflection']:.3f}"),
            ("smoothing", _smoothing_row(m)),
            (
                "arrival time",
                f"{result.path.times[-1] if result.path.times is not None else float('nan'):.2f} s at speed {result.speed:.4g}"
                + (f", {_count_of(len(result.path.waits), 'wait')}, {result.path.wait_time_s:.2f} s in all" if result.path.waits else (", no waiting" if not args.no_wait else " (waiting off)")),
            ),
        ]
    if result.execution is not None:
        e = result.execution
        rt = e["recovery_time_s"]
        rows += [
            (
                "execution",
                f"{'success' if e['success'] else 'FAILED'}: deviation {e['deviation']:g}, control period {e['control_period']:g} s, {e['strategy']} re-recovery, {e['predictor']} predictor"
                + (f" ({e['reason']})" if e["reason"] else ""),
            ),
            (
                "executed arrival",
                f"{e['arrival_time_s']:.2f} s (planned {e['planned_arrival_time_s']:.2f} s)" if e["arrival_time_s"] is not None and e["planned_arrival_time_s"] is not None else "not at the goal",
            ),
            ("re-recoveries", f"{len(e['recoveries'])}" + (f", median {1000 * rt['median']:.2f} ms, p99 {1000 * rt['p99']:.2f} ms" if e["recoveries"] else "")),
            ("true-body collisions", f"{e['collisions']}"),
        ]
    rows += [
        ("query time", f"{1000 * m['query_time_s']:.2f} ms (diverse paths {1000 * m['prepare_time_s']:.2f} ms, repair {1000 * m['repair_time_s']:.2f} ms)"),
        ("paths tried", f"{m['paths_tried']}, {m['collision_checks']} collision checks"),
        ("wall time", f"{time.perf_counter() - t0:.2f} s"),
    ]
    print(_table(rows))
    if args.json:
        result.to_json(args.json)
        print(printable(f"wrote {args.json}"))
    if args.trace:
        if result.success or (result.execution is not None and len(result.path.configs)):
            result.write_trace(args.trace, stride=args.trace_stride)
            print(printable(f"wrote {args.trace}"))
        else:
            print(printable(f"no trace written: {result.reason}"), file=sys.stderr)
    if args.plot:
        from . import plot

        plot.result_figure(result, out=args.plot)
        print(printable(f"wrote {args.plot}"))
    if args.animate:
        _write_animation(args, result)
    return 0 if result.success else 1


def _count_of(n: int, noun: str) -> str:
    """ "1 wait", "3 waits"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _smoothing_row(m) -> str:
    sm = m.get("smoothing")
    if not sm:
        return "off"
    return f"length {sm['length_before']:.3f} -> {m['length']:.3f}, arrival {sm['arrival_before']:.2f} -> {m['arrival_time_s']:.2f} s ({_count_of(sm['shortcuts'], 'shortcut')}, {1000 * m.get('smoothing_time_s', 0.0):.2f} ms)"


def _speed_row(m) -> str:
    """How the robot's speed was chosen: the timing rule and the joint whose limit binds."""
    row = f"{m['speed']:.4g} ({m['timing']} timing"
    if m["speed_limited_by"] is not None:
        req = "" if m["speed_requested"] is None else f", {m['speed_requested']:g} asked"
        row += f": limited by joint {m['speed_limited_by']}'s velocity limit x {m['velocity_scale']:g}{req}"
    acc = m.get("acceleration_limits")
    if acc is not None:
        row += "; every motion rest to rest within accelerations " + ", ".join("inf" if a is None else f"{a:g}" for a in acc)
    return row + ")"


def _write_animation(args: argparse.Namespace, result) -> None:
    if not result.has_motion:
        print(printable(f"no animation written: {result.reason}"), file=sys.stderr)
        return
    info = result.animate(args.animate, fps=args.fps, frames=args.frames)
    print(printable(f"wrote {args.animate} ({info.frames} frames at {info.fps:g} fps, {info.duration_s:.1f} s of motion, rendered in {info.render_s:.1f} s)"))


def cmd_show(args: argparse.Namespace) -> int:
    from . import plot

    check_distinct({"--topology": args.topology}, _inputs(args))
    check_writable("--topology", args.topology)
    name, scene, robot, start, goal, samples = _scene_arg_reading(args, {"--topology": args.topology})
    if not scene.planar:
        raise field_error(ConfigError, "scene", name, "not a 2D scene: --topology pictures are drawn from above for planar scenes")
    rm = build_roadmap(args, scene, robot, samples)
    paths = rm.diverse_paths(start, goal, k=args.k, diversity=args.diversity)
    plot.topology_figure(rm, start, goal, paths, out=args.topology)
    print(printable(f"wrote {args.topology}"))
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from . import viewer

    return viewer.main(args)


def cmd_bench(args: argparse.Namespace) -> int:
    from . import experiments

    return experiments.main(args.rest)


def parser() -> _Parser:
    p = _Parser(prog="morseplan", description="Topology-driven recovery path planning among moving obstacles.")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("scenes", help="list the built-in scenes").set_defaults(func=cmd_scenes)

    def common(sp: argparse.ArgumentParser, diverse: bool = True) -> None:
        """SCENE and the roadmap's options; with `diverse`, the diverse paths' too (a command
        that makes none has no such options: an option must reach what it configures)."""
        sp.add_argument("scene", type=_path_arg, help="a built-in scene name (see 'morseplan scenes'), a morseplan scene file (.json, docs/formats.md) or a PMPL .env file")
        sp.add_argument("--robot", type=_path_arg, help="PMPL .robot file (with a .env scene)")
        sp.add_argument("--query", type=_path_arg, help="PMPL .query or run-configuration .xml (with a .env scene)")
        sp.add_argument("--hulls", action="store_true", help="check robot links as their convex hulls (faster for detailed meshes; conservative)")
        sp.add_argument("--samples", type=int, default=None, help="roadmap samples (default: the scene's)")
        sp.add_argument("--seed", type=int, default=1)
        if diverse:
            sp.add_argument("-k", type=int, default=DIVERSE["k"], help="number of diverse paths")
            sp.add_argument(
                "--diversity",
                choices=list(DIVERSITY),
                default=DIVERSITY[0],
                help="homotopy: diverse paths in pairwise different homotopy classes first (default); signature: the paper's rule, every new critical-point signature",
            )
        sp.add_argument(
            "--validation",
            choices=list(VALIDATIONS),
            default=BUILD["validation"],
            help="certified: every motion proven collision-free over its whole continuum (default); resolution: every configuration at the resolution valid (the paper's rule)",
        )

    run = sub.add_parser("run", help="build the roadmap and plan the scene's query among moving obstacles (the main job)")
    common(run)
    run.add_argument("--obstacles", type=int, default=0, help="number of moving obstacles (random walks, as in the paper)")
    run.add_argument("--planner", choices=list(PLANNERS), default=PLANNERS[0], help="t2: the paper's recovery planner; t1: traffic-density baseline; replan: space-time search from scratch")
    run.add_argument(
        "--no-smooth", action="store_true", help="return the planner's path as it found it (the paper's); by default it is smoothed by shortcuts that keep it valid and in its homotopy class"
    )
    run.add_argument("--no-wait", action="store_true", help="the robot never stops (the paper's model); by default it may wait at roadmap vertices while bodies pass")
    run.add_argument(
        "--improve-effort",
        type=float,
        default=PLAN_DEFAULTS["improve_effort"],
        metavar="X",
        help="T2 with waiting looks for an earlier arrival than its repair without waiting with at most X times the collision checks that repair took (default %(default)s; inf: unbounded; 0: none)",
    )
    run.add_argument(
        "--speed",
        type=float,
        default=None,
        help=f"robot speed (metric units per second; default {PLAN_DEFAULTS['speed']:g}, or for a robot with joint velocity limits the fastest speed that keeps them)",
    )
    run.add_argument("--velocity-scale", type=float, default=1.0, metavar="S", help="keep every joint within S times its velocity limit, S in (0, 1] (default 1)")
    run.add_argument(
        "--timing",
        choices=list(TIMINGS),
        default=None,
        help="limits: the speed is lowered so that every joint keeps within its velocity limit (default for robots with limits); uniform: exactly --speed (the paper's rule)",
    )
    run.add_argument(
        "--acceleration",
        type=str,
        default=None,
        metavar="A",
        help="acceleration limits, DOF units/s^2: one number for every DOF or one per DOF, comma-separated; every motion is then rest to rest within them (default: the paper's uniform timing)",
    )
    run.add_argument("--obstacle-speed", type=float, default=None, help="moving obstacles' speed (default: the robot's)")
    run.add_argument(
        "--deviation",
        type=float,
        default=None,
        metavar="D",
        help="execute the plan in closed loop among bodies that deviate from their trajectories by D >= 0 (speeds off by up to D, pauses, detours; docs/execution.md), re-recovering when the rest of the plan becomes invalid",
    )
    run.add_argument(
        "--control-period",
        type=float,
        default=None,
        metavar="S",
        help=f"seconds between two observations of the bodies in closed-loop execution (default {_core.EXECUTION_DEFAULTS['control_period']:g}; implies --deviation 0 when given alone)",
    )
    run.add_argument("--no-replan", action="store_true", help="in closed-loop execution, follow the first plan whatever happens (the baseline)")
    run.add_argument("--json", metavar="FILE", type=_path_arg, help="write the result (docs/result-format.md)")
    run.add_argument("--trace", metavar="FILE", type=_path_arg, help="write the motion trace (docs/result-format.md)")
    run.add_argument("--trace-stride", type=int, default=1, metavar="N", help="keep every N-th frame of the trace (traces at full resolution can be large for 3D scenes)")
    run.add_argument("--plot", metavar="FILE", type=_path_arg, help="draw the scene, the paths and the obstacles' trajectories")
    run.add_argument("--roadmap", metavar="FILE", type=_path_arg, help="plan on a roadmap saved by 'morseplan build' instead of building one")
    run.add_argument("--animate", metavar="FILE", type=_path_arg, help="write an animation of the motion (.gif, or .mp4 with the 'video' extra)")
    run.add_argument("--frames", type=int, default=None, help="animation frames (default: one per 1/fps s of motion, at most 120)")
    run.add_argument("--fps", type=float, default=20.0, help="animation frame rate (default 20)")
    run.set_defaults(func=cmd_run)
    build = sub.add_parser("build", help="build a scene's roadmap and Morse topology once and save it (for 'run --roadmap')")
    common(build, diverse=False)
    build.add_argument("--out", required=True, metavar="FILE", type=_path_arg, help="where to write the roadmap (.mpmap, docs/formats.md)")
    build.set_defaults(func=cmd_build)
    view = sub.add_parser("view", help="interactive 3D viewer of a motion trace (needs the 'viewer' extra: pip install \"morseplan[viewer]\")")
    view.add_argument("trace", type=_path_arg, help="a trace written by 'morseplan run ... --trace FILE' (docs/result-format.md)")
    view.add_argument("--host", default="127.0.0.1", help="address to serve on (default: this machine only)")
    view.add_argument("--port", type=int, default=8080)
    view.add_argument("--max-frames", type=int, default=600, help="frames kept from the trace for the time slider")
    view.set_defaults(func=cmd_view)
    show = sub.add_parser("show", help="draw a 2D scene with its roadmap, Morse topology and diverse paths")
    common(show)
    show.add_argument("--topology", required=True, metavar="OUT.png", type=_path_arg, help="where to write the picture")
    show.add_argument("--roadmap", metavar="FILE", type=_path_arg, help="draw a roadmap saved by 'morseplan build' instead of building one")
    show.set_defaults(func=cmd_show)
    bench = sub.add_parser("bench", help="the paper's experiments: CSV, Figures 5-7, Table 1 (see 'morseplan bench --help')", add_help=False)
    bench.add_argument("rest", nargs=argparse.REMAINDER)
    bench.set_defaults(func=cmd_bench)
    p.subcommands = dict(sub.choices)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    saved = sys.stdout
    try:
        os.fstat(1)
        fd1_open = True
    except OSError:
        fd1_open = False
    if sys.stdout is None or not fd1_open:
        # Started with standard output closed (`>&-`): fd 1 onto /dev/null, so no file opened
        # later takes its place, and writing the report is a closed pipe (a quiet exit 1).
        if not fd1_open:
            _silence_stdout()
        sys.stdout = _ClosedStdout()
    else:
        sys.stdout = _Stdout(sys.stdout)
    try:
        return _main(argv)
    finally:
        sys.stdout = saved


def _main(argv: List[str]) -> int:
    if argv[:1] == ["bench"]:
        # Everything after "bench" belongs to the benchmark's own parser (argparse's REMAINDER
        # does not take options such as --quick when they come first).
        args = argparse.Namespace(func=cmd_bench, rest=argv[1:])
    else:
        p = parser()
        args, extra = p.parse_known_args(argv)
        if extra:  # said by the subcommand's parser, whose --help lists its options
            p.subcommands.get(args.command, p).error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
        return code
    except BrokenPipeError:
        # `morseplan run ... | head -1`: the reader went away; no traceback, and Python's own
        # flush at exit must not fail again (the standard recipe: stdout onto /dev/null).
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OutputError as e:
        if e.field == "standard output":  # /dev/full: what is left in the buffer is lost
            _silence_stdout()
        print(printable(f"morseplan: error: {e}"), file=sys.stderr)
        return EXIT_OUTPUT
    except MorseplanError as e:
        print(printable(f"morseplan: error: {e}"), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("morseplan: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
