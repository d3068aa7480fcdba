"""Limits and typed errors: the hostile-user findings (issue #11 and later rounds), each with
the test that shows its fix.

Limits, typed errors, wrong answers fixed, outputs that never lose anything, CLI exit codes and
Ctrl-C. Core-level properties (every planner's paths valid on random problems, T1 on a path
whose traffic estimate is zero, cancellation at every poll) are Rust tests in
rust/morseplan-core (planning::tests, roadmap::tests)."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import morseplan as mp
from fuzz_targets import CUBE_G
from morseplan import _core, cli
from morseplan.errors import ConfigError, ObstacleError, OutputError, QueryError, RobotError, SceneError


@pytest.fixture(scope="module")
def small(house):
    """A small House roadmap, a prepared query and a solved plan among 4 moving obstacles."""
    rm = mp.Roadmap.build(house.scene, house.robot, samples=1500, seed=3)
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 4, seed=2, avoid=house.start)
    result = planner.plan(obstacles)
    assert result.success
    return rm, planner, obstacles, result


# ----------------------------------------------------------------------------- limits


@pytest.mark.parametrize("samples", [10**12, 10**10, 10**9])
def test_oversized_sample_counts_are_refused_before_allocating(house, samples):
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, house.robot, samples=samples)
    assert e.value.field == "samples" and "max_memory_bytes" in str(e.value)


def test_oversized_obstacle_point_counts_are_refused(house):
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, house.robot, samples=100, obstacle_points=10**12)
    assert e.value.field == "obstacle_points"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(radius=1e9), "radius"),
        (dict(segment_length=1e9), "segment_length"),
        (dict(resolution=(1e-9, 1e-9)), "radius"),
    ],
)
def test_unbounded_work_per_motion_is_refused(house, kwargs, field):
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, house.robot, samples=200, **kwargs)
    assert e.value.field == field and "max_steps_per_edge" in str(e.value)


def test_a_tiny_robot_is_refused_not_run_for_minutes(house):
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, mp.Robot.planar_box([1e-9] * 3), samples=200)
    assert "resolution" in str(e.value) and "max_steps_per_edge" in str(e.value)


def test_limits_are_parameters_with_the_cores_defaults(house):
    assert _core.LIMIT_DEFAULTS == {"max_memory_bytes": 4 << 30, "max_steps_per_edge": 100_000}
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, house.robot, samples=200, max_steps_per_edge=10)
    assert "max_steps_per_edge" in str(e.value)
    with pytest.raises(ConfigError):
        mp.Roadmap.build(house.scene, house.robot, samples=200, max_memory_bytes=1000)
    for bad in (0, -1, 2**64, 1.5):
        with pytest.raises(ConfigError):
            mp.Roadmap.build(house.scene, house.robot, samples=200, max_memory_bytes=bad)
    # Raising a limit lets the refused build run.
    rm = mp.Roadmap.build(house.scene, house.robot, samples=200, radius=1e9, topology=False, max_steps_per_edge=10**7)
    assert rm.num_vertices == 200


# ----------------------------------------------------------------------------- Ctrl-C

CHILD = textwrap.dedent(
    """
    import signal, sys, time
    import morseplan as mp
    # A shell that starts the tests in the background makes its children ignore SIGINT, and
    # Python then installs no KeyboardInterrupt handler: restore it, as a terminal has it.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    h = mp.scenes.load("house")
    print("ready", flush=True)
    t0 = time.perf_counter()
    try:
        {call}
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(0)
    print("finished", flush=True)
    """
)


@pytest.mark.parametrize(
    "call",
    [
        "mp.Roadmap.build(h.scene, h.robot, samples=300_000, seed=1)",
        "mp.Roadmap.build(h.scene, h.robot, samples=300_000, seed=1, progress=True)",
        "mp.MovingObstacles.random(mp.Roadmap.build(h.scene, h.robot, samples=300, topology=False), 2, body=mp.Robot.planar_box([6, 4, 1]), prm_samples=1_000_000)",
    ],
)
def test_ctrl_c_interrupts_long_calls(call):
    """SIGINT during a call that would run for many seconds raises KeyboardInterrupt (the
    timeout is a hang guard, not a speed assertion). The calls are builds that pass every limit
    and take far longer than the second before the signal (300,000 House samples: 30 times the
    default roadmap, about 7 s here; a walk PRM of 1,000,000 for the bodies, about 10 s); with 3,000,000 the sampling alone could end within that second and the
    memory limit on the candidate edges answer before the signal."""
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(call=call)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready"
        import time

        time.sleep(1.0)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    assert "interrupted" in out, (out, err)


# ----------------------------------------------------------------------------- wrong answers


def test_truncated_byu_meshes_are_refused(tmp_path):
    from morseplan import pmpl

    ok = tmp_path / "cube.g"
    ok.write_text(CUBE_G)
    assert len(pmpl.read_byu(str(ok)).faces) == 12
    lines = CUBE_G.splitlines()
    short = tmp_path / "short.g"
    short.write_text("\n".join(lines[:11]) + "\n")  # header says 12 polygons, the file holds 1
    with pytest.raises(SceneError, match="polygon count"):
        pmpl.read_byu(str(short))
    bad_connect = tmp_path / "connect.g"
    bad_connect.write_text(CUBE_G.replace("      1       8      12      36", "      1       8      12      40"))
    with pytest.raises(SceneError, match="connectivity count"):
        pmpl.read_byu(str(bad_connect))


def _scene_doc(**changes):
    d = json.load(open(os.path.join(os.path.dirname(mp.__file__), "data", "house.json")))
    d.update(changes)
    return d


@pytest.mark.parametrize(
    "doc, field",
    [
        (_scene_doc(planar="no"), "planar"),
        (_scene_doc(planar=1), "planar"),
        (_scene_doc(obstacles=5), "obstacles"),
        (_scene_doc(bounds=[0, 1]), "bounds"),
        (_scene_doc(obstacles=[{"shape": "sphere", "radius": "1"}]), "obstacles[0].radius"),
        (_scene_doc(obstacles=[{"shape": "box", "size": [1, "2", 3]}]), "obstacles[0].size[1]"),
        (_scene_doc(obstacles=[7]), "obstacles[0]"),
        (_scene_doc(obstacles=[{"shape": "sphere", "radius": 10**400}]), "obstacles[0].radius"),
        (_scene_doc(obstacles=[{"shape": "box", "size": [1, 1, 1], "xyz": {"x": 1}}]), "obstacles[0].xyz"),
        ([1, 2, 3], "scene"),
        ("house", "scene"),
    ],
)
def test_scene_files_with_wrong_json_types_are_scene_errors(tmp_path, doc, field):
    from morseplan import scenefile

    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(SceneError) as e:
        scenefile.load(str(path))
    assert e.value.field == field, str(e.value)


def test_robot_entries_with_wrong_json_types_are_scene_errors():
    from morseplan import scenefile

    for r, field in (
        ({"kind": 3}, "robot.kind"),
        ({"kind": "free_chain", "links": "4"}, "robot.links"),
        ([], "robot"),
        ({"kind": "urdf", "file": "x.urdf", "ignore_pairs": [["a"]]}, "robot.ignore_pairs[0]"),
    ):
        with pytest.raises(SceneError) as e:
            scenefile.robot_from_dict(r)
        assert e.value.field == field


def test_trace_stride_must_be_a_positive_integer(small):
    *_, result = small
    for bad in (-1, 0, 2.5, True):
        with pytest.raises(ConfigError) as e:
            result.trace(stride=bad)
        assert e.value.field == "stride"
    full, every3 = result.trace(1)["frames"], result.trace(3)["frames"]
    assert every3[0] == full[0] and every3[-1] == full[-1], "frames go forward and end at the goal"
    assert [f["t"] for f in every3] == sorted(f["t"] for f in every3)


def test_avoid_is_checked_as_a_configuration(small, house):
    rm = small[0]
    for bad, field in (([1.0, 2.0], "avoid"), ([float("nan"), 0.0, 0.0], "avoid[0]"), ([-1e9, 0.0, 0.0], "avoid[0]"), ("abc", "avoid")):
        with pytest.raises(QueryError) as e:
            mp.MovingObstacles.random(rm, 2, avoid=bad)
        assert e.value.field == field, str(e.value)
    wall = [0.0, 0.0, 0.0]
    assert not rm.is_valid(wall), "the house's centre is a wall"
    with pytest.raises(QueryError, match="collision"):
        mp.MovingObstacles.random(rm, 2, avoid=wall)


def test_obstacles_of_another_scene_are_refused(small):
    rm, planner, obstacles, _ = small
    office = mp.scenes.load("office")
    other = mp.Roadmap.build(office.scene, office.robot, samples=600, seed=1, topology=False)
    foreign = mp.MovingObstacles.random(other, 2, seed=1)
    with pytest.raises(ObstacleError) as e:
        planner.plan(foreign)
    assert e.value.field == "obstacles"
    # The same static obstacles within other bounds (where moving bodies may go) are the same scene.
    narrowed = mp.MovingObstacles.random(rm, 2, seed=1, bounds=(rm.scene.lower, rm.scene.upper - 1.0))
    assert planner.plan(narrowed).planner == "t2"
    with pytest.raises(ObstacleError):
        planner.plan("not obstacles")  # type: ignore[arg-type]


def test_times_must_be_finite(small):
    obstacles = small[2]
    for t in (float("nan"), float("inf")):
        with pytest.raises(QueryError):
            obstacles.configs_at(t)
        with pytest.raises(QueryError):
            obstacles.link_poses_at([0.0, t])
        with pytest.raises(QueryError):
            obstacles._core.configs_at([t])
    assert len(obstacles.configs_at(1.5)) == 4


def test_expansions_count_the_nodes_repairs_settle(small, house):
    rm, planner, _, _ = small
    repaired = 0
    for seed in (3, 4):
        obstacles = mp.MovingObstacles.random(rm, 10, seed=seed, avoid=house.start)
        for name in _core.PLANNERS:
            r = planner.plan(obstacles, name)
            if r.strategy in ("deflected", "waited", "fallback"):
                repaired += 1
                assert r.metrics["expansions"] > 0, (name, r.strategy)
    assert repaired >= 4


def test_builders_build_once():
    b = _core.SceneBuilder([0, 0, 0], [1, 1, 1])
    b.add_primitive("box", "box", [0.1, 0.1, 0.1], np.eye(4))
    assert b.build().num_obstacles == 1
    with pytest.raises(SceneError):
        b.build()
    with pytest.raises(SceneError):
        b.add_primitive("box2", "box", [0.1, 0.1, 0.1], np.eye(4))
    r = _core.RobotBuilder("r", "planar", np.eye(4))
    r.add_primitive(r.add_link("l"), "box", [0.1, 0.1, 0.1], np.eye(4))
    assert r.build().dof == 3
    with pytest.raises(RobotError):
        r.build()
    with pytest.raises(RobotError):
        r.add_link("again")


def test_max_searches_zero_is_refused_not_clamped(small, house):
    rm = small[0]
    with pytest.raises(ConfigError) as e:
        mp._core.DiverseSettings(k=3, max_searches=0)
    assert e.value.field == "max_searches"
    with pytest.raises(ConfigError):
        rm.diverse_paths(house.start, house.goal, 3, max_searches=0)
    assert len(rm.diverse_paths(house.start, house.goal, 3, max_searches=1)) >= 1


def test_bad_robot_poses_are_robot_errors():
    box = mp.Box((1.0, 1.0, 1.0))
    with pytest.raises(RobotError):
        mp.Robot("r", "planar", [mp.Link("l", [mp.Placed(box, np.eye(3))])]).core()
    with pytest.raises(RobotError):
        mp.Robot("r", "planar", [mp.Link("l", [mp.Placed(box)])], base_pose=np.zeros((2, 2)))
    with pytest.raises(RobotError):
        mp.Robot("r", "planar", [mp.Link("a", [mp.Placed(box)]), mp.Link("b")], [mp.Joint("j", 0, 1, "revolute", origin="x")]).core()  # type: ignore[arg-type]


def test_names_come_from_the_core_with_their_aliases(house):
    assert mp.planner.PLANNERS == tuple(_core.PLANNERS) == ("t2", "t1", "replan")
    body = mp.MovingBody("b", house.robot, [[-40.0, 30.0, 0.0], [-30.0, 30.0, 0.0]], [0.0, 5.0], "ping-pong")
    obstacles = mp.MovingObstacles(house.scene, [body])
    assert obstacles.bodies[0].repeat == "pingpong"
    assert mp.Robot("r", "free6", [mp.Link("l", [mp.Placed(mp.Box((1.0, 1.0, 1.0)))])]).base == "free"
    assert mp.Robot("r", "volumetric", [mp.Link("l")]).dof == 6
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(house.scene, [mp.MovingBody("b", house.robot, [[0.0, 0.0, 0.0]], [0.0], "sometimes")])
    assert "back-and-forth" in str(e.value), "the error lists what the core accepts"
    with pytest.raises(ConfigError):
        _core.canonical_name("planner", "t3")


# ----------------------------------------------------------------------------- integers


def test_64_bit_seeds_are_accepted_and_larger_integers_typed(house):
    for seed in (2**63, 2**64 - 1):
        rm = mp.Roadmap.build(house.scene, house.robot, samples=150, seed=seed, topology=False)
        assert rm.params["seed"] == seed
        assert len(mp.MovingObstacles.random(rm, 1, seed=seed)) == 1
    for name, kwargs in (("seed", dict(seed=2**64)), ("samples", dict(samples=2**64)), ("samples", dict(samples=2**70)), ("neighbours", dict(neighbours=2**64))):
        with pytest.raises(ConfigError) as e:
            mp.Roadmap.build(house.scene, house.robot, **{"samples": 150, **kwargs})
        assert e.value.field == name


def test_huge_counts_are_typed_errors(small, house):
    rm, planner, obstacles, _ = small
    # Limits are ConfigErrors, whatever they limit.
    with pytest.raises(ConfigError, match="max_moving_obstacles"):  # a stated count limit first (issue #24)
        mp.MovingObstacles.random(rm, 10**18)
    with pytest.raises(ConfigError, match="max_memory_bytes"):
        mp.MovingObstacles.random(rm, 2, steps=10**18)
    with pytest.raises(ObstacleError):
        mp.MovingObstacles.random(rm, 2**64)
    with pytest.raises(ConfigError):
        planner.plan(obstacles, max_expansions=2**64)
    with pytest.raises(ConfigError):
        planner.plan(obstacles, labels_per_node=256)
    assert len(rm.diverse_paths(house.start, house.goal, k=10**18)) >= 1, "k is a cap, not an allocation"


# ----------------------------------------------------------------------------- outputs


def test_outputs_are_refused_or_fail_typed(small, tmp_path, monkeypatch):
    result = small[3]
    # A read-only folder (root ignores permission bits, so the refusal is simulated).
    import tempfile

    def readonly(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    with monkeypatch.context() as m:
        m.setattr(tempfile, "mkstemp", readonly)
        with pytest.raises(OutputError, match="Permission denied"):
            result.to_json(str(tmp_path / "r.json"))
    with pytest.raises(OutputError):
        result.to_json(str(tmp_path / "missing" / "r.json"))
    with pytest.raises(OutputError):
        result.to_json(str(tmp_path))
    ro = tmp_path / "ro.json"
    ro.write_text("keep")
    ro.chmod(0o444)
    with pytest.raises(OutputError, match="read-only"):
        result.to_json(str(ro))
    assert ro.read_text() == "keep"
    # A full disk: the error is typed and nothing is left behind.
    import morseplan.result as result_mod

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(result_mod.json, "dump", full)
    with pytest.raises(OutputError, match="No space left"):
        result.to_json(str(tmp_path / "full.json"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro.json"]


def test_symlinked_outputs_are_written_through(small, tmp_path):
    result = small[3]
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    result.to_json(str(link))
    assert link.is_symlink(), "the link stays"
    assert json.loads(target.read_text())["format"] == "morseplan.result/1"


# ----------------------------------------------------------------------------- CLI


def _cli(args, capsys):
    code = cli.main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_cli_exit_codes(tmp_path, capsys):
    run = ["run", "house", "--samples", "1500", "--seed", "3"]
    assert _cli(run, capsys)[0] == 0
    code, err = _cli(["run", "house", "--samples", "0"], capsys)
    assert code == 2 and "samples = 0" in err, err
    # The goal sealed in a box: no roadmap (and no local tree) joins it.
    sealed = {
        "format": "morseplan.scene/1",
        "name": "sealed",
        "planar": True,
        "bounds": {"lower": [-20, -20, -1], "upper": [20, 20, 1]},
        "robot": {"kind": "planar_box", "name": "base", "size": [2, 1, 1]},
        "query": {"start": [-10, 0, 0], "goal": [10, 0, 0]},
        "obstacles": [
            {"name": f"cell_{k}", "shape": "box", "size": s, "xyz": c}
            for k, (s, c) in enumerate([([8, 1, 2], [10, 3.5, 0]), ([8, 1, 2], [10, -3.5, 0]), ([1, 8, 2], [6.5, 0, 0]), ([1, 8, 2], [13.5, 0, 0])])
        ],
    }
    (tmp_path / "sealed.json").write_text(json.dumps(sealed))
    assert _cli(["run", str(tmp_path / "sealed.json"), "--samples", "300"], capsys)[0] == 1, "a sealed goal: no path"
    code, err = _cli(run + ["--json", str(tmp_path)], capsys)
    assert code == 3 and err.count("\n") == 1, err
    code, err = _cli(run + ["--json", str(tmp_path / "no" / "r.json")], capsys)
    assert code == 3, err
    same = str(tmp_path / "same.json")
    code, err = _cli(run + ["--json", same, "--trace", same], capsys)
    assert code == 2 and "same file" in err, err
    assert not os.path.exists(same)
    code, err = _cli(["run", "house", "--seed", str(2**64)], capsys)
    assert code == 2 and "seed" in err, err
    code, err = _cli(["run", "nowhere.env"], capsys)
    assert code == 2 and "--robot" in err, err


def test_cli_never_writes_over_an_input(tmp_path, capsys):
    env = tmp_path / "s.env"
    (tmp_path / "cube.g").write_text(CUBE_G)
    env.write_text("Boundary Box2D [-10:10 ; -10:10]\nMultiBodies 1\nPassive\ncube.g 0 0 0 0 0 0\n")
    robot = tmp_path / "r.robot"
    robot.write_text("1\ncube.g Planar Rotational\n")
    query = tmp_path / "q.query"
    query.write_text("0 -8 -8 0\n0 8 8 0\n")
    before = query.read_text()
    code, err = _cli(["run", str(env), "--robot", str(robot), "--query", str(query), "--json", str(query)], capsys)
    assert code == 2 and "input" in err, err
    assert query.read_text() == before


def test_pmpl_ranges_that_only_look_like_numbers_are_typed(tmp_path):
    """Found by the fuzz run (benches/fuzz_loaders.py): '--110' matched the range pattern and
    reached float()."""
    from fuzz_targets import ENV, ROBOT

    (tmp_path / "cube.g").write_text(CUBE_G)
    env = tmp_path / "s.env"
    env.write_text(ENV.replace("[-10:10 ;", "[--110:10 ;"))
    with pytest.raises(SceneError, match="two numbers"):
        mp.Scene.from_pmpl(str(env))
    robot = tmp_path / "r.robot"
    robot.write_text(ROBOT.replace("-0.5:0.5", "-0.5-:0.5"))
    with pytest.raises(RobotError, match="two numbers"):
        mp.Robot.from_pmpl(str(robot))


def test_a_failed_result_is_written_as_json_with_nulls(tmp_path):
    """A failed run's metrics hold NaN (no arrival, no length): the JSON says null, as the
    result format promises, instead of refusing to write (it raised ValueError)."""
    import json

    s = mp.Scene([0, 0], [10, 10], planar=True)
    s.add_box("wall", [0.4, 10, 1], mp.pose([5, 5, 0]))
    rm = mp.Roadmap.build(s, mp.Robot.planar_box([0.5, 0.5, 0.5]), samples=300, seed=1)
    res = mp.RecoveryPlanner(rm, [1, 1, 0], [9, 9, 0]).plan(mp.MovingObstacles(s, []), "t2")
    assert not res.success
    res.to_json(tmp_path / "failed.json")
    doc = json.loads((tmp_path / "failed.json").read_text())
    assert doc["success"] is False and doc["metrics"]["arrival_time_s"] is None


def test_time_scales_no_plan_can_span_are_typed_errors(house, house_roadmap):
    """Bodies or a robot at 1e308 (or 1e-300) units per second made the safe-interval lists
    and unrolled trajectories grow without bound: an abort on a 4 GiB allocation, or a search
    that never ended. Now a typed error naming what to change, before any search."""
    from morseplan.errors import ConfigError, ObstacleError

    planner = mp.RecoveryPlanner(house_roadmap, house.start, house.goal)
    fast = mp.MovingObstacles.random(house_roadmap, 2, seed=1, speed=1e308, avoid=house.start)
    with pytest.raises(ObstacleError, match="cycles"):
        planner.plan(fast, "t2")
    normal = mp.MovingObstacles.random(house_roadmap, 2, seed=1, avoid=house.start)
    for kwargs in ({"speed": 1e308}, {"horizon": 1e308}):
        with pytest.raises(ConfigError, match="time scales"):
            planner.plan(normal, "replan", **kwargs)
    with pytest.raises(ObstacleError, match="far faster than the robot"):
        planner.plan(normal, "t2", speed=1e-300)
    assert planner.plan(normal, "t2").success


def test_a_sphere_cover_budget_is_bounded():
    """The cover's grids are sized from max_spheres: 2**63 aborted the process on its allocation."""
    from morseplan.errors import RobotError

    box = mp.Robot.planar_box([0.1, 0.1, 0.1])
    with pytest.raises(RobotError, match="max_spheres"):
        box.spherized(1e-6, max_spheres=2**63)
    assert box.spherized(0.02).approximation["spheres"] >= 1


