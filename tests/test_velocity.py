"""Joint velocity limits (issue #20 item 4): every timed result keeps each joint within its URDF
``<limit velocity>`` (times ``velocity_scale``) by default, waits and re-recoveries included.

The limits are re-checked here with plain numpy on the returned waypoints and times, not with
morseplan's own metrics; the same plans with ``timing="uniform"`` and a large speed break them
(so the check can fail)."""

from __future__ import annotations

import dataclasses
import json
import math
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import morseplan as mp
from morseplan import cli
from morseplan.timing import choose_speed

#: The issue's robot: three revolute links in the plane z = 0.2, the short wrist limited to
#: 3 rad/s (at the paper's speed 1.0 it turns at ~4.4 rad/s).
URDF = textwrap.dedent(
    """\
    <robot name="three_link">
      <link name="base"><collision><geometry><cylinder radius="0.1" length="0.2"/></geometry></collision></link>
      <link name="upper"><collision><origin xyz="0.4 0 0"/><geometry><box size="0.8 0.1 0.1"/></geometry></collision></link>
      <link name="fore"><collision><origin xyz="0.3 0 0"/><geometry><box size="0.6 0.1 0.1"/></geometry></collision></link>
      <link name="hand"><collision><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.08 0.08"/></geometry></collision></link>
      <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" velocity="2.0" effort="1"/></joint>
      <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.8 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-2.5" upper="2.5" velocity="2.5" effort="1"/></joint>
      <joint name="wrist" type="revolute"><parent link="fore"/><child link="hand"/><origin xyz="0.6 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-2.5" upper="2.5" velocity="3.0" effort="1"/></joint>
    </robot>
    """
)
LIMITS = np.array([2.0, 2.5, 3.0])
START, GOAL = [-0.3, 0.2, -1.0], [1.6, -0.5, 1.5]
CUBE = mp.Robot.free_box((0.25, 0.25, 0.25))
SCENE_FILE = {
    "format": "morseplan.scene/1",
    "name": "three-link",
    "planar": False,
    "bounds": {"lower": [-2, -2, -1], "upper": [2, 2, 1]},
    "robot": {"kind": "urdf", "file": "three_link.urdf"},
    "query": {"start": START, "goal": GOAL},
    "defaults": {"samples": 400, "obstacle_range": [0, 4]},
    "moving_obstacles": {"kind": "free_box", "name": "cube", "size": [0.2, 0.2, 0.2], "bounds": {"lower": [-1.8, -1.8, 0.2], "upper": [1.8, 1.8, 0.2]}},
    "obstacles": [{"name": "post", "shape": "box", "size": [0.3, 0.3, 2.0], "xyz": [0.9, 0.6, 0.0]}],
}


def scene() -> mp.Scene:
    s = mp.Scene((-2, -2, -1), (2, 2, 1))
    s.add_box("post", (0.3, 0.3, 2.0), mp.pose((0.9, 0.6, 0.0)))
    return s


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    path = tmp_path_factory.mktemp("velocity") / "three_link.urdf"
    path.write_text(URDF)
    return mp.Robot.from_urdf(path)


@pytest.fixture(scope="module")
def problem(arm):
    rm = mp.Roadmap.build(scene(), arm, samples=400, seed=1)
    return rm, mp.RecoveryPlanner(rm, START, GOAL)


def obstacles(sc: mp.Scene) -> mp.MovingObstacles:
    """A cube parked for 3 s on the free path's middle (the robot deflects or waits for it),
    then lifted away, and a cube crossing the workspace once."""
    keeper = [0.88, 0.19, 0.2, 0, 0, 0]
    away = [0.88, 0.19, 0.9, 0, 0, 0]
    a = mp.MovingBody("keeper", CUBE, np.array([keeper, keeper, away]), np.array([0.0, 3.0, 5.0]), repeat="hold")
    b = mp.MovingBody("crosser", CUBE, np.array([[-1.8, 1.0, 0.2, 0, 0, 0], [1.8, 1.0, 0.2, 0, 0, 0]]), np.array([0.0, 8.0]), repeat="hold")
    return mp.MovingObstacles(sc, [a, b])


def joint_speeds(configs, times, departures) -> np.ndarray:
    """Independently of morseplan: per move between consecutive timed waypoints (waits as
    repeated waypoints), |dq_i| / dt (revolute joints: plain differences). A move that takes
    no time must not move."""
    q, t, d = np.asarray(configs, float), np.asarray(times, float), np.asarray(departures, float)
    qs, ts = [], []
    for k in range(len(q)):
        qs += [q[k], q[k]]
        ts += [t[k], d[k]]
    qs, ts = np.asarray(qs), np.asarray(ts)
    dq, dt = np.abs(np.diff(qs, axis=0)), np.diff(ts)
    assert (dt >= 0).all(), "times never decrease"
    assert (dq[dt == 0] == 0).all(), "no motion in zero time"
    return dq[dt > 0] / dt[dt > 0][:, None]


