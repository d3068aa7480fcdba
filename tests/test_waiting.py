"""The robot may wait: safe-interval deflection and replanning, waits reported and traced, a
waiting robot never hit (re-checked by the independent checker), and the paper's model
(wait=False) left as it was."""

from __future__ import annotations

import json

import numpy as np
import pytest

import morseplan as mp
from independent import check_trace
from morseplan import cli


@pytest.fixture(scope="module")
def problem(house, house_roadmap):
    return house_roadmap, mp.RecoveryPlanner(house_roadmap, house.start, house.goal)


def doorkeeper(house, planner, hold: float):
    """A body standing on the goal for `hold` seconds (longer than any path takes), then
    leaving towards the goal's room's far wall: every route must wait for it."""
    q = np.asarray(house.goal, dtype=float)
    away = q + np.array([0.0, 25.0, 0.0])
    body = mp.MovingBody("doorkeeper", house.robot, np.array([q, q, away]), np.array([0.0, hold, hold + 10.0]), repeat="hold")
    return mp.MovingObstacles(house.scene, [body])


def recheck(result, robot) -> int:
    return check_trace(result.trace(), json.loads(json.dumps(result.to_dict())), robot, {robot.name: robot})


@pytest.mark.parametrize("name", ["t2", "replan"])
def test_a_waiting_robot_lets_the_body_pass_and_is_never_hit(house, problem, name):
    rm, planner = problem
    obstacles = doorkeeper(house, planner, hold=100.0)
    r = planner.plan(obstacles, name, speed=4.0)
    assert r.success, r.reason
    assert r.path.waits, "the robot must wait here"
    assert r.metrics["wait_time_s"] == pytest.approx(sum(w for _, _, w in r.path.waits))
    assert np.all(np.diff(r.path.times) >= 0) and np.all(r.path.departures >= r.path.times)
    assert r.metrics["arrival_time_s"] == pytest.approx(r.path.times[-1])
    assert recheck(r, house.robot) == 0
    doc = r.to_dict()
    assert doc["waits"] and doc["waits"][0]["duration_s"] > 0
    # The trace holds the robot still while it waits, and its clock runs on.
    frames = r.trace()["frames"]
    k, t, w = max(r.path.waits, key=lambda x: x[2])
    during = [f for f in frames if t < f["t"] < t + w]
    assert len(during) >= 2
    robot_link = next(n for n in frames[0]["poses"] if n.startswith("robot/"))
    assert len({tuple(f["poses"][robot_link]) for f in during}) == 1
    # So does the replay animations draw: the robot stands at the waypoint it waits at.
    from morseplan import replay

    times = np.linspace(t + 0.1 * w, t + 0.9 * w, 5)
    rp = replay.from_result(r, times)
    stand = np.asarray(house.robot.core().link_poses_xyzq(np.ascontiguousarray(np.repeat(r.path.configs[k : k + 1], len(times), axis=0))))[:, 0]
    name = next(b.name for b in rp.bodies if b.role == "robot")
    assert np.allclose(np.asarray(rp.poses[name])[:, :3, 3], stand[:, :3], atol=1e-9)


def test_the_independent_checker_sees_a_robot_that_does_not_wait(house, problem):
    rm, planner = problem
    obstacles = doorkeeper(house, planner, hold=100.0)
    r = planner.plan(obstacles, "t2", speed=4.0)
    assert r.path.waits
    doc = json.loads(json.dumps(r.to_dict()))
    # The same path without its waits runs into the body.
    doc["path"]["departures"] = doc["path"]["times"] = list(np.concatenate([[0.0], np.cumsum([rm.distance(a, b) for a, b in zip(r.path.configs[:-1], r.path.configs[1:])])]) / r.speed)
    assert check_trace(r.trace(), doc, house.robot, {house.robot.name: house.robot}) > 0


def test_without_waiting_the_paper_model_is_kept(house, problem):
    rm, planner = problem
    for seed in (1, 2, 3):
        obstacles = mp.MovingObstacles.random(rm, 8, seed=seed, avoid=house.start)
        r = planner.plan(obstacles, "t2", wait=False)
        if r.success:
            assert not r.path.waits
            # Uniform speed: every arrival is the arc length so far divided by the speed.
            arc = np.concatenate([[0.0], np.cumsum([rm.distance(a, b) for a, b in zip(r.path.configs[:-1], r.path.configs[1:])])])
            assert np.allclose(r.path.times, arc / r.speed)
            assert recheck(r, house.robot) == 0
    held = planner.plan(doorkeeper(house, planner, hold=100.0), "t2", wait=False, speed=4.0)
    assert not held.path.waits