# ----------------------------------------------------------------------------- second hostile round


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(query={"start": [1, "x", 0], "goal": [9, 9, 0]}), "query.start[1]"),
        (dict(query={"start": [1, 1, 0], "goal": "abc"}), "query.goal"),
        (dict(query={"start": [1, 1, [1, 2]], "goal": [9, 9, 0]}), "query.start[2]"),
        (dict(query={"start": [1, 1], "goal": [9, 9, 0]}), "query.start"),
        (dict(defaults="x"), "defaults"),
        (dict(defaults=[1, 2]), "defaults"),
        (dict(defaults={"samples": "x"}), "defaults.samples"),
        (dict(defaults={"samples": 2.5}), "defaults.samples"),
        (dict(defaults={"obstacle_range": 3}), "defaults.obstacle_range"),
        (dict(defaults={"obstacle_range": [1]}), "defaults.obstacle_range"),
        (dict(defaults={"obstacle_range": [5, 2]}), "defaults.obstacle_range[1]"),
    ],
)
def test_scene_file_query_and_defaults_are_typed(tmp_path, changes, field):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_scene_doc(**changes)))
    with pytest.raises(SceneError) as e:
        mp.scenes.from_file(str(path))
    assert e.value.field == field, str(e.value)


def _plane():
    s = mp.Scene([0, 0], [10, 10], planar=True)
    s.add_box("b", [2, 2, 1], mp.pose([5, 5, 0]))
    return s