def assert_within(result, limits, scale: float = 1.0) -> np.ndarray:
    assert result.success, result.reason
    p = result.path
    v = joint_speeds(p.configs, p.times, p.departures)
    assert len(v), "the robot moves"
    assert (v <= limits * scale * (1 + 1e-9)).all(), (v.max(axis=0), limits * scale)
    return v


# ----------------------------------------------------------------------------- the reader


def test_urdf_velocity_limits_are_read_per_dof(arm):
    assert arm.dof_names == ["shoulder", "elbow", "wrist"]
    assert np.array_equal(arm.velocity_limits, LIMITS)
    assert [j.velocity for j in arm.joints] == [2.0, 2.5, 3.0]


def test_missing_or_zero_velocity_means_no_limit_and_a_mimic_limits_its_leader(tmp_path):
    urdf = textwrap.dedent(
        """\
        <robot name="grip">
          <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tool"/>
          <joint name="j0" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
          <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="0"/></joint>
          <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" velocity="0.5"/></joint>
          <joint name="j3" type="prismatic"><parent link="c"/><child link="tool"/><axis xyz="1 0 0"/><limit lower="-0.08" upper="0" velocity="0.2"/>
            <mimic joint="j2" multiplier="-2"/></joint>
        </robot>
        """
    )
    path = tmp_path / "grip.urdf"
    path.write_text(urdf)
    r = mp.Robot.from_urdf(path)
    assert r.dof_names == ["j0", "j1", "j2"]
    # j0: no velocity attribute; j1: velocity 0 (both "no limit"); j2: 0.5 but its mimic at
    # multiplier -2 may move at 0.2 only, so j2 at 0.1.
    assert r.velocity_limits.tolist() == [math.inf, math.inf, pytest.approx(0.1)]


def test_robots_built_in_code_have_limits_only_where_given():
    assert np.isinf(mp.Robot.planar_box((1, 1, 1)).velocity_limits).all()
    assert np.isinf(mp.Robot.free_chain().velocity_limits).all()
    chain = mp.Robot.free_chain(links=2)
    limited = mp.Robot("c", "free", chain.links, [dataclasses.replace(chain.joints[0], velocity=1.5)])
    assert limited.velocity_limits.tolist() == [math.inf] * 6 + [1.5]
    for bad in (0.0, -1.0, float("nan"), "fast", True):
        with pytest.raises(mp.RobotError, match="velocity"):
            mp.Robot("c", "free", chain.links, [dataclasses.replace(chain.joints[0], velocity=bad)])


# ----------------------------------------------------------------------------- the speed rule


def test_the_limit_speed_is_the_smallest_weighted_limit(problem):
    rm, planner = problem
    w = np.asarray(rm.space["weights"])
    s_lim = float((w * LIMITS).min())
    r = planner.plan(mp.MovingObstacles(rm.scene, []), "t2")
    m = r.metrics
    assert r.speed == m["speed"] == pytest.approx(s_lim) and s_lim < 1.0
    assert m["timing"] == "limits" and m["speed_limited_by"] == "wrist" and m["speed_requested"] is None
    assert m["velocity_limits"] == LIMITS.tolist() and m["velocity_scale"] == 1.0
    # The uniform rule keeps the paper's default speed 1.0, and there the wrist is too fast
    # (the bug; on the path as planned, before smoothing shortens it).
    u = planner.plan(mp.MovingObstacles(rm.scene, []), "t2", timing="uniform", smooth=False)
    assert u.speed == 1.0 and u.metrics["speed_limited_by"] is None
    assert joint_speeds(u.path.configs, u.path.times, u.path.departures).max(axis=0)[2] > LIMITS[2]
    # A slower request is kept as it is.
    slow = planner.plan(mp.MovingObstacles(rm.scene, []), "t2", speed=0.1)
    assert slow.speed == 0.1 and slow.metrics["speed_limited_by"] is None and slow.metrics["speed_requested"] == 0.1


