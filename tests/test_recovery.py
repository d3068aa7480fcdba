"""Moving obstacles and the recovery planner: the main job end to end, paths re-checked by an
independent checker, homotopy kept by deflection, the early stop exact, T1 and T2 valid, and
results reproducible."""

from __future__ import annotations

import json

import numpy as np
import pytest

import morseplan as mp
from homotopy import obstacle_points, separating_points
from independent import check_trace
from morseplan import ConfigError, ObstacleError, cli


@pytest.fixture(scope="module")
def house_problem(house):
    rm = mp.Roadmap.build(house.scene, house.robot, samples=5000, seed=2)
    return rm, mp.RecoveryPlanner(rm, house.start, house.goal)


def test_main_job_solves_most_seeds_some_by_deflection_and_paths_recheck_clean(tmp_path, house):
    # Eight moving obstacles: with paths in different homotopy classes six leave a diverse path
    # valid as it is in every seed, and deflection is part of what this test runs.
    strategies = {}
    for seed in range(1, 11):
        rj, tj = tmp_path / f"r{seed}.json", tmp_path / f"t{seed}.json"
        code = cli.main(["run", "house", "--obstacles", "8", "--seed", str(seed), "--json", str(rj), "--trace", str(tj)])
        result = json.loads(rj.read_text())
        assert result["format"] == "morseplan.result/1"
        strategies[seed] = result["strategy"]
        assert code == (0 if result["success"] else 1)
        if result["success"]:
            trace = json.loads(tj.read_text())
            assert trace["format"] == "morseplan.trace/1"
            assert {b["role"] for b in trace["bodies"]} == {"robot", "static", "moving"}
            assert len(trace["frames"]) > 100
            assert check_trace(trace, result, house.robot, {house.robot.name: house.robot}) == 0, f"seed {seed}"
    solved = [s for s, v in strategies.items() if v != "failed"]
    assert len(solved) >= 8, strategies
    assert any(v == "deflected" for v in strategies.values()), strategies


def _problems(rm, house, n, count=10):
    for seed in range(1, n + 1):
        yield seed, mp.MovingObstacles.random(rm, count, seed=seed, avoid=house.start)


def test_deflection_keeps_the_homotopy_class_in_2d(house, house_problem):
    rm, planner = house_problem
    points = obstacle_points(house.scene)
    deflected = 0
    for seed, obs in _problems(rm, house, 30):
        r = planner.plan(obs, "t2")
        if r.strategy != "deflected":
            continue
        deflected += 1
        assert separating_points(r.path.configs, r.original.configs, points) == [], f"seed {seed}"
        assert all(v == 0 for v in r.metrics["winding_change"].values())
        # A repair moves off the original path, or (the robot may wait) keeps it and waits.
        assert r.metrics["max_deflection"] > 0 or r.path.waits, f"seed {seed}"
    assert deflected >= 5, f"only {deflected} deflections in 30 problems"


def test_early_stop_returns_the_cost_of_a_full_scan(house, house_problem):
    rm, planner = house_problem
    stopped_early = 0
    for _seed, obs in _problems(rm, house, 30):
        fast = planner.plan(obs, "t2")
        full = planner.plan(obs, "t2", early_stop=False)
        assert fast.success == full.success
        if fast.success:
            assert fast.metrics["length"] == pytest.approx(full.metrics["length"], rel=1e-12)
        stopped_early += fast.metrics["paths_tried"] < full.metrics["paths_tried"]
    assert stopped_early > 0, "the early stop never saved any work"


def test_t1_t2_and_replanning_return_valid_paths_on_the_same_problems(tmp_path, house, house_problem):
    rm, planner = house_problem
    for seed, obs in _problems(rm, house, 3, count=8):
        for name in ("t2", "t1", "replan"):
            r = planner.plan(obs, name)
            assert r.success, (seed, name, r.reason)
            path = tmp_path / "r.json"
            r.to_json(path)
            doc = json.loads(path.read_text())
            assert check_trace(r.trace(stride=1), doc, house.robot, {house.robot.name: house.robot}) == 0, (seed, name)
            # Each diverse path carries its winding numbers round the roadmap's label points.
            assert [tuple(d["homotopy"]) for d in doc["diverse"]] == [p.homotopy for p in planner.diverse]
            assert all(len(d["homotopy"]) == len(rm.homotopy_points()) for d in doc["diverse"])