def test_meshes_shapes_and_poses_are_checked_when_added():
    s = _plane()
    with pytest.raises(SceneError) as e:
        s.add_mesh("m", (np.zeros(9), np.array([0, 1, 2])))
    assert e.value.field == "obstacle 'm'.mesh.vertices"
    with pytest.raises(SceneError) as e:
        s.add_mesh("m", (np.eye(3), np.array([0, 1, 2])))
    assert e.value.field == "obstacle 'm'.mesh.faces"
    with pytest.raises(SceneError, match="whole numbers"):
        s.add_mesh("m", (np.eye(3), np.array([[0, 1, 2.5]])))
    with pytest.raises(SceneError, match="vertex indices in"):
        s.add_mesh("m", (np.eye(3), np.array([[0, 1, 2**40]])))
    s.add_mesh("ok", (np.eye(3), np.array([[0.0, 1.0, 2.0]])))  # whole floats are indices
    r = mp.Robot("r", "planar", [mp.Link("a", [mp.Placed(mp.Mesh(np.eye(3), np.array([[0, 1, 7]])))])])
    with pytest.raises(RobotError) as e:
        r.core()
    assert e.value.field == "link 'a'.mesh.faces[0]"
    with pytest.raises(SceneError) as e:
        s.add_shape("x", 42)
    assert e.value.field == "obstacle 'x'.shape"
    p = np.eye(4)
    p[3, 0] = 5
    with pytest.raises(SceneError, match=r"last row"):
        s.add_box("c", [1, 1, 1], p)
    with pytest.raises(RobotError, match=r"last row"):
        mp.Robot("r", "planar", [mp.Link("a", [mp.Placed(mp.Box((1, 1, 1)))])], base_pose=p)