def test_waiting_never_loses_what_a_robot_that_never_waits_finds(house):
    """Where the paper's robot (wait=False) gets through, the waiting one does too, no later
    (the search of a robot that never waits is kept inside the safe-interval search, and a
    path whose waiting repair fails is repaired without waiting)."""
    rm = mp.Roadmap.build(house.scene, house.robot, samples=3000, seed=1, validation="resolution")
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    compared = 0
    # Cases where an earlier safe-interval search, which tried departures a step apart only,
    # arrived later than the robot that never waits, or failed where it succeeded.
    for count, seed in [(6, 1), (6, 2), (10, 2), (10, 4), (10, 5), (10, 7)]:
        obstacles = mp.MovingObstacles.random(rm, count, seed=seed, avoid=house.start)
        # The planners' own plans (smoothing shortens each its own way).
        paper = planner.plan(obstacles, "t2", wait=False, smooth=False)
        waiting = planner.plan(obstacles, "t2", smooth=False)
        if not paper.success:
            continue
        compared += 1
        assert waiting.success, (count, seed, waiting.reason)
        assert waiting.metrics["arrival_time_s"] <= paper.metrics["arrival_time_s"] * (1 + 1e-9), (count, seed)
        assert recheck(waiting, house.robot) == 0
    assert compared >= 4


def test_cli_waits_by_default_and_no_wait_is_the_paper_model(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert cli.main(["run", "house", "--samples", "1500", "--obstacles", "4", "--seed", "2", "--json", str(out), "--no-wait"]) in (0, 1)
    doc = json.loads(out.read_text())
    assert doc["metrics"]["wait"] is False and doc["waits"] == []
    assert "waiting off" in capsys.readouterr().out or not doc["success"]
    assert cli.main(["run", "house", "--samples", "1500", "--obstacles", "4", "--seed", "2", "--json", str(out)]) in (0, 1)
    assert json.loads(out.read_text())["metrics"]["wait"] is True


def test_waiting_never_arrives_after_the_robot_that_never_waits_on_the_authors_office():
    """A waiting repair bounded by the plain one can still arrive after it (the bound prunes
    each segment's search, and a later segment may wait): the earlier of the two is kept.
    Obstacle seed 4 is a case where keeping the waiting one arrived 1.1 s later."""
    from conftest import PAPER_ENVS, paper_file
    from morseplan.experiments import load_scene

    paper_file("Office")
    scene, robot, start, goal, samples, body, bounds = load_scene("authors-office", PAPER_ENVS)
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=1, validation="resolution")
    planner = mp.RecoveryPlanner(rm, start, goal)
    for seed in (4, 5):
        obstacles = mp.MovingObstacles.random(rm, 25, seed=seed, body=body, avoid=start, bounds=bounds)
        paper = planner.plan(obstacles, "t2", wait=False, smooth=False)
        waiting = planner.plan(obstacles, "t2", smooth=False)
        assert paper.success and waiting.success
        assert waiting.metrics["arrival_time_s"] <= paper.metrics["arrival_time_s"] * (1 + 1e-9), seed


def test_improvement_effort_trades_query_time_for_arrival(house, problem):
    """improve_effort bounds T2-wait's search for an earlier arrival than its repair without
    waiting: 0 is that repair itself (the paper's robot's path, wherever it succeeds), more
    effort never arrives later, and a bad value is a typed error naming the field."""
    rm, planner = problem
    compared = 0
    for seed in (1, 2, 4, 5):
        obstacles = mp.MovingObstacles.random(rm, 10, seed=seed, avoid=house.start)
        paper = planner.plan(obstacles, "t2", wait=False, smooth=False)
        runs = [planner.plan(obstacles, "t2", improve_effort=e, smooth=False) for e in (0.0, 1.0, float("inf"))]
        if not paper.success:
            continue
        compared += 1
        assert np.array_equal(runs[0].path.configs, paper.path.configs)
        arrivals = [r.metrics["arrival_time_s"] for r in runs]
        assert arrivals[2] <= arrivals[1] * (1 + 1e-12) and arrivals[1] <= arrivals[0] * (1 + 1e-12), arrivals
        assert all(recheck(r, house.robot) == 0 for r in runs)
    assert compared >= 2
    obstacles = mp.MovingObstacles.random(rm, 2, seed=1, avoid=house.start)
    for bad in (-1.0, float("nan"), "lots", True):
        with pytest.raises(mp.ConfigError, match="improve_effort"):
            planner.plan(obstacles, "t2", improve_effort=bad)
