"""Articulated arms: standard spherized URDFs with SRDFs load and plan, mimic joints, the sphere
cover, and every returned arm path re-checked by tests/arm_check.py (own URDF reader, own
kinematics, exact sphere distances; nothing shared with the core)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import morseplan as mp
from arm_check import Arm, Checker, densify, moving_boxes
from independent import body_configs_at
from morseplan.errors import RobotError

DATA = os.path.join(os.path.dirname(mp.__file__), "data")
URDF = os.path.join(DATA, "arm.urdf")
SRDF = os.path.join(DATA, "arm.srdf")
SCENE = os.path.join(DATA, "arm.json")


@pytest.fixture(scope="module")
def arm():
    return mp.scenes.load("arm")


@pytest.fixture(scope="module")
def arm_roadmap(arm):
    # A small roadmap whose start and goal are joined (seed 3), certified (the default).
    return mp.Roadmap.build(arm.scene, arm.robot, samples=2000, seed=3)


def pair_names(robot):
    names = [l.name for l in robot.links]
    return [(names[a], names[b]) for a, b in robot.core().self_collision_pairs]


def test_spherized_urdf_with_zero_axis_fixed_joints_and_an_srdf_loads():
    text = open(URDF).read()
    assert '<axis xyz="0 0 0"/>' in text and "<mimic" in text, "the file exercises what the test is about"
    r = mp.Robot.from_urdf(URDF, srdf=SRDF)
    assert r.dof == 7
    assert r.core().num_spheres == 61
    names = [l.name for l in r.links]
    assert all(r.core().sphere_links[names.index(n)] for n in ("link1", "link5", "hand"))
    plain = set(pair_names(mp.Robot.from_urdf(URDF)))
    with_srdf = set(pair_names(r))
    disabled = set(mp.robot.read_srdf_disabled_pairs(SRDF))
    assert with_srdf < plain
    assert not any((a, b) in with_srdf or (b, a) in with_srdf for a, b in disabled)


def test_srdf_problems_are_typed_errors(tmp_path):
    bad = tmp_path / "bad.srdf"
    bad.write_text('<robot name="x"><disable_collisions link1="link1" link2="gripper_9"/></robot>')
    with pytest.raises(RobotError, match="gripper_9"):
        mp.Robot.from_urdf(URDF, srdf=str(bad))
    bad.write_text("<robot><disable_collisions link1=")
    with pytest.raises(RobotError, match="malformed"):
        mp.Robot.from_urdf(URDF, srdf=str(bad))
    with pytest.raises(RobotError, match="not found"):
        mp.Robot.from_urdf(URDF, srdf=str(tmp_path / "missing.srdf"))


MIMIC_URDF = """<?xml version="1.0"?>
<robot name="gripper">
  <link name="base"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <link name="palm"><collision><origin xyz="0 0 0.05"/><geometry><sphere radius="0.04"/></geometry></collision></link>
  <link name="left"><collision><origin xyz="0 0.01 0.02"/><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="right"><collision><origin xyz="0 -0.01 0.02"/><geometry><sphere radius="0.01"/></geometry></collision></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="palm"/><origin xyz="0 0 0.1" rpy="0.2 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="left_slide" type="prismatic"><parent link="palm"/><child link="left"/><origin xyz="0 0.02 0.1"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="right_slide" type="prismatic"><parent link="palm"/><child link="right"/><origin xyz="0 -0.02 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-0.04" upper="0" effort="1" velocity="1"/><mimic joint="left_slide" multiplier="-1" offset="0.001"/></joint>