def test_moving_bodies_are_checked():
    s = _plane()
    r = mp.Robot.planar_box([0.5, 0.5, 0.5])
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(s, [mp.MovingBody("o", "notarobot", [[1, 8, 0]], [0])])
    assert e.value.field == "obstacle 'o'.robot"
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(s, [mp.MovingBody("o", r, np.zeros((2, 3, 1)), [0, 1])])
    assert e.value.field == "obstacle 'o'.waypoints"
    rm = mp.Roadmap.build(s, r, samples=200, seed=1)
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles.random(rm, 1, body="notarobot")
    assert e.value.field == "body"


@pytest.mark.parametrize(
    "pairs, field",
    [
        ([(0, -1)], "ignore_pairs[0][1]"),
        ([("a", "b")], "ignore_pairs[0][0]"),
        ([(0, 7)], "ignore_pairs[0][1]"),
        ([(0,)], "ignore_pairs[0]"),
    ],
)
def test_robot_ignore_pairs_are_link_indices_in_range(pairs, field):
    links = [mp.Link("a", [mp.Placed(mp.Box((1, 1, 1)))]), mp.Link("b", [mp.Placed(mp.Box((1, 1, 1)))])]
    with pytest.raises(RobotError) as e:
        mp.Robot("x", "planar", links, ignore_pairs=pairs)
    assert e.value.field == field, str(e.value)
    assert mp.Robot("x", "planar", links, ignore_pairs=[(0, 1)]).ignore_pairs == [(0, 1)]


