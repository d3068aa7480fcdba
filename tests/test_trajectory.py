"""Timed paths as trajectories a controller executes (Path.at, sample, to_joint_trajectory), and
failure causes a user can act on (Result.failure); issue #21 items 2 and 4."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import morseplan as mp
from morseplan.errors import ConfigError, QueryError
from morseplan.failure import CAUSES


def wrap_diff(a, b, wrap):
    """b - a, the wrapping DOFs taken the short way round (the core's rule), written anew."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    d[..., wrap] = (d[..., wrap] + np.pi) % (2 * np.pi) - np.pi
    return d


@pytest.fixture(scope="module")
def house_rm(house):
    return mp.Roadmap.build(house.scene, house.robot, samples=2000, seed=1)


@pytest.fixture(scope="module")
def house_results(house, house_rm):
    planner = mp.RecoveryPlanner(house_rm, house.start, house.goal)
    return [planner.plan(mp.MovingObstacles.random(house_rm, 8, seed=s, avoid=house.start), "t2") for s in range(1, 30)]


@pytest.fixture(scope="module")
def solved(house_results):
    out = [r for r in house_results if r.success]
    assert len(out) >= 20
    return out


@pytest.fixture(scope="module")
def waiting(solved):
    r = next((r for r in solved if r.path.waits), None)
    assert r is not None, "no result with a wait"
    return r


@pytest.fixture(scope="module")
def arm_case():
    """The arm among no bodies between two far vertices of its roadmap's largest component (a
    small roadmap does not reach the scene's own goal), timed by its velocity limits."""
    arm = mp.scenes.load("arm")
    rm = mp.Roadmap.build(arm.scene, arm.robot, samples=500, seed=3)
    comp = rm.components()
    big = rm.vertices()[comp == np.argmax(np.bincount(comp))]
    a = big[0]
    b = big[int(np.argmax(np.linalg.norm(big - a, axis=1)))]
    r = mp.RecoveryPlanner(rm, a, b, k=2).plan(mp.MovingObstacles(arm.scene, []), "t2")
    assert r.success, r.reason
    return arm, rm, r


def kinds_wrap(result):
    return np.array([k == "angle-wrap" for k in result.roadmap.space["kinds"]])


# -- at(t)
def test_at_the_waypoint_times_gives_the_waypoints(solved):
    for r in solved[:8]:
        p = r.path
        q, v = p.at(p.times)
        assert q.shape == v.shape == p.configs.shape
        assert np.allclose(q, p.configs, atol=1e-9)
        q, _ = p.at(p.departures)
        assert np.allclose(q, p.configs, atol=1e-9)
        # One time: one configuration.
        q1, v1 = p.at(float(p.times[1]))
        assert q1.shape == (p.configs.shape[1],) and np.allclose(q1, p.configs[1])


def test_any_dt_keeps_the_start_and_the_goal_and_bad_times_are_typed_errors(waiting):
    p = waiting.path
    for dt in (1e3 * p.times[-1], 1e15):
        ts, q, _ = p.sample(dt)
        assert ts.tolist() == [p.times[0], p.times[-1]] and np.allclose(q, [p.configs[0], p.configs[-1]])
        assert p.to_joint_trajectory(dt)["time_from_start"].tolist() == [0.0, p.times[-1] - p.times[0]]
    for bad in ("x", None, [1.0, "a"], b"1", True):
        with pytest.raises(mp.QueryError, match="^t = "):
            p.at(bad)


def test_at_is_clamped_outside_the_span_with_zero_velocity(waiting):
    p = waiting.path
    q, v = p.at([-5.0, p.times[-1], p.times[-1] + 10, math.inf, -math.inf])
    assert np.allclose(q[0], p.configs[0]) and np.allclose(q[1:4], p.configs[-1]) and np.allclose(q[4], p.configs[0])
    assert not v.any()


def test_velocity_is_the_segments_constant_velocity_and_zero_while_waiting(waiting, house):
    p = waiting.path
    wrap = kinds_wrap(waiting)
    k, t_arrive, w = p.waits[0]
    inside = np.linspace(t_arrive, t_arrive + w, 7)[:-1]
    q, v = p.at(inside)
    assert np.allclose(q, p.configs[k]) and not v.any()
    # Half way along the move after the wait: (q_k+1 - q_k) / duration, the short way round.
    t_mid = 0.5 * (p.departures[k] + p.times[k + 1])
    _, v_mid = p.at(t_mid)
    expect = wrap_diff(p.configs[k], p.configs[k + 1], wrap) / (p.times[k + 1] - p.departures[k])
    assert np.allclose(v_mid, expect)
    assert house.robot.dof_names == p.dof_names


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.5, 2.5, allow_nan=False), min_size=1, max_size=20))
def test_at_stays_on_the_polyline(house_results, ts):
    r = next(r for r in house_results if r.success and r.path.waits)
    p = r.path
    t0, t1 = float(p.times[0]), float(p.times[-1])
    at = t0 + np.asarray(ts) * (t1 - t0)  # before, in and after the span
    q, _ = p.at(at)
    wrap = kinds_wrap(r)
    a = p.configs[:-1]
    seg = wrap_diff(a, p.configs[1:], wrap)  # (m, dof)
    rel = wrap_diff(a[None, :, :], q[:, None, :], wrap)  # (n, m, dof)
    s = np.clip((rel * seg[None]).sum(-1) / np.maximum((seg * seg).sum(-1), 1e-300)[None], 0.0, 1.0)
    dist = np.linalg.norm(rel - s[..., None] * seg[None], axis=-1).min(axis=1)
    assert dist.max() < 1e-9