@pytest.mark.parametrize("planner_name", ["t2", "t1", "replan"])
@pytest.mark.parametrize("kwargs", [{}, {"wait": False}, {"speed": 10.0}, {"speed": 10.0, "wait": False}, {"velocity_scale": 0.8}])
def test_timed_plans_keep_every_joint_within_its_limit(problem, planner_name, kwargs):
    rm, planner = problem
    r = planner.plan(obstacles(rm.scene), planner_name, **kwargs)
    scale = kwargs.get("velocity_scale", 1.0)
    v = assert_within(r, LIMITS, scale)
    m = r.metrics
    assert m["speed_limited_by"] == "wrist" and m["speed_requested"] == kwargs.get("speed")
    # The metric agrees with the independent check, and the binding joint reaches its limit
    # on some single-joint-dominated motion at most.
    assert np.allclose(m["peak_joint_speed"], v.max(axis=0), rtol=1e-9)


def test_waiting_plans_keep_the_limits_and_a_uniform_fast_robot_breaks_them(problem):
    rm, planner = problem
    obs = obstacles(rm.scene)
    waited = [planner.plan(obs, p, speed=10.0) for p in ("t2", "t1", "replan")]
    assert any(r.path.waits for r in waited), "the parked cube makes some planner wait"
    for r in waited:
        assert_within(r, LIMITS)
    for p in ("t2", "t1", "replan"):
        fast = planner.plan(obs, p, speed=10.0, timing="uniform")
        assert fast.success and fast.speed == 10.0 and fast.metrics["timing"] == "uniform"
        v = joint_speeds(fast.path.configs, fast.path.times, fast.path.departures)
        assert (v > LIMITS).any(), "uniform timing at speed 10 exceeds the limits"
        assert np.allclose(fast.metrics["peak_joint_speed"], v.max(axis=0), rtol=1e-9)


def test_one_shot_plan_and_the_result_json(problem, tmp_path):
    rm, _ = problem
    r = mp.plan(rm, START, GOAL, obstacles(rm.scene), speed=5.0, velocity_scale=0.5)
    assert_within(r, LIMITS, 0.5)
    r.to_json(tmp_path / "r.json")
    d = json.loads((tmp_path / "r.json").read_text())
    m = d["metrics"]
    assert d["speed"] == m["speed"] == pytest.approx(0.5 * float((np.asarray(rm.space["weights"]) * LIMITS).min()))
    assert m["speed_requested"] == 5.0 and m["timing"] == "limits" and m["speed_limited_by"] == "wrist" and m["velocity_scale"] == 0.5
    assert m["velocity_limits"] == LIMITS.tolist() and len(m["peak_joint_speed"]) == 3
    # Robots without limits: null limits, the default speed 1.0, uniform timing.
    house = mp.scenes.load("house")
    hrm = mp.Roadmap.build(house.scene, house.robot, samples=300, seed=1, topology=False)
    chosen = choose_speed(house.robot, hrm.space["weights"], None, 1.0, "uniform")
    assert chosen["speed"] == 1.0 and chosen["velocity_limits"] == [None, None, None]


def test_bad_timing_options_are_typed_errors(problem):
    rm, planner = problem
    none = mp.MovingObstacles(rm.scene, [])
    for bad in (0, 0.0, -0.5, 1.5, float("nan"), float("inf"), "0.5", True, None):
        with pytest.raises(mp.ConfigError, match="velocity_scale"):
            planner.plan(none, "t2", velocity_scale=bad)
    for bad in ("fast", "Limits", 3, ""):
        with pytest.raises(mp.ConfigError, match="timing"):
            planner.plan(none, "t2", timing=bad)
    with pytest.raises(mp.ConfigError, match="velocity_scale"):
        mp.Execution(planner, none, velocity_scale=2.0)
    with pytest.raises(mp.ConfigError, match="timing"):
        mp.Execution(planner, none, timing="exact")


def test_the_paper_experiments_time_uniformly_and_the_built_in_urdfs_have_limits():
    from morseplan import experiments

    for name in ("tabletop", "arm"):
        robot = mp.scenes.load(name).robot
        w = robot.core().default_weights()
        assert np.isfinite(robot.velocity_limits).any()
        assert choose_speed(robot, w, None, 1.0, "limits")["speed"] < 1.0
        assert choose_speed(robot, w, None, 1.0, "uniform")["speed"] == 1.0
    import inspect

    assert 'timing="uniform"' in inspect.getsource(experiments.run_job)