def test_spherized_arguments_and_nan_link_poses_are_typed():
    r = mp.Robot.planar_box([0.5, 0.5, 0.5])
    with pytest.raises(RobotError) as e:
        r.spherized("a")
    assert e.value.field == "tolerance"
    with pytest.raises(RobotError) as e:
        r.spherized(0.01, max_spheres=-1)
    assert e.value.field == "max_spheres"
    with pytest.raises(QueryError) as e:
        r.link_poses([np.nan, 0, 0])
    assert e.value.field == "q"


URDF_OK = (
    '<?xml version="1.0"?><robot name="r"><link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>'
    '<link name="b"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link><joint name="j" type="revolute">'
    '<parent link="a"/><child link="b"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


def test_urdf_files_are_parsed_strictly(tmp_path):
    ok = tmp_path / "ok.urdf"
    ok.write_text(URDF_OK)
    assert mp.Robot.from_urdf(str(ok)).dof == 1
    bad = tmp_path / "truncated.urdf"
    bad.write_text(URDF_OK[:120])
    with pytest.raises(RobotError, match="malformed XML"):
        mp.Robot.from_urdf(str(bad))
    xacro = tmp_path / "x.urdf"
    xacro.write_text(
        '<?xml version="1.0"?><robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="foo.xacro"/>'
        '<link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link></robot>'
    )
    with pytest.raises(RobotError, match="run xacro"):
        mp.Robot.from_urdf(str(xacro))
    xacro.write_text(URDF_OK.replace('<link name="a">', '<xacro:property name="x" value="1"/><link name="a">'))
    with pytest.raises(RobotError, match="run xacro"):
        mp.Robot.from_urdf(str(xacro))
    xacro.write_text(URDF_OK.replace('size="0.1 0.1 0.1"', 'size="${x} 1 1"', 1))
    with pytest.raises(RobotError, match="run xacro"):
        mp.Robot.from_urdf(str(xacro))
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    scaled = tmp_path / "scaled.urdf"
    scaled.write_text(URDF_OK.replace('<box size="0.1 0.1 0.1"/>', '<mesh filename="tri.obj" scale="1 2"/>', 1))
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(str(scaled))
    assert e.value.field == "urdf link 'a'.mesh.scale"


@pytest.fixture(scope="module")
def plane_result():
    s = _plane()
    rm = mp.Roadmap.build(s, mp.Robot.planar_box([0.5, 0.5, 0.5]), samples=300, seed=1)
    res = mp.RecoveryPlanner(rm, [1, 1, 0], [9, 9, 0]).plan(mp.MovingObstacles(s, []), "t2")
    assert res.success
    return rm, res


def test_query_arguments_are_typed(plane_result):
    rm, _ = plane_result
    with pytest.raises(ConfigError) as e:
        rm.diverse_paths([1, 1, 0], [9, 9, 0], k=3, ranking=3)
    assert e.value.field == "ranking"
    with pytest.raises(ConfigError) as e:
        mp.RecoveryPlanner(rm, [1, 1, 0], [9, 9, 0], ranking=3)
    assert e.value.field == "ranking"
    with pytest.raises(ConfigError) as e:
        rm.diverse_paths([1, 1, 0], [9, 9, 0], k=3, min_classes=2**64)
    assert e.value.field == "min_classes"
    assert rm.diverse_paths([1, 1, 0], [9, 9, 0], k=3, min_classes=2**64 - 1), "the core's largest count is accepted"
    with pytest.raises(QueryError, match="sequence of numbers") as e:
        rm.query(None, [9, 9, 0])
    assert e.value.field == "start"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(max_frames=0), "max_frames"),
        (dict(max_frames=-5), "max_frames"),
        (dict(fps=1e-300, frames=3), "fps"),
        (dict(fps=1e9, frames=3), "fps"),
        (dict(frames=10**9), "frames"),
        (dict(frames=5000), "frames"),  # a 5.7 GiB GIF: refused before rendering
    ],
)
def test_animation_options_are_bounded(plane_result, tmp_path, kwargs, field):
    from morseplan import animate

    _, res = plane_result
    with pytest.raises(ConfigError) as e:
        res.animate(str(tmp_path / "a.gif"), **kwargs)
    assert e.value.field == field, str(e.value)
    assert animate.MAX_FRAMES == 100_000
    assert not list(tmp_path.iterdir())