def test_same_seed_same_result_json(tmp_path, house):
    docs = []
    for k in range(2):
        out = tmp_path / f"r{k}.json"
        cli.main(["run", "house", "--obstacles", "5", "--seed", "4", "--samples", "3000", "--json", str(out)])
        d = json.loads(out.read_text())
        for key in ("query_time_s", "prepare_time_s", "repair_time_s", "build_time_s", "smoothing_time_s"):
            d["metrics"].pop(key)
        docs.append(d)
    assert docs[0] == docs[1]


def test_start_hit_at_time_zero_is_a_failed_result(house, house_problem):
    rm, planner = house_problem
    sitter = mp.MovingBody("sitter", house.robot, np.array([house.start, house.start + [0, 5, 0]]), np.array([0.0, 10.0]))
    r = planner.plan(mp.MovingObstacles(house.scene, [sitter]), "t2")
    assert not r.success and r.strategy == "failed" and "t = 0" in r.reason
    assert not planner.plan(mp.MovingObstacles(house.scene, [sitter]), "replan").success


def test_explicit_waypoints_block_and_the_planner_goes_round(house, house_problem):
    rm, planner = house_problem
    shortest = planner.diverse[0]

    # A body parked on the first diverse path for the whole motion, where another diverse path
    # passes farthest from it (not in a door that every route takes).
    def clearance(w):
        return max(np.min(np.linalg.norm(p.configs[:, :2] - w[:2], axis=1)) for p in planner.diverse[1:])

    inner = shortest.configs[len(shortest.configs) // 5 : -len(shortest.configs) // 5]
    q = max(inner, key=clearance)
    parked = mp.MovingBody("parked", house.robot, np.array([q]), np.array([0.0]), repeat="hold")
    r = planner.plan(mp.MovingObstacles(house.scene, [parked]), "t2")
    assert r.success and r.strategy in ("deflected", "direct")
    assert r.tried[0]["valid"] is False
    # The independent checker sees the collision the planner avoided: fed the blocked path
    # instead of the solution, it counts colliding configurations.
    doc = r.to_dict()
    trace = r.trace()
    assert check_trace(trace, doc, house.robot, {house.robot.name: house.robot}) == 0
    doc["path"]["configs"] = shortest.configs.tolist()
    arc = np.concatenate([[0.0], np.cumsum([rm.distance(a, b) for a, b in zip(shortest.configs[:-1], shortest.configs[1:])])])
    doc["path"]["times"] = doc["path"]["departures"] = (arc / r.speed).tolist()
    assert check_trace(trace, doc, house.robot, {house.robot.name: house.robot}) > 0


def test_bad_obstacle_input(house, house_problem):
    rm, planner = house_problem
    with pytest.raises(ObstacleError):
        mp.MovingObstacles.random(rm, -1)
    with pytest.raises(ObstacleError):
        mp.MovingObstacles.random(rm, 2, speed=0.0)
    with pytest.raises(ObstacleError, match="increase"):
        mp.MovingObstacles(house.scene, [mp.MovingBody("b", house.robot, np.zeros((2, 3)), np.array([1.0, 1.0]))])
    with pytest.raises(ObstacleError):
        mp.MovingObstacles(house.scene, [mp.MovingBody("b", house.robot, np.zeros((2, 2)), np.array([0.0, 1.0]))])
    giant = mp.Robot.planar_box((500, 500, 2), name="giant")
    with pytest.raises(ObstacleError, match="does not fit"):
        mp.MovingObstacles.random(rm, 1, body=giant)
    with pytest.raises(ConfigError) as e:
        planner.plan(mp.MovingObstacles(house.scene, []), "t3")
    assert "t2, t1, replan" in str(e.value)
    with pytest.raises(ConfigError):
        planner.plan(mp.MovingObstacles(house.scene, []), speed=-1.0)


def test_cli_errors_name_the_valid_choices(capsys):
    assert cli.main(["run", "castle"]) == 2
    assert "house" in capsys.readouterr().err
    assert cli.main(["run", "house", "--obstacles", "-3"]) == 2
    with pytest.raises(SystemExit):
        cli.main(["run", "house", "--planner", "astar"])
