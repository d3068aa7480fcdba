"""Acceleration limits (issue #21 item 2): with ``plan(acceleration=...)`` every motion is rest to
rest within the limits, and the planners validate, smooth and sample that timing.

Checked independently of the core's timing code: each motion's profile is derived here from
its displacement, its duration and the limits (tests/independent.py ``rest_to_rest``), the
returned trajectory must follow it, every DOF must keep its URDF velocity limit and the given
acceleration limit, and the motion at those times is re-checked among the moving bodies with
python-fcl and this file's own kinematics."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import morseplan as mp
import test_velocity
from independent import SpaceTimeChecker, rest_to_rest
from test_velocity import LIMITS, START, obstacles

ACC = np.array([1.5, 2.0, 4.0])

#: The three-link arm of test_velocity.py and its roadmap, as fixtures here too.
arm = test_velocity.arm
problem = test_velocity.problem


def motions(path):
    """(displacement, departure, duration) of every motion of a timed path."""
    q, t, d = np.asarray(path.configs), np.asarray(path.times), np.asarray(path.departures)
    return [(q[k + 1] - q[k], d[k], t[k + 1] - d[k]) for k in range(len(q) - 1)]


def assert_rest_to_rest_within(result, acc, vlimits) -> None:
    """Each motion of the result, derived here: long enough for the limits, peak velocity and
    acceleration of every DOF within them, and the returned trajectory on that profile."""
    assert result.success, result.reason
    p = result.path
    assert p.acceleration is not None and np.allclose(p.acceleration, acc)
    rng = np.random.default_rng(0)
    q0 = np.asarray(p.configs)
    for k, (d, dep, dur) in enumerate(motions(p)):
        alpha, tr, s = rest_to_rest(d, acc, dur)  # raises when the motion is too fast for the limits
        if not math.isfinite(alpha):
            continue
        assert np.all(alpha * np.abs(d) <= acc * (1 + 1e-6)), f"motion {k}: acceleration {alpha * np.abs(d)} above {acc}"
        assert np.all(alpha * tr * np.abs(d) <= vlimits * (1 + 1e-6)), f"motion {k}: peak velocity {alpha * tr * np.abs(d)} above {vlimits}"
        taus = np.concatenate([[0.0, tr, dur - tr, dur], rng.uniform(0.0, dur, 8)])
        pos, vel = p.at(dep + taus)
        want = q0[k] + np.array([s(x) for x in taus])[:, None] * d
        assert np.allclose(pos, want, atol=1e-7), f"motion {k}: the trajectory leaves its rest-to-rest profile"
        # The velocity is the profile's derivative: alpha tau, then alpha t_r, then alpha (T - tau).
        rate = np.minimum.reduce([alpha * taus, np.full_like(taus, alpha * tr), alpha * (dur - taus)])
        inside = (taus > 1e-9) & (taus < dur - 1e-9)
        assert np.allclose(vel[inside], rate[inside, None] * d, atol=1e-7), f"motion {k}: velocities off the profile"
    # At rest at every waypoint.
    _, v = p.at(np.asarray(p.times))
    assert np.abs(v).max() < 1e-9


@pytest.mark.parametrize("wait,smooth", [(False, False), (True, False), (True, True)])
def test_plans_are_rest_to_rest_within_the_limits_and_collision_free(arm, problem, wait, smooth):
    rm, planner = problem
    obs = obstacles(rm.scene)
    r = planner.plan(obs, acceleration=ACC, wait=wait, smooth=smooth)
    assert_rest_to_rest_within(r, ACC, LIMITS)
    assert r.metrics["acceleration_limits"] == ACC.tolist()
    peaks = np.asarray(r.metrics["peak_joint_acceleration"])
    assert peaks.max() > 0 and np.all(peaks <= ACC * (1 + 1e-9))
    assert np.all(np.asarray(r.metrics["peak_joint_speed"]) <= LIMITS * (1 + 1e-9))
    # The motion at those times among the bodies, with python-fcl and this suite's kinematics.
    checker = SpaceTimeChecker(rm.scene, arm, rm.space["weights"], rm.space["resolution"])
    bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in obs.bodies]
    p = r.path
    assert checker.moving_collisions(p.configs, p.times, p.departures, bodies, acceleration=ACC) == 0


def test_rest_to_rest_takes_longer_than_uniform_and_the_trajectory_stops_at_waypoints(problem):
    rm, planner = problem
    obs = obstacles(rm.scene)
    uniform = planner.plan(obs, wait=True, smooth=False)
    limited = planner.plan(obs, acceleration=ACC, wait=True, smooth=False)
    assert uniform.success and limited.success
    assert limited.metrics["arrival_time_s"] > uniform.metrics["arrival_time_s"]
    assert uniform.path.acceleration is None and uniform.metrics["acceleration_limits"] is None
    traj = limited.path.to_joint_trajectory()
    assert np.all(traj["velocities"] == 0.0)
    ts, pos, vel = limited.path.sample(0.01)
    assert np.all(np.diff(ts) > 0) and np.abs(vel[-1]).max() == 0.0
    # Finite differences of the sampled positions (equal steps only) keep the limits.
    dt = 0.01
    even = np.isclose(np.diff(ts), dt)
    fd_v = np.diff(pos, axis=0) / dt
    assert np.all(np.abs(fd_v[even]) <= LIMITS * (1 + 1e-6))
    both = even[1:] & even[:-1]
    fd_a = np.diff(fd_v, axis=0) / dt
    assert np.all(np.abs(fd_a[both]) <= ACC * (1 + 1e-6) + 1e-9)
    doc = json.loads(json.dumps(limited.to_dict()))
    assert doc["path"]["acceleration"] == ACC.tolist()
    # The trace a viewer replays is timed by the same rule: its robot poses at each frame's
    # time are those of the trajectory (checked above against the profile derived here).
    trace = limited.trace()
    ts = np.array([f["t"] for f in trace["frames"]])
    link = next(k for k in trace["frames"][0]["poses"] if k.startswith("robot/"))
    index = [lk.name for lk in limited.robot.links].index(link.split("/", 1)[1])
    want = np.asarray(limited.robot.core().link_poses_xyzq(np.ascontiguousarray(limited.path.at(ts)[0])))[:, index]
    got = np.array([f["poses"][link] for f in trace["frames"]])
    assert np.allclose(got, want, atol=1e-9)


@pytest.mark.parametrize(
    "value,field",
    [
        (0.0, "acceleration[0]"),
        (-1.0, "acceleration[0]"),
        (math.nan, "acceleration[0]"),
        ([1.0, 2.0], "acceleration"),
        ("fast", "acceleration"),
        ([[1.0, 2.0, 3.0]], "acceleration"),
        (math.inf, "acceleration"),
        ([1.0, -2.0, 3.0], "acceleration[1]"),
        (1e-300, "acceleration = 1.000e-300"),  # ramps longer than any horizon the planners can span
    ],
)
def test_bad_acceleration_is_a_config_error_naming_the_field(problem, value, field):
    rm, planner = problem
    with pytest.raises(mp.ConfigError) as e:
        planner.plan(obstacles(rm.scene), acceleration=value)
    assert field in str(e.value)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(acc=st.lists(st.floats(0.3, 12.0), min_size=3, max_size=3), seed=st.integers(0, 50), wait=st.booleans())
def test_any_limits_give_valid_deterministic_plans(problem, acc, seed, wait):
    rm, planner = problem
    obs = mp.MovingObstacles.random(rm, 3, seed=seed, body=mp.Robot.free_box((0.2, 0.2, 0.2)), speed=0.5, avoid=START)
    a = planner.plan(obs, acceleration=acc, wait=wait)
    b = planner.plan(obs, acceleration=acc, wait=wait)
    assert a.success == b.success
    if not a.success:
        return
    assert np.array_equal(a.path.configs, b.path.configs) and np.array_equal(a.path.times, b.path.times)
    assert_rest_to_rest_within(a, np.asarray(acc), LIMITS)


@pytest.mark.parametrize("acc", [1e12, 1e300, [math.inf, math.inf, 0.3]])
def test_huge_limits_and_barely_moving_dofs_give_continuous_exact_motions(house, acc):
    """A limited DOF that barely moves (or a huge limit) makes the profile's acceleration huge:
    the motion is then nearly uniform, continuous, within the speed and without NaN (a
    cancellation in the profile's peak once made it jump; found in review)."""
    rm = mp.Roadmap.build(house.scene, house.robot, samples=500, seed=1)
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    r = planner.plan(mp.MovingObstacles.random(rm, 4, seed=1, avoid=house.start), acceleration=acc)
    assert r.success, r.reason
    p = r.path
    for d, dep, dur in motions(p):
        n = 2000
        pos, vel = p.at(dep + np.linspace(0.0, dur, n + 1))
        assert np.isfinite(pos).all() and np.isfinite(vel).all()
        step = np.abs(np.diff(pos, axis=0)).max(axis=0)
        dd = np.abs(d)
        dd[2] = min(dd[2], 2 * math.pi - dd[2])  # the heading turns the short way
        assert np.all(step <= 2.0 * dd / n + 1e-9), f"a jump along the motion: {step} for {dd}"
        assert np.linalg.norm(vel * np.asarray(rm.space["weights"]), axis=1).max() <= r.metrics["speed"] * (1 + 1e-6)
    # A motion of the heading by 1e-12 rad under a 0.3 rad/s^2 limit (x and y unlimited).
    q = np.array([[0.0, 0.0, 0.5], [10.0, 0.0, 0.5 + 1e-12]])
    t = np.array([0.0, 10.0])
    tiny = dataclasses.replace(p, configs=q, times=t, departures=t.copy(), acceleration=np.array([math.inf, math.inf, 0.3]))
    pos, vel = tiny.at(np.linspace(0.0, 10.0, 11))
    assert np.allclose(pos[:, 0], np.linspace(0.0, 10.0, 11), atol=1e-6) and np.allclose(vel[1:-1, 0], 1.0, atol=1e-6)


def test_the_online_planner_and_the_closed_loop_refuse_acceleration_limits_they_would_not_keep(problem):
    rm, planner = problem
    obs = obstacles(rm.scene)
    with pytest.raises(mp.ConfigError, match="^acceleration = 2.0: the online planner"):
        planner.online(obs, acceleration=2.0)
    with pytest.raises(mp.ConfigError, match="^acceleration = 2.0: closed-loop execution"):
        mp.Execution(planner, obs, acceleration=2.0)