def test_path_arguments_must_be_paths(plane_result):
    rm, res = plane_result
    for call, cls, field in (
        (lambda: rm.save(5), ConfigError, "path"),
        (lambda: res.to_json(None), ConfigError, "path"),
        (lambda: res.animate(5), ConfigError, "path"),
        (lambda: res.write_trace(b"x.json"), ConfigError, "path"),
        (lambda: mp.Robot.from_urdf(5), RobotError, "urdf"),
        (lambda: mp.Robot.from_urdf("x.urdf", srdf=5), RobotError, "srdf"),
        (lambda: mp.Scene.from_pmpl(None), SceneError, "env"),
    ):
        with pytest.raises(cls) as e:
            call()
        assert e.value.field == field, str(e.value)


def test_outputs_never_replace_a_fifo(plane_result, tmp_path):
    import stat

    rm, res = plane_result
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    for write in (res.to_json, res.write_trace, rm.save):
        with pytest.raises(OutputError, match="regular file") as e:
            write(str(fifo))
        assert e.value.value == str(fifo)
        assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO is still there"
    gif = tmp_path / "out.gif"
    os.mkfifo(gif)
    import morseplan.animate as animate_mod

    def no_render(*a, **k):
        raise AssertionError("rendered before the output was checked")

    with pytest.MonkeyPatch.context() as m:
        m.setattr(animate_mod, "render", no_render)
        with pytest.raises(OutputError, match="FIFO"):
            res.animate(str(gif))
    assert stat.S_ISFIFO(os.stat(gif).st_mode)
    link = tmp_path / "link.json"
    link.symlink_to(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        res.to_json(str(link))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "out.fifo", "out.gif"]


