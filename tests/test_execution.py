"""Closed-loop execution (issue #13): executed motions re-checked against the TRUE bodies by
the independent checker (tests/independent.py), reproducibility by seed, exact predictions
needing no re-recovery, the JSON and the trace, the CLI options, typed errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import morseplan as mp
from independent import check_trace
from morseplan import cli

#: A house roadmap small enough to build in a tenth of a second whose query, among 10 random
#: bodies deviating by D = 0.3, makes the robot re-recover (seed 4: both strategies succeed,
#: the robot that never replans is hit).
SEED = 4


@pytest.fixture(scope="module")
def problem(house):
    rm = mp.Roadmap.build(house.scene, house.robot, samples=1500, seed=SEED)
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 10, seed=SEED, body=house.obstacle_robot, avoid=house.start, bounds=house.obstacle_bounds)
    return rm, planner, obstacles


def recheck(result, house) -> int:
    robots = {house.robot.name: house.robot}
    robots.update({b.robot.name: b.robot for b in result.obstacles.bodies})
    return check_trace(result.trace(), json.loads(json.dumps(result.to_dict())), house.robot, robots)


@pytest.fixture(scope="module")
def runs(problem):
    _, planner, obstacles = problem
    return {s: mp.Execution(planner, obstacles, deviation=0.3, seed=SEED, strategy=s).run() for s in ("t2", "replan", "none")}


@pytest.mark.parametrize("strategy", ["t2", "replan"])
def test_re_recovering_robots_are_never_hit_by_the_true_bodies(house, runs, strategy):
    r = runs[strategy]
    e = r.execution
    assert e["success"] and e["arrived"], e["reason"]
    assert e["collisions"] == 0 and e["contacts"] == []
    assert e["recoveries"], "the deviating bodies block the first plan"
    # The executed motion (not the plan) with the true bodies, re-checked independently.
    assert recheck(r, house) == 0


def test_a_robot_that_never_replans_is_hit_and_the_independent_checker_agrees(house, runs):
    e = runs["none"].execution
    assert not e["success"] and e["recoveries"] == []
    assert e["collisions"] > 0 and e["contacts"][0]["body"].startswith("obstacle")
    assert recheck(runs["none"], house) > 0


def test_the_json_holds_the_execution(runs, tmp_path):
    r = runs["t2"]
    path = tmp_path / "r.json"
    r.to_json(path)
    doc = json.loads(path.read_text())
    e = doc["execution"]
    for k in ("success", "collisions", "recoveries", "arrival_time_s", "deviation", "control_period", "strategy", "predictor"):
        assert k in e, k
    assert {"t", "strategy", "time_s"} <= set(e["recoveries"][0])
    assert all(x["time_s"] >= 0 and x["t"] >= 0 for x in e["recoveries"])
    assert [x["t"] for x in e["recoveries"]] == sorted(x["t"] for x in e["recoveries"])
    assert math.isclose(e["arrival_time_s"], doc["path"]["times"][-1])
    # The path is the executed motion: it starts at the start and ends at the goal.
    c = np.asarray(doc["path"]["configs"])
    assert np.allclose(c[0], r.path.configs[0]) and np.allclose(c[-1], r.path.configs[-1])
    # The obstacles are the true bodies (timed waypoints, held at the end).
    assert {b["repeat"] for b in doc["obstacles"]} == {"hold"}


def test_executions_are_reproducible_by_seed(problem, runs):
    _, planner, obstacles = problem
    again = mp.Execution(planner, obstacles, deviation=0.3, seed=SEED, strategy="t2").run()
    a, b = runs["t2"], again
    assert np.array_equal(a.path.configs, b.path.configs) and np.array_equal(a.path.times, b.path.times)
    assert [x["t"] for x in a.execution["recoveries"]] == [x["t"] for x in b.execution["recoveries"]]
    other = mp.Execution(planner, obstacles, deviation=0.3, seed=SEED + 1).truth
    assert not np.allclose(np.asarray(other.bodies[0].times)[:5], np.asarray(a.obstacles.bodies[0].times)[:5])


@pytest.mark.parametrize("strategy", ["t2", "replan", "none"])
def test_exact_predictions_need_no_re_recovery(problem, strategy):
    _, planner, obstacles = problem
    r = mp.Execution(planner, obstacles, deviation=0.0, seed=SEED, strategy=strategy).run()
    e = r.execution
    assert e["success"], e["reason"]
    assert e["recoveries"] == []
    assert math.isclose(e["arrival_time_s"], e["planned_arrival_time_s"])


@settings(max_examples=6, deadline=None)
@given(deviation=st.floats(0.0, 1.0), seed=st.integers(0, 2**32))
def test_true_bodies_start_where_given_and_stay_in_the_scene(problem, deviation, seed):
    rm, planner, obstacles = problem
    truth = mp.Execution(planner, obstacles, deviation=deviation, seed=seed, max_time=200.0).truth
    for g, q in zip(obstacles.configs_at(0.0), truth.configs_at(0.0)):
        assert np.allclose(g, q)
    for b in truth.bodies:
        t = np.asarray(b.times)
        assert t[0] == 0.0 and t[-1] >= 200.0 and np.all(np.diff(t) > 0)
        lo, hi = np.asarray(rm.scene.lower)[:2], np.asarray(rm.scene.upper)[:2]
        w = np.asarray(b.waypoints)[:, :2]
        assert np.all(w >= lo - 1e-9) and np.all(w <= hi + 1e-9)


@pytest.mark.parametrize(
    "kwargs, cls, field",
    [
        ({"deviation": -0.1}, mp.ObstacleError, "deviation"),
        ({"deviation": float("nan")}, mp.ObstacleError, "deviation"),
        ({"control_period": 0.0}, mp.ConfigError, "control_period"),
        ({"control_period": -1.0}, mp.ConfigError, "control_period"),
        ({"control_period": float("nan")}, mp.ConfigError, "control_period"),
        ({"strategy": "t1"}, mp.ConfigError, "strategy"),
        ({"predictor": "oracle"}, mp.ConfigError, "predictor"),
        ({"margin": -1.0}, mp.ConfigError, "margin"),
        ({"horizon": 0.0}, mp.ConfigError, "horizon"),
    ],
)
def test_bad_settings_are_typed_errors_naming_the_field(problem, kwargs, cls, field):
    _, planner, obstacles = problem
    with pytest.raises(cls) as e:
        mp.Execution(planner, obstacles, **kwargs)
    assert e.value.field == field
    given = next(iter(kwargs.values()))
    shown = str(e.value).split(f"{field} = ", 1)[1].split(":", 1)[0].strip("'\"")
    # The value as given (a number as the core writes it: -1.0 may read -1).
    assert shown == str(given) or (isinstance(given, float) and (math.isnan(given) and shown.lower() == "nan" or float(shown) == given)), str(e.value)


def test_the_cli_executes_and_writes_the_executed_trace(tmp_path, capsys):
    out, trace = tmp_path / "r.json", tmp_path / "t.json"
    code = cli.main(["run", "house", "--samples", "1500", "--seed", str(SEED), "--obstacles", "10", "--deviation", "0.3", "--control-period", "0.2", "--json", str(out), "--trace", str(trace)])
    assert code == 0, capsys.readouterr()
    text = capsys.readouterr().out
    assert "execution" in text and "re-recoveries" in text and "true-body collisions  0" in text
    doc = json.loads(out.read_text())
    assert doc["execution"]["control_period"] == 0.2 and doc["execution"]["deviation"] == 0.3
    t = json.loads(trace.read_text())
    # The executed motion to the goal, with the true bodies (re-checked above, from the API).
    assert math.isclose(t["frames"][-1]["t"], doc["execution"]["arrival_time_s"])
    assert any(b["role"] == "moving" for b in t["bodies"])


@pytest.mark.parametrize(
    "flags, field",
    [
        (["--deviation", "-0.5"], "--deviation"),
        (["--deviation", "nan"], "--deviation"),
        (["--control-period", "0"], "--control-period"),
        (["--control-period", "-0.1"], "--control-period"),
        (["--control-period", "nan"], "--control-period"),
        (["--deviation", "0.3", "--planner", "t1"], "--planner"),
    ],
)
def test_the_cli_refuses_bad_execution_options(flags, field, capsys):
    code = cli.main(["run", "house", "--samples", "300", "--obstacles", "2", *flags])
    assert code == cli.EXIT_INPUT
    assert field in capsys.readouterr().err
