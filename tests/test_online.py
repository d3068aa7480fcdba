"""The online planner (issue #21): every plan an update hands out is valid against the
predictions it answers (re-checked by tests/independent.py over the predictions' horizon),
a blocked plan is re-recovered from the robot's state, a robot off its plan is joined where it
is, the example's control loop runs and its executed motion keeps the velocity limits and the
static scene, runs are reproducible, and bad input is a typed error."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

import morseplan as mp
from independent import SpaceTimeChecker

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))
from online_tracker import simulate  # noqa: E402

#: A small house roadmap whose query, among 20 random bodies deviating by D = 0.3 and
#: predicted at constant velocity, makes the robot re-recover about ten times in 30 s.
SEED = 7
HORIZON = 2.0


@pytest.fixture(scope="module")
def problem(house):
    rm = mp.Roadmap.build(house.scene, house.robot, samples=1500, seed=SEED)
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 20, seed=SEED, body=house.obstacle_robot, avoid=house.start, bounds=house.obstacle_bounds)
    return rm, planner, obstacles


@pytest.fixture(scope="module")
def checker(house, problem):
    rm = problem[0]
    return SpaceTimeChecker(house.scene, house.robot, rm.space["weights"], rm.space["resolution"])


def within(path: mp.Path, t1: float):
    """The timed waypoints of `path` up to time t1 (configs, arrivals, departures)."""
    keep = path.times <= t1
    configs, arrive, depart = path.configs[keep], path.times[keep], np.minimum(path.departures[keep], t1)
    if arrive[-1] < t1 < path.times[-1] and depart[-1] < t1:
        configs = np.vstack([configs, path.at(t1)[0]])
        arrive, depart = np.append(arrive, t1), np.append(depart, t1)
    return configs, arrive, depart


def contacts(checker, r: mp.Result, t: float) -> int:
    """Colliding configurations of an update's plan among the predictions it answered, over
    the predictions' horizon (the planner ignores a body after it)."""
    bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in r.obstacles.bodies]
    return checker.moving_collisions(*within(r.path, t + HORIZON), bodies)


@pytest.fixture(scope="module")
def run(problem):
    _, planner, obstacles = problem
    return simulate(planner, obstacles, seconds=30.0, deviation=0.3, seed=SEED)


def test_the_control_loop_re_recovers_and_keeps_the_static_scene_and_the_limits(house, run, checker, problem):
    rm = problem[0]
    a = run["answers"]
    assert a.get("kept", 0) > 0 and a.get("recovered", 0) > 0, a
    m = run["motion"]
    configs = np.asarray(m.configs)
    assert checker.static_collisions(configs) == 0
    # Joint speeds of the executed motion (own finite differences): within the robot's speed.
    steps = np.diff(configs, axis=0)
    wrap = np.array([k == "angle-wrap" for k in rm.space["kinds"]])
    steps[:, wrap] = (steps[:, wrap] + np.pi) % (2 * np.pi) - np.pi
    durations = np.asarray(m.arrive[1:]) - np.asarray(m.depart[:-1])
    moving = durations > 1e-9
    metric = np.sqrt(((steps * np.asarray(rm.space["weights"])) ** 2).sum(axis=1))
    speed = run["online"].speed
    assert np.all(metric[moving] / durations[moving] <= speed * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(steps[~moving]).max(axis=1, initial=0.0) < 1e-9), "the robot never jumps"
    lat = run["online"].latency()
    assert lat["updates"] == sum(a.values()) and lat["median"] <= lat["p99"] <= lat["max"]


def test_every_plan_an_update_hands_out_is_valid_against_its_predictions(problem, checker):
    """Re-run the loop, re-checking each answer independently against the predictions it
    answered (recovered ones all, kept ones every tenth)."""
    _, planner, obstacles = problem
    truth = mp.Execution(planner, obstacles, deviation=0.3, seed=SEED, max_time=60.0).truth
    op = planner.online(obstacles, horizon=HORIZON)
    plan, t, checked = op.first, 0.0, 0
    before = truth.configs_at(-0.1)
    for k in range(250):
        now = truth.configs_at(t)
        r = op.update(t, plan.path.at(t)[0], truth.constant_velocity(t, now, before, 0.1, horizon=HORIZON))
        before = now
        if r.online["answer"] == "arrived":
            break
        if r.success:
            assert abs(r.path.times[0] - t) < 1e-9 and np.allclose(r.path.configs[0], plan.path.at(t)[0])
            if r.online["answer"] == "recovered" or k % 10 == 0:
                assert contacts(checker, r, t) == 0, r.online
                checked += 1
            plan = r
        else:
            assert r.failure is not None and r.failure["cause"] in mp.failure.CAUSES and len(r.path.configs) == 0
        t += 0.1
    assert checked >= 10


def test_a_body_parked_on_the_plan_makes_it_re_recovered(house, problem, checker):
    rm, planner, _ = problem
    op = planner.online(mp.MovingObstacles(rm.scene, []), horizon=HORIZON)
    path = op.first.path
    t = 0.3 * float(path.times[-1])
    q_block = path.at(t + 1.0)[0]
    # A copy of the robot (the house's moving bodies are) standing where the robot will be a
    # second from now.
    body = mp.MovingBody("parked", house.robot, np.atleast_2d(q_block), [0.0], "hold")
    r = op.update(t, path.at(t)[0], mp.MovingObstacles(rm.scene, [body]))
    assert r.online["answer"] in ("recovered", "failed"), r.online
    assert r.online["conflict_t"] is not None and r.online["conflict_t"] >= t
    if r.success:
        assert np.allclose(r.path.configs[0], path.at(t)[0])
        assert contacts(checker, r, t) == 0