def test_cli_refuses_special_outputs_before_the_work(tmp_path, capsys):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    code, err = _cli(["run", "house", "--samples", "5", "--json", str(fifo)], capsys)
    assert code == 3 and "regular file" in err and err.count("\n") == 1, err
    code, err = _cli(["build", "house", "--samples", "5", "--out", str(fifo)], capsys)
    assert code == 3 and "regular file" in err, err


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--obstacles", "2", "--obstacle-speed", "0"], "--obstacle-speed"),
        (["--trace", "t.json", "--trace-stride", "0"], "--trace-stride"),
        (["--animate", "a.gif", "--frames", "0"], "--frames"),
        (["--animate", "a.gif", "--fps", "0"], "--fps"),
        (["--speed", "0"], "--speed"),
    ],
)
def test_cli_options_fail_before_the_work(tmp_path, capsys, monkeypatch, extra, flag):
    monkeypatch.chdir(tmp_path)

    def no_build(*a, **k):
        raise AssertionError("the roadmap was built before the options were checked")

    monkeypatch.setattr(cli, "build_roadmap", no_build)
    code, err = _cli(["run", "house", "--samples", "300"] + extra, capsys)
    assert code == 2 and f"{flag} = 0" in err, err
    assert not list(tmp_path.iterdir())