# -- sample(dt)
def test_sample_integrates_to_the_positions(solved):
    for r in solved[:6]:
        p = r.path
        wrap = kinds_wrap(r)
        dt = 0.05
        times, pos, vel = p.sample(dt)
        assert times[0] == p.times[0] and times[-1] == p.times[-1]
        assert np.all(np.diff(times) > 0) and np.allclose(np.diff(times)[:-1], dt)
        assert np.allclose(pos[-1], p.configs[-1]) and not vel[-1].any()
        qs, ts = p.timed_waypoints()
        piece = np.searchsorted(ts, times, side="right")
        for k in np.unique(piece[:-1]):
            idx = np.flatnonzero(piece == k)
            # Where the piece starts: its first sample from the waypoint it leaves, at the
            # piece's constant velocity (independently of the core's interpolation) ...
            first = idx[0]
            assert np.allclose(pos[first], qs[k - 1] + vel[first] * (times[first] - ts[k - 1]), atol=1e-9)
            # ... the velocity the piece's own ...
            d = ts[k] - ts[k - 1]
            assert np.allclose(vel[idx], wrap_diff(qs[k - 1], qs[k], wrap) / d if d > 0 else 0.0)
            # ... and the rest of its samples by summing v dt.
            steps = vel[idx[:-1]] * np.diff(times[idx])[:, None]
            assert np.allclose(pos[idx[1:]], pos[first] + np.cumsum(steps, axis=0), atol=1e-9)


def test_sampled_velocities_are_zero_while_waiting(waiting):
    p = waiting.path
    times, pos, vel = p.sample(0.1)
    for k, t, w in p.waits:
        during = (times >= t) & (times < t + w)
        assert during.any()
        assert not vel[during].any() and np.allclose(pos[during], p.configs[k])


def test_arm_sampled_velocities_keep_within_the_urdf_limits(arm_case):
    arm, rm, r = arm_case
    lim = arm.robot.velocity_limits
    assert np.isfinite(lim).all() and r.metrics["timing"] == "limits"
    times, pos, vel = r.path.sample(0.01)
    assert len(times) > 10
    assert np.all(np.abs(vel) <= lim * (1 + 1e-9))
    # The peak the plan reports is the one the samples reach.
    assert np.allclose(np.abs(vel).max(axis=0), r.metrics["peak_joint_speed"])
    # The plan's speed is the fastest the limits allow (conservative for motions of several
    # joints: docs/conventions.md), so the samples do not reach past them.
    assert r.metrics["speed_limited_by"] in arm.robot.dof_names


def test_sample_refuses_bad_steps(waiting):
    p = waiting.path
    for bad in (0, -0.1, float("nan"), float("inf"), "0.1", True, None):
        with pytest.raises(ConfigError):
            p.sample(bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="10000000"):
        p.sample((p.times[-1] - p.times[0]) / 2e7)
    with pytest.raises(QueryError):
        p.at(float("nan"))


def test_an_untimed_path_is_no_trajectory(house, house_rm):
    static = house_rm.query(house.start, house.goal)
    assert static.dof_names == ["x", "y", "theta"]
    with pytest.raises(QueryError, match="not timed"):
        static.at(0.0)


# -- to_joint_trajectory
def test_joint_trajectory_of_the_waypoints(waiting):
    p = waiting.path
    jt = p.to_joint_trajectory()
    qs, ts = p.timed_waypoints()
    n = int(np.sum(np.append(ts[1:] > ts[:-1], True)))
    assert jt["joint_names"] == ["x", "y", "theta"]
    assert jt["positions"].shape == jt["velocities"].shape == (n, 3) and jt["time_from_start"].shape == (n,)
    tfs = jt["time_from_start"]
    assert tfs[0] == 0 and np.all(np.diff(tfs) > 0) and np.isclose(tfs[-1], p.times[-1] - p.times[0])
    # Rest at the start, the goal and both ends of every wait; a corner passed without
    # stopping carries the velocity of the segment leaving it.
    v = jt["velocities"]
    assert not v[0].any() and not v[-1].any()
    same = np.all(jt["positions"][1:] == jt["positions"][:-1], axis=1)
    for i in np.flatnonzero(same):
        assert not v[i].any() and not v[i + 1].any()
    at_rest = np.zeros(n, dtype=bool)
    at_rest[[0, n - 1]] = True
    at_rest[np.flatnonzero(same)] = at_rest[np.flatnonzero(same) + 1] = True
    _, v_after = p.at(tfs[~at_rest] + p.times[0])
    assert np.allclose(v[~at_rest], v_after) and np.abs(v[~at_rest]).sum(axis=1).min() > 0


