"""Arguments at the public entry points (a hostile round of 2026-12-23, each finding with the
test that reproduces it): relative files of a scene file's moving bodies, JSON beyond the
parser's limits, malformed `ignore_pairs`, objects of the wrong type where a scene, robot,
roadmap or bounds is expected, strings and booleans where numbers are, and a start time that
no plan can span named as what it is."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import morseplan as mp
from morseplan.errors import ConfigError, ObstacleError, QueryError, RobotError, SceneError

CUBE_URDF = """<?xml version="1.0"?>
<robot name="cubebot">
  <link name="base"/>
  <link name="slider"><collision><geometry><box size="2 2 2"/></geometry></collision></link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="slider"/><axis xyz="1 0 0"/><limit lower="-20" upper="20" velocity="1"/></joint>
</robot>
"""


def _scene_file(folder, **extra) -> str:
    doc = {
        "format": "morseplan.scene/1",
        "name": "relative",
        "planar": True,
        "bounds": {"lower": [-30, -30, -1], "upper": [30, 30, 1]},
        "robot": {"kind": "planar_box", "size": [2, 2, 1]},
        "query": {"start": [-20, -20, 0], "goal": [20, 20, 0]},
        "defaults": {"samples": 300, "obstacle_range": [1, 2]},
        "obstacles": [{"name": "w", "shape": "box", "size": [2, 30, 2], "xyz": [0, 0, 0]}],
        **extra,
    }
    path = os.path.join(folder, "scene.json")
    with open(path, "w") as fh:
        json.dump(doc, fh)
    return path


def test_a_moving_bodys_relative_file_is_read_from_the_scene_files_folder(tmp_path, monkeypatch):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "cube.urdf").write_text(CUBE_URDF)
    path = _scene_file(str(tmp_path), moving_obstacles={"kind": "urdf", "file": "robots/cube.urdf"})
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    b = mp.scenes.from_file(path)
    assert b.obstacle_robot is not None and b.obstacle_robot.name == "cubebot"


def test_json_beyond_the_parsers_limits_is_a_scene_error(tmp_path):
    path = tmp_path / "big.json"
    path.write_text('{"format": "morseplan.scene/1", "name": ' + "9" * 5000 + "}")
    with pytest.raises(SceneError, match="malformed JSON"):
        mp.scenes.from_file(str(path))


@pytest.mark.parametrize("bad, field", [([("link_a",)], "ignore_pairs[0]"), ("ab", "ignore_pairs"), ([("a", "b", "c")], "ignore_pairs[0]"), ([(1, 2)], "ignore_pairs[0]"), (5, "ignore_pairs")])
def test_malformed_ignore_pairs_name_the_entry(bad, field):
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(mp.robots.data_file("arm.urdf"), ignore_pairs=bad)
    assert e.value.field == field


@pytest.fixture(scope="module")
def small():
    house = mp.scenes.load("house")
    return house, mp.Roadmap.build(house.scene, house.robot, samples=200, seed=1)


def test_objects_of_the_wrong_type_are_typed_errors(small, tmp_path):
    house, rm = small
    saved = str(tmp_path / "r.mprm")
    rm.save(saved)
    body = mp.MovingBody("a", house.robot, [[0, 0, 0], [10, 0, 0]], [0, 1])
    cases = [
        (lambda: mp.MovingObstacles(None, [body]), ObstacleError, "scene"),
        (lambda: mp.Roadmap.load(saved, None, house.robot), SceneError, "scene"),
        (lambda: mp.Roadmap.load(saved, house.scene, None), RobotError, "robot"),
        (lambda: mp.Roadmap.build(None, house.robot, samples=10), SceneError, "scene"),
        (lambda: mp.Roadmap.build(house.scene, "boxy", samples=10), RobotError, "robot"),
        (lambda: mp.MovingObstacles.random(rm, 2, bounds=5), ObstacleError, "bounds"),
        (lambda: mp.MovingObstacles.random(None, 2), ObstacleError, "roadmap"),
    ]
    for call, cls, field in cases:
        with pytest.raises(cls) as e:
            call()
        assert e.value.field == field


@pytest.mark.parametrize("weights", [["1", "2", "3"], [True, 1, 1]])
def test_weights_are_real_numbers_only(small, weights):
    house, _ = small
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(house.scene, house.robot, samples=10, weights=weights)
    assert e.value.field == "weights"


@pytest.mark.parametrize("t", ["1", ["1"], [True], True, None])
def test_path_times_are_real_numbers_only(small, t):
    house, rm = small
    p = mp.RecoveryPlanner(rm, house.start, house.goal).plan(mp.MovingObstacles(house.scene, []))
    assert p.success
    with pytest.raises(QueryError) as e:
        p.path.at(t)
    assert e.value.field == "t"
    assert np.allclose(p.path.at([p.path.times[0]])[0], p.path.configs[:1])


def test_a_start_time_no_plan_can_span_is_blamed_on_t0(small):
    house, rm = small
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 2, seed=1, avoid=house.start)
    with pytest.raises(ConfigError) as e:
        planner.online(obstacles, t0=1e300)
    assert e.value.field == "t0" and "1e+300" in str(e.value)


def test_start_times_count_from_t0_and_are_blamed_only_when_they_are_the_cause(small):
    house, rm = small
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 2, seed=1, avoid=house.start)
    # An epoch-stamped start time (a tracker's clock): the plan spans seconds, not 1.7e9 s.
    epoch = 1.7e9
    op = planner.online(obstacles, t0=epoch)
    assert op.first.success and op.first.path.times[0] == pytest.approx(epoch)
    for t0, speed in [(1.0, 1e-310), (5.0, 1e8), (-1.0, 1e-310)]:
        with pytest.raises(ConfigError) as e:
            planner.online(obstacles, t0=t0, speed=speed)
        assert e.value.field == "speed", (t0, speed, str(e.value))


def test_a_bad_ignore_pair_is_blamed_on_ignore_pairs_with_an_srdf_given():
    for pairs in ([["link0", "nope"]], (p for p in [("link0", "nope")])):
        with pytest.raises(RobotError) as e:
            mp.Robot.from_urdf(mp.robots.data_file("arm.urdf"), srdf=mp.robots.data_file("arm.srdf"), ignore_pairs=pairs)
        assert e.value.field == "ignore_pairs"


def test_the_command_line_never_writes_over_a_file_its_scene_reads(tmp_path, capsys):
    from morseplan import cli

    cube = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
    cube += "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n"
    (tmp_path / "block.obj").write_text(cube)
    path = _scene_file(str(tmp_path))
    doc = json.loads(open(path).read())
    doc["obstacles"] = [{"name": "block", "shape": "mesh", "file": "block.obj", "xyz": [0, 0, 0]}]
    open(path, "w").write(json.dumps(doc))
    for flag in ("--json", "--trace"):
        assert cli.main(["run", path, "--samples", "50", flag, str(tmp_path / "block.obj")]) == 2
        assert "is an input of this run" in capsys.readouterr().err
        assert (tmp_path / "block.obj").read_text() == cube
    assert cli.main(["build", path, "--samples", "50", "--out", str(tmp_path / "block.obj")]) == 2
    assert (tmp_path / "block.obj").read_text() == cube


def test_the_command_lines_acceleration_says_the_cores_reason():
    import argparse

    from morseplan import cli

    for value, words in [("0", "must be > 0"), ("inf", "at least one DOF"), ("1,2", "one per DOF (3)"), ("x", "comma-separated numbers")]:
        with pytest.raises(ConfigError) as e:
            cli._acceleration_arg(argparse.Namespace(acceleration=value), 3)
        assert e.value.field == "--acceleration" and words in str(e.value), str(e.value)


def test_hand_edited_traces_are_typed_errors(small, tmp_path):
    from morseplan.viewer import load_trace

    house, rm = small
    r = mp.RecoveryPlanner(rm, house.start, house.goal).plan(mp.MovingObstacles.random(rm, 2, seed=1, avoid=house.start))
    good = tmp_path / "trace.json"
    r.write_trace(str(good), stride=50)
    base = json.loads(good.read_text())
    edits = [
        lambda d: d["frames"][0].__setitem__("t", "abc"),
        lambda d: d["frames"][0].__setitem__("t", None),
        lambda d: d.__setitem__("events", [{"kind": "wait"}]),
        lambda d: d.__setitem__("bounds", {"lower": [0]}),
        lambda d: d.__setitem__("paths", [1]),
        lambda d: d.__setitem__("bodies", 5),
    ]
    for k, edit in enumerate(edits):
        d = json.loads(json.dumps(base))
        edit(d)
        bad = tmp_path / f"edited{k}.json"
        bad.write_text(json.dumps(d))
        with pytest.raises(ConfigError) as e:
            load_trace(str(bad))
        assert e.value.field == "trace file"
    (tmp_path / "big.json").write_text('{"format": ' + "9" * 5000 + "}")
    with pytest.raises(ConfigError):
        load_trace(str(tmp_path / "big.json"))
    load_trace(str(good))


def test_constant_velocity_names_the_argument_at_fault(small):
    _, rm = small
    obstacles = mp.MovingObstacles.random(rm, 2, seed=1)
    now = [np.asarray(c) for c in obstacles.configs_at(0.5)]
    before = [c - 0.01 for c in now]
    for kw, field in [({"horizon": 1e-300}, "horizon"), ({"dt": 5e-324}, "dt")]:
        args = {"dt": 0.1, "horizon": 2.0, **kw}
        with pytest.raises(ObstacleError) as e:
            obstacles.constant_velocity(0.5, now, before, **args)
        assert e.value.field == field, str(e.value)
    assert len(obstacles.constant_velocity(0.5, now, before, 0.1, 2.0)) == 2


# A third hostile round (2026-12-24), after the core took over the value checks.


def test_a_body_segment_too_long_to_check_is_refused_not_planned_forever(small):
    """A waypoint at 1e20 made every check near the body bisect without end (a hang that
    Ctrl-C could not stop); it is refused like a roadmap edge beyond max_steps_per_edge."""
    s, rm = small
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(s.scene, [mp.MovingBody("far", s.robot, [[0, -60, 0], [1e20, -60, 0]], [0, 10])])
    assert e.value.field == "obstacle 'far'.waypoints[1]"
    still = mp.MovingObstacles.random(rm, 1, seed=1)
    with pytest.raises(ObstacleError) as e:
        still.constant_velocity(0.0, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], 0.1, horizon=1e9)
    assert e.value.field == "horizon"


def test_bodies_of_the_wrong_type_are_typed_errors(small):
    s, _ = small
    for bodies, field in ((None, "bodies"), (3, "bodies"), ("ab", "bodies"), ([None], "bodies[0]"), ([3], "bodies[0]")):
        with pytest.raises(ObstacleError) as e:
            mp.MovingObstacles(s.scene, bodies)
        assert e.value.field == field


def test_numbers_are_not_read_from_strings_or_numpy_booleans(small):
    s, rm = small
    planner = mp.RecoveryPlanner(rm, s.start, s.goal, k=2)
    obstacles = mp.MovingObstacles.random(rm, 1, seed=1)
    for kwargs in ({"speed": "3"}, {"horizon": b"3"}, {"improve_effort": np.True_}):
        with pytest.raises(ConfigError) as e:
            planner.plan(obstacles, **kwargs)
        assert e.value.field == next(iter(kwargs)) and e.value.value is next(iter(kwargs.values()))
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles.random(rm, 1, seed=1, body=0)
    assert e.value.field == "body", "a falsy body is not taken for 'none given'"


def test_an_executions_speed_is_judged_when_it_is_made(small):
    s, rm = small
    planner = mp.RecoveryPlanner(rm, s.start, s.goal, k=2)
    obstacles = mp.MovingObstacles.random(rm, 1, seed=1)
    with pytest.raises(ConfigError) as e:
        mp.Execution(planner, obstacles, speed=1e300)
    assert e.value.field == "speed" and e.value.value == 1e300


def test_entries_of_sequences_carry_the_value_given(small):
    s, rm = small
    planner = mp.RecoveryPlanner(rm, s.start, s.goal, k=2)
    with pytest.raises(ConfigError) as e:
        planner.plan(mp.MovingObstacles.random(rm, 1, seed=1), acceleration=[1.0, -1.0, 1.0])
    assert e.value.field == "acceleration[1]" and e.value.value == -1.0
    with pytest.raises(QueryError) as e:
        rm.query([float("nan"), 0.0, 0.0], s.goal)
    assert e.value.field == "start[0]" and np.isnan(e.value.value)
    with pytest.raises(QueryError) as e:
        rm.query([1e300, 0.0, 0.0], s.goal)
    assert len(str(e.value)) < 120, str(e.value)


def test_an_online_update_says_the_goal_is_held_as_a_plan_does(small):
    s, rm = small
    planner = mp.RecoveryPlanner(rm, s.start, s.goal, k=2)
    sitter = mp.MovingObstacles(s.scene, [mp.MovingBody("sitter", s.robot, [list(s.goal)], [0.0])])
    planned = planner.plan(sitter)
    online = planner.online(mp.MovingObstacles(s.scene, []))
    updated = online.update(0.5, None, sitter)
    for r in (planned, updated):
        assert not r.success and r.failure["cause"] == "goal_blocked" and r.failure["body"] == "sitter"


def test_a_tiny_metric_weight_does_not_stall_the_obstacle_sampling():
    """A weight of 1e-20 on the planar robot's angle made each UOBPRM segment span 1e20
    radians, and the walk along it never ended; the segment now stops at the space's reach in
    each DOF (in a subprocess, so that a regression fails instead of hanging the suite)."""
    import subprocess
    import sys

    code = "import morseplan as mp; s = mp.scenes.load('house'); rm = mp.Roadmap.build(s.scene, s.robot, samples=60, seed=1, weights=[1, 1, 1e-20]); print(rm.num_vertices)"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (os.path.dirname(os.path.dirname(mp.__file__)), os.environ.get("PYTHONPATH", "")) if p))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0 and int(out.stdout.strip()) > 0, out.stderr