def test_cli_broken_pipe_is_quiet(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(mp.__file__)))
    proc = subprocess.Popen([sys.executable, "-m", "morseplan", "run", "house", "--samples", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader goes away at once (`| head -0`)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == cli.EXIT_BROKEN_PIPE
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_repeated_link_or_joint_names_are_refused():
    """Mimic joints and SRDF pairs name links and joints: a repeated name was accepted and
    silently meant whichever came first."""
    from morseplan.errors import RobotError
    from morseplan.robot import Joint, Link

    body = [mp.Placed(mp.Box((0.1, 0.1, 0.1)))]
    links = [Link("base", body), Link("arm", body), Link("arm", body)]
    joints = [Joint("j", 0, 1, "revolute", lower=-1, upper=1), Joint("k", 1, 2, "revolute", lower=-1, upper=1)]
    with pytest.raises(RobotError, match="two links have this name"):
        mp.Robot("r", "fixed", links, joints).core()
    links[2] = Link("hand", body)
    joints[1] = Joint("j", 1, 2, "revolute", lower=-1, upper=1)
    with pytest.raises(RobotError, match="two joints have this name"):
        mp.Robot("r", "fixed", links, joints).core()


def test_urdf_package_uris_resolve_to_the_package_folder(tmp_path):
    """package://PKG/REST means REST under package PKG's folder (ROS): with the URDF in
    PKG/urdf/ and meshes in PKG/meshes/ (the usual layout; example-robot-data's Panda), the mesh
    was looked for in PKG/urdf/meshes/ and not found."""
    import trimesh

    pkg = tmp_path / "share" / "my_robot"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(pkg / "meshes" / "link.stl")
    (pkg / "urdf" / "r.urdf").write_text('<robot name="r"><link name="base"><collision><geometry><mesh filename="package://my_robot/meshes/link.stl"/></geometry></collision></link></robot>')
    robot = mp.Robot.from_urdf(pkg / "urdf" / "r.urdf")
    assert len(robot.links) == 1 and robot.links[0].geometry
    (pkg / "urdf" / "bad.urdf").write_text('<robot name="r"><link name="base"><collision><geometry><mesh filename="package://other_pkg/meshes/missing.stl"/></geometry></collision></link></robot>')
    from morseplan.errors import RobotError

    with pytest.raises(RobotError, match="package 'other_pkg' not found"):
        mp.Robot.from_urdf(pkg / "urdf" / "bad.urdf")