def test_a_robot_off_its_plan_is_joined_where_it_is(problem, checker):
    rm, planner, obstacles = problem
    op = planner.online(obstacles)
    p = op.first.path
    here = p.at(2.0)[0]
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = here + rng.normal(0, 0.3, len(here)) * (np.asarray(rm.space["upper"]) - np.asarray(rm.space["lower"])) / 20
        if rm.is_valid(q) and rm.motion_valid(here, q):
            break
    r = op.update(2.0, q, obstacles)
    assert r.online["off_plan"] is not None and r.online["off_plan"] > op.tolerance
    assert r.online["answer"] == "recovered", r.online
    assert np.allclose(r.path.configs[0], q) and abs(r.path.times[0] - 2.0) < 1e-9
    assert r.path.vertices[0] == -1


def test_runs_are_reproducible_and_the_json_says_what_the_update_did(problem, tmp_path):
    _, planner, obstacles = problem
    a = simulate(planner, obstacles, seconds=8.0, deviation=0.3, seed=SEED)
    b = simulate(planner, obstacles, seconds=8.0, deviation=0.3, seed=SEED)
    assert a["answers"] == b["answers"]
    assert np.array_equal(np.asarray(a["motion"].configs), np.asarray(b["motion"].configs))
    op = planner.online(obstacles)
    r = op.update(0.5, None, obstacles)
    r.to_json(tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["online"]["answer"] in mp.online.ANSWERS and doc["online"]["t"] == 0.5 and doc["online"]["update"] == 1
    assert doc["trajectory"]["joint_names"] == list(planner.roadmap.robot.dof_names)


def test_constant_velocity_predictions_go_on_as_seen(problem):
    rm, _, obstacles = problem
    before = [np.asarray(c) for c in obstacles.configs_at(0.0)]
    now = [c + 0.05 for c in before]
    p = obstacles.constant_velocity(1.0, now, before, 0.1, horizon=2.0)
    assert [b.name for b in p.bodies] == [b.name for b in obstacles.bodies]
    for c0, c1 in zip(now, p.configs_at(2.0)):
        assert np.allclose(np.asarray(c1), c0 + 0.5, atol=1e-9)  # 0.5 units per second for 1 s
    with pytest.raises(mp.ObstacleError, match="now"):
        obstacles.constant_velocity(1.0, now[:-1], before, 0.1)
    with pytest.raises(mp.ObstacleError, match="dt"):
        obstacles.constant_velocity(1.0, now, before, 0.0)
    with pytest.raises(mp.ObstacleError, match="before"):
        obstacles.constant_velocity(1.0, now, [[float("nan")] * len(c) for c in before], 0.1)


def test_bad_updates_are_typed_errors(problem, house):
    rm, planner, obstacles = problem
    op = planner.online(obstacles)
    op.update(1.0, None, obstacles)
    for t, why in ((0.5, "never goes back"), (float("nan"), "finite")):
        with pytest.raises(mp.ConfigError, match=why) as e:
            op.update(t, None, obstacles)
        assert e.value.field == "t"
    with pytest.raises(mp.QueryError) as e:
        op.update(1.0, [0.0], obstacles)
    assert e.value.field == "q"
    with pytest.raises(mp.ObstacleError, match="predictions"):
        op.update(1.0, None, "bodies")  # type: ignore[arg-type]
    other = mp.scenes.load("office")
    foreign = mp.MovingObstacles(other.scene, [])
    with pytest.raises(mp.ObstacleError, match="predictions"):
        op.update(1.0, None, foreign)
    with pytest.raises(mp.ConfigError, match="strategy"):
        planner.online(obstacles, strategy="t1")
    with pytest.raises(mp.ConfigError, match="margin"):
        planner.online(obstacles, margin=-1.0)
    with pytest.raises(mp.ConfigError, match="tolerance"):
        planner.online(obstacles, tolerance=-1.0)


def test_an_inflated_body_grows_by_the_margin_on_every_side():
    cube = mp.Robot.free_box((0.08, 0.1, 0.12))
    grown = cube.inflated(0.05)
    assert grown.links[0].geometry[0].shape.size == pytest.approx((0.18, 0.2, 0.22))
    assert cube.links[0].geometry[0].shape.size == (0.08, 0.1, 0.12), "the original is not changed"
    ball = mp.Robot("ball", "free", [mp.Link("b", [mp.Placed(mp.Sphere(0.1))])]).inflated(0.02)
    assert ball.links[0].geometry[0].shape.radius == pytest.approx(0.12)
    with pytest.raises(mp.RobotError, match="margin"):
        cube.inflated(-0.1)
    mesh = mp.Robot("m", "free", [mp.Link("m", [mp.Placed(mp.Mesh(np.eye(3), np.array([[0, 1, 2]])))])])
    with pytest.raises(mp.RobotError, match="primitives"):
        mesh.inflated(0.1)