</robot>
"""


def test_mimic_joints_follow_the_joint_they_name(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(MIMIC_URDF)
    r = mp.Robot.from_urdf(str(path))
    assert r.dof == 2 and r.dof_names == ["turn", "left_slide"]
    ref = Arm(str(path))
    names = [l.name for l in r.links]
    for q in ([0.3, 0.02], [-1.2, 0.035], [2.0, 0.0]):
        ours = r.link_poses(q)
        theirs = ref.link_poses(np.array([q]))
        for link in ("palm", "left", "right"):
            assert np.allclose(ours[names.index(link)], theirs[link][0], atol=1e-12), link
    # In the palm's frame, the right finger moves opposite to the left one, as the mimic says.
    poses = r.link_poses([0.0, 0.03])
    rel = np.linalg.inv(poses[names.index("palm")]) @ poses[names.index("right")]
    assert rel[1, 3] == pytest.approx(-0.02 - 0.03 + 0.001)


def test_mimic_limits_narrow_the_joint_they_follow(tmp_path):
    """right_slide = -left_slide + 0.001 within [-0.02, 0]: left_slide within [0.001, 0.021] of
    its [0, 0.04], in the roadmap's space and every vertex; limits no value meets: RobotError."""
    path = tmp_path / "gripper.urdf"
    path.write_text(MIMIC_URDF.replace('lower="-0.04" upper="0"', 'lower="-0.02" upper="0"'))
    scene = mp.Scene([-1, -1, -1], [1, 1, 1])
    rm = mp.Roadmap.build(scene, mp.Robot.from_urdf(str(path)), samples=200, seed=1)
    lower, upper = rm.space["lower"], rm.space["upper"]
    assert lower[1] == pytest.approx(0.001) and upper[1] == pytest.approx(0.021)
    right = -rm.vertices()[:, 1] + 0.001
    assert len(right) > 50 and right.min() >= -0.02 - 1e-12 and right.max() <= 1e-12
    path.write_text(MIMIC_URDF.replace('lower="-0.04" upper="0"', 'lower="-0.3" upper="-0.2"'))
    with pytest.raises(RobotError, match="left_slide' in \\[0, 0.04\\]: no value of this joint keeps every joint that mimics it"):
        mp.Roadmap.build(scene, mp.Robot.from_urdf(str(path)), samples=50, seed=1)


def recheck(result, factor: float = 10.0, speed: float = 0.3) -> int:
    """Colliding configurations of a result's path at `factor` times finer than the resolution,
    with the moving cubes where its trajectories put them."""
    rm = result.roadmap
    chk = Checker(URDF, SCENE, pair_names(rm.robot))
    res = min(rm.space["resolution"])
    # The path as a function of time: a wait is its waypoint repeated, sampled in time while
    # the cubes move (at most `speed` per second).
    configs, times = result.path.timed_waypoints()
    dense, times = densify(configs, times, res, factor, wait_step=res / factor / speed)
    doc = result.to_dict()
    boxes = moving_boxes(doc, [0.08, 0.08, 0.08], times, body_configs_at) if doc["obstacles"] else []
    return int(chk.colliding(dense, boxes).sum())


def test_static_arm_paths_are_valid_independently(arm, arm_roadmap):
    p = arm_roadmap.query(arm.start, arm.goal)
    assert p.success, p.reason
    chk = Checker(URDF, SCENE, pair_names(arm.robot))
    dense, _ = densify(p.configs, np.zeros(len(p.configs)), min(arm_roadmap.space["resolution"]), 10.0)
    assert len(dense) > 100
    assert not chk.colliding(dense).any()
    # The independent checker sees collisions where there are some (it can fail).
    assert chk.colliding(np.array([arm.start * 0.0 + np.array([0.0, 1.6, 0.0, -0.1, 0.0, 3.0, 0.0])])).any()


@pytest.mark.parametrize("planner", ["t2", "replan"])
def test_arm_among_moving_cubes_is_valid_independently(arm, arm_roadmap, planner):
    body, bounds = arm.obstacle_robot, arm.obstacle_bounds
    qp = mp.RecoveryPlanner(arm_roadmap, arm.start, arm.goal)
    solved = 0
    for seed in (1, 2):
        obstacles = mp.MovingObstacles.random(arm_roadmap, 6, seed=seed, speed=0.3, body=body, avoid=arm.start, bounds=bounds)
        result = qp.plan(obstacles, planner, speed=0.3)
        if result.success:
            solved += 1
            assert recheck(result) == 0
    assert solved >= 1


def test_spherized_is_an_opt_in_conservative_cover():
    tab = mp.scenes.load("pipes")
    before = [list(l.geometry) for l in tab.robot.links]
    s = tab.robot.spherized(0.05)
    assert [list(l.geometry) for l in tab.robot.links] == before, "the original robot is left as it was"
    assert tab.robot.approximation is None
    a = s.approximation
    assert a["kind"] == "sphere cover" and 0 < a["max_excess"] <= 0.05 and a["spheres"] > 10
    assert all(s.core().sphere_links[i] or not l.geometry for i, l in enumerate(s.links))
    exact = mp.Roadmap.build(tab.scene, tab.robot, samples=20, seed=0, topology=False)
    cover = mp.Roadmap.build(tab.scene, s, samples=20, seed=0, topology=False)
    rng = np.random.default_rng(0)
    lo, hi = np.array(exact.space["lower"]), np.array(exact.space["upper"])
    both = 0
    for _ in range(300):
        q = lo + rng.random(len(lo)) * (hi - lo)
        if cover.is_valid(q):
            assert exact.is_valid(q), "what the cover accepts, the robot accepts"
            both += 1
    assert both > 5