# ----------------------------------------------------------------------------- hypothesis


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(
    limits=st.lists(st.one_of(st.none(), st.floats(0.05, 20.0)), min_size=3, max_size=3),
    scale=st.floats(0.05, 1.0),
    speed=st.one_of(st.none(), st.floats(0.05, 50.0)),
    wait=st.booleans(),
)
def test_random_limits_and_scales_always_hold(arm, limits, scale, speed, wait):
    joints = [dataclasses.replace(j, velocity=v) for j, v in zip(arm.joints, limits)]
    robot = mp.Robot("three_link", "fixed", arm.links, joints)
    rm = mp.Roadmap.build(scene(), robot, samples=300, seed=2)
    r = mp.RecoveryPlanner(rm, START, GOAL, k=3).plan(obstacles(rm.scene), "t2", speed=speed, velocity_scale=scale, wait=wait, max_expansions=5000)
    lim = np.array([math.inf if v is None else v for v in limits])
    m = r.metrics
    if all(v is None for v in limits):
        assert m["speed"] == (1.0 if speed is None else speed) and m["speed_limited_by"] is None
    else:
        assert m["speed"] <= float(np.nanmin(np.asarray(rm.space["weights"]) * lim)) * scale * (1 + 1e-12)
    if r.success:
        assert_within(r, lim, scale)


# ----------------------------------------------------------------------------- execution, CLI


@pytest.mark.parametrize("strategy", ["t2", "replan"])
def test_closed_loop_execution_keeps_the_limits_on_the_executed_motion(problem, strategy):
    rm, planner = problem
    obs = obstacles(rm.scene)
    run = mp.Execution(planner, obs, deviation=0.3, seed=3, strategy=strategy, speed=10.0).run()
    assert run.execution["arrived"], run.execution["reason"]
    assert run.execution["recoveries"], "the deviating cubes make the robot re-recover"
    p = run.path
    v = joint_speeds(p.configs, p.times, p.departures)
    assert (v <= LIMITS * (1 + 1e-9)).all(), v.max(axis=0)
    m = run.metrics
    assert m["speed_limited_by"] == "wrist" and m["speed_requested"] == 10.0 and run.speed == m["speed"]
    assert np.allclose(m["peak_joint_speed"], v.max(axis=0), rtol=1e-9)
    fast = mp.Execution(planner, obs, deviation=0.3, seed=3, strategy=strategy, speed=10.0, timing="uniform").run()
    fp = fast.path
    assert (joint_speeds(fp.configs, fp.times, fp.departures) > LIMITS).any()


def test_cli_run_reports_the_limited_speed(tmp_path, capsys):
    (tmp_path / "three_link.urdf").write_text(URDF)
    (tmp_path / "three.json").write_text(json.dumps(SCENE_FILE))
    out = tmp_path / "r.json"
    code = cli.main(["run", str(tmp_path / "three.json"), "--obstacles", "2", "--speed", "10", "--json", str(out)])
    assert code in (0, 1)
    assert "limited by joint wrist" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["metrics"]["speed_requested"] == 10.0 and d["metrics"]["speed_limited_by"] == "wrist" and d["speed"] < 1.0
    if d["success"]:
        v = joint_speeds(d["path"]["configs"], d["path"]["times"], d["path"]["departures"])
        assert (v <= LIMITS * (1 + 1e-9)).all()
    code = cli.main(["run", str(tmp_path / "three.json"), "--obstacles", "2", "--speed", "10", "--timing", "uniform", "--json", str(out)])
    assert json.loads(out.read_text())["speed"] == 10.0
    assert cli.main(["run", str(tmp_path / "three.json"), "--velocity-scale", "0"]) == 2
    assert "--velocity-scale" in capsys.readouterr().err


def test_peak_joint_speed_takes_wrapping_angles_the_short_way_and_meets_the_bound(house):
    from morseplan.timing import peak_joint_speed

    # 3.1 -> -3.1 across the seam is 0.083 rad; a wait (repeated time) does not move.
    q = [[0.0, 3.1], [1.0, -3.1], [1.0, -3.1]]
    assert peak_joint_speed(q, [0.0, 1.0, 3.0], [0.0, 2.0, 3.0], ["linear", "angle-wrap"]) == pytest.approx([1.0, 2 * math.pi - 6.2])
    assert peak_joint_speed(q, [0.0, 0.0, 0.0], None, ["linear", "angle"])[0] == math.inf
    # The house robot's theta wraps: every DOF moves at most speed / w_i (the rule's bound).
    rm = mp.Roadmap.build(house.scene, house.robot, samples=500, seed=1)
    r = mp.RecoveryPlanner(rm, house.start, house.goal, k=3).plan(mp.MovingObstacles(rm.scene, []), "t2", speed=2.0)
    assert r.success and r.metrics["timing"] == "uniform" and r.speed == 2.0
    w = np.asarray(rm.space["weights"])
    assert "angle-wrap" in rm.space["kinds"]
    assert (np.asarray(r.metrics["peak_joint_speed"]) <= 2.0 / w * (1 + 1e-9)).all()