def test_joint_trajectory_at_a_control_rate(arm_case):
    arm, _, r = arm_case
    jt = r.path.to_joint_trajectory(dt=0.01)
    times, pos, vel = r.path.sample(0.01)
    assert jt["joint_names"] == arm.robot.dof_names == r.dof_names
    assert np.array_equal(jt["positions"], pos) and np.array_equal(jt["velocities"], vel)
    assert np.allclose(jt["time_from_start"], times - times[0])


def test_result_json_carries_the_trajectory_and_dof_names(waiting, tmp_path):
    f = tmp_path / "r.json"
    waiting.to_json(f)
    doc = json.loads(f.read_text())
    assert json.loads(json.dumps(waiting.to_dict())) == doc  # to_dict is plain JSON already
    assert doc["dof_names"] == ["x", "y", "theta"] and doc["failure"] is None
    jt = waiting.path.to_joint_trajectory()
    t = doc["trajectory"]
    assert t["joint_names"] == jt["joint_names"]
    for k in ("positions", "velocities", "time_from_start"):
        assert np.array_equal(np.asarray(t[k]), jt[k]), k


# -- strategy and failure causes
def test_a_repair_that_only_waits_is_labelled_waited(house, house_rm, house_results):
    """The label is the plan's before smoothing (which shortens waited plans too)."""
    planner = mp.RecoveryPlanner(house_rm, house.start, house.goal)
    by = {}
    for r in house_results:
        by.setdefault(r.strategy, []).append(r)
    assert by.get("waited"), {k: len(v) for k, v in by.items()}
    for r in by["waited"]:
        raw = planner.plan(r.obstacles, "t2", smooth=False)
        assert raw.strategy == "waited" and raw.path.waits and raw.metrics["max_deflection"] == 0
        assert np.array_equal(raw.path.configs, r.original.configs)
    for r in by.get("deflected", [])[:5]:
        raw = planner.plan(r.obstacles, "t2", smooth=False)
        assert raw.strategy == "deflected" and not np.array_equal(raw.path.configs, r.original.configs)


def test_start_blocked_names_the_body(house, house_rm, tmp_path):
    planner = mp.RecoveryPlanner(house_rm, house.start, house.goal)
    crosser = mp.MovingBody("crosser", house.robot, np.array([house.start, house.goal]), np.array([0.0, 30.0]))
    for name in ("t2", "t1", "replan"):
        r = planner.plan(mp.MovingObstacles(house.scene, [crosser]), name)
        assert not r.success and r.reason
        assert r.failure == {"cause": "start_blocked", "detail": r.failure["detail"], "body": "crosser", "time": 0.0}, name
    r.to_json(tmp_path / "f.json")
    doc = json.loads((tmp_path / "f.json").read_text())
    assert doc["failure"]["cause"] == "start_blocked" and doc["failure"]["body"] == "crosser" and doc["trajectory"] is None


def test_a_body_parked_on_the_goal_is_named(house, house_rm):
    planner = mp.RecoveryPlanner(house_rm, house.start, house.goal)
    parked = mp.MovingBody("parked", house.robot, np.array([house.goal]), np.array([0.0]), "hold")
    for name in ("t2", "replan"):
        r = planner.plan(mp.MovingObstacles(house.scene, [parked]), name, max_expansions=5000)
        assert not r.success
        f = r.failure
        assert f["cause"] == "goal_blocked" and f["body"] == "parked" and f["time"] is not None, (name, f)
        assert "occupies the goal" in f["detail"] and "for the rest of the" in f["detail"]


def test_a_goal_in_another_component_is_disconnected(house, house_rm):
    comp = house_rm.components()
    assert comp.max() >= 1, "the small roadmap has more than one component"
    main = np.bincount(comp).argmax()
    goal = house_rm.vertices()[comp != main][0]
    planner = mp.RecoveryPlanner(house_rm, house.start, goal)
    for name in ("t2", "replan"):
        r = planner.plan(mp.MovingObstacles(house.scene, []), name)
        assert not r.success
        f = r.failure
        assert f["cause"] == "disconnected" and "samples" in f["detail"] and f["body"] is None and f["time"] is None, name
        assert f["cause"] in CAUSES


def test_an_unreachable_goal_is_not_connected(arm_case):
    arm, rm, _ = arm_case
    r = mp.RecoveryPlanner(rm, arm.start, arm.goal).plan(mp.MovingObstacles(arm.scene, []), "t2")
    if r.success:
        pytest.skip("this roadmap reaches the arm's goal")
    assert r.failure["cause"] == "goal_not_connected" and "samples" in r.failure["detail"]
