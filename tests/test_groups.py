"""SRDF planning groups and locked joints (Robot.from_urdf(group=, locked=, group_state=)).

The core tests use a synthetic dual-arm URDF + SRDF written to tmp_path (boxes and cylinders:
a lifting torso, two 3-joint arms, a tool on a fixed joint, a gripper with a mimic finger);
the real robots of example-robot-data (PR2, Baxter) are tried at the end, skipped when the
package is absent."""

from __future__ import annotations

import glob
import os
import site
import sysconfig

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import morseplan as mp
from morseplan import scenefile
from morseplan.errors import RobotError, SceneError


def _arm(side: str, y: float, j3: str = "revolute") -> str:
    s = side
    lim3 = "" if j3 == "continuous" else '<limit lower="-2.0" upper="2.0" effort="1" velocity="1"/>'
    return f"""
  <link name="{s}_link1"><collision><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision></link>
  <link name="{s}_link2"><collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.06 0.06"/></geometry></collision></link>
  <link name="{s}_link3"><collision><origin xyz="0.125 0 0"/><geometry><box size="0.25 0.05 0.05"/></geometry></collision></link>
  <link name="{s}_tool"><collision><geometry><box size="0.04 0.08 0.03"/></geometry></collision></link>
  <link name="{s}_finger_a"><collision><origin xyz="0.03 0.02 0"/><geometry><box size="0.04 0.01 0.02"/></geometry></collision></link>
  <link name="{s}_finger_b"><collision><origin xyz="0.03 -0.02 0"/><geometry><box size="0.04 0.01 0.02"/></geometry></collision></link>
  <joint name="{s}_j1" type="revolute"><parent link="torso"/><child link="{s}_link1"/><origin xyz="0 {y} 0.85"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="{s}_j2" type="revolute"><parent link="{s}_link1"/><child link="{s}_link2"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="1" velocity="1"/></joint>
  <joint name="{s}_j3" type="{j3}"><parent link="{s}_link2"/><child link="{s}_link3"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>{lim3}</joint>
  <joint name="{s}_tool_joint" type="fixed"><parent link="{s}_link3"/><child link="{s}_tool"/><origin xyz="0.25 0 0"/></joint>
  <joint name="{s}_grip" type="prismatic"><parent link="{s}_tool"/><child link="{s}_finger_a"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="{s}_grip_mimic" type="prismatic"><parent link="{s}_tool"/><child link="{s}_finger_b"/><axis xyz="0 1 0"/><limit lower="-0.04" upper="0" effort="1" velocity="1"/><mimic joint="{s}_grip" multiplier="-1" offset="0"/></joint>
"""


URDF = f"""<?xml version="1.0"?>
<robot name="dual">
  <link name="base_link"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.5 0.5 0.1"/></geometry></collision></link>
  <link name="torso"><collision><origin xyz="0 0 0.45"/><geometry><box size="0.2 0.4 0.7"/></geometry></collision></link>
  <joint name="torso_lift" type="prismatic"><parent link="base_link"/><child link="torso"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-0.1" upper="0.2" effort="1" velocity="1"/></joint>
  {_arm("l", 0.3)}
  {_arm("r", -0.3, j3="continuous")}
</robot>
"""

SRDF = """<?xml version="1.0"?>
<robot name="dual">
  <group name="left_arm"><joint name="l_j1"/><joint name="l_j2"/><joint name="l_j3"/><joint name="l_tool_joint"/></group>
  <group name="right_arm"><chain base_link="torso" tip_link="r_tool"/></group>
  <group name="left_gripper"><link name="l_finger_a"/><link name="l_finger_b"/><link name="l_tool"/></group>
  <group name="half_gripper"><link name="l_finger_b"/></group>
  <group name="arms"><group name="right_arm"/><group name="left_arm"/></group>
  <group name="torso"><joint name="torso_lift"/></group>
  <group name="upper"><group name="arms"/><group name="torso"/><group name="left_gripper"/></group>
  <group name="fixed_only"><joint name="l_tool_joint"/></group>
  <group name="loop_a"><group name="loop_b"/></group>
  <group name="loop_b"><group name="loop_c"/></group>
  <group name="loop_c"><group name="loop_a"/></group>
  <group name="dangling"><group name="nonexistent"/></group>
  <group name="cross"><chain base_link="l_link2" tip_link="r_link2"/></group>
  <group_state name="home" group="arms">
    <joint name="l_j1" value="0.5"/><joint name="l_j2" value="-0.4"/><joint name="l_j3" value="0.3"/>
    <joint name="r_j1" value="-0.5"/><joint name="r_j2" value="0.4"/><joint name="r_j3" value="4.0"/>
  </group_state>
  <group_state name="tucked" group="left_arm"><joint name="l_j1" value="1.0"/><joint name="l_j2" value="1.0"/><joint name="l_j3" value="1.0"/></group_state>
  <group_state name="tucked" group="right_arm"><joint name="r_j1" value="-1.0"/><joint name="r_j2" value="1.0"/><joint name="r_j3" value="1.0"/></group_state>
  <group_state name="open" group="left_gripper"><joint name="l_grip" value="0.03"/><joint name="l_grip_mimic" value="-0.03"/></group_state>
  <group_state name="ghost" group="torso"><joint name="no_such_joint" value="0"/></group_state>
  <group_state name="too_high" group="torso"><joint name="torso_lift" value="0.5"/></group_state>
  <disable_collisions link1="base_link" link2="torso"/>
</robot>
"""

ALL = ["torso_lift", "l_j1", "l_j2", "l_j3", "l_grip", "r_j1", "r_j2", "r_j3", "r_grip"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("dual")
    (d / "dual.urdf").write_text(URDF)
    (d / "dual.srdf").write_text(SRDF)
    return str(d / "dual.urdf"), str(d / "dual.srdf")


@pytest.fixture(scope="module")
def full(files):
    return mp.Robot.from_urdf(files[0], srdf=files[1])


def load(files, **kw):
    return mp.Robot.from_urdf(files[0], srdf=files[1], **kw)


def full_config(robot_full, values):
    """The full robot's configuration with the given joint values (0 elsewhere)."""
    return np.array([values.get(n, 0.0) for n in robot_full.dof_names])


def pair_names(robot):
    names = [l.name for l in robot.links]
    return {tuple(sorted((names[a], names[b]))) for a, b in robot.core().self_collision_pairs}


def test_the_fixture_robot_is_what_the_tests_assume(full):
    assert full.dof_names == ALL
    assert full.group is None and full.locked == {}


@pytest.mark.parametrize(
    "group, planned",
    [
        ("left_arm", ["l_j1", "l_j2", "l_j3"]),  # by joints (the fixed tool joint ignored)
        ("right_arm", ["r_j1", "r_j2", "r_j3"]),  # by chain torso -> r_tool
        ("left_gripper", ["l_grip"]),  # by links; the mimic follows its leader
        ("arms", ["l_j1", "l_j2", "l_j3", "r_j1", "r_j2", "r_j3"]),  # subgroups, URDF order
        ("upper", ["torso_lift", "l_j1", "l_j2", "l_j3", "l_grip", "r_j1", "r_j2", "r_j3"]),
        ("cross", ["l_j1", "l_j2", "r_j1", "r_j2"]),  # a chain through the common ancestor
    ],
)
def test_groups_plan_their_joints_in_urdf_order(files, group, planned):
    r = load(files, group=group)
    assert r.group == group
    assert r.dof_names == planned and r.dof == len(planned)
    held = [n for n in ALL if n not in planned]
    assert sorted(r.locked) == sorted(held + [f"{n}_mimic" for n in held if n.endswith("_grip")])


def test_held_joints_default_to_zero_clamped_into_their_limits(files, tmp_path):
    r = load(files, group="left_arm")
    assert r.locked == {"torso_lift": 0.0, "l_grip": 0.0, "l_grip_mimic": 0.0, "r_j1": 0.0, "r_j2": 0.0, "r_j3": 0.0, "r_grip": 0.0, "r_grip_mimic": 0.0}
    # A joint whose range excludes 0 is held at its nearest limit.
    shifted = tmp_path / "shifted.urdf"
    shifted.write_text(URDF.replace('lower="-0.1" upper="0.2"', 'lower="0.05" upper="0.2"'))
    assert mp.Robot.from_urdf(str(shifted), srdf=files[1], group="arms").locked["torso_lift"] == 0.05


def test_locked_values_and_group_states(files, full):
    r = load(files, group="left_arm", group_state="home", locked={"r_j2": 0.1, "l_grip": 0.02})
    assert r.locked["r_j1"] == -0.5 and r.locked["r_j3"] == 4.0  # from the state (continuous: any value)
    assert r.locked["r_j2"] == 0.1  # locked= wins over the state
    assert r.locked["l_grip"] == 0.02 and r.locked["l_grip_mimic"] == -0.02  # mimic: -1 * v + 0
    assert r.locked["torso_lift"] == 0.0  # in neither: 0 clamped
    # The state's values for the group's own joints are not used: they are planned.
    assert r.dof_names == ["l_j1", "l_j2", "l_j3"]
    q = np.array([0.2, -0.3, 0.7])
    values = dict(r.locked, l_j1=0.2, l_j2=-0.3, l_j3=0.7)
    np.testing.assert_allclose(r.link_poses(q), full.link_poses(full_config(full, values)), atol=1e-12)
    # A state of one group can hold the joints of another: "GROUP/NAME" when the name is shared.
    t = load(files, group="left_arm", group_state="right_arm/tucked")
    assert (t.locked["r_j1"], t.locked["r_j2"], t.locked["r_j3"]) == (-1.0, 1.0, 1.0)


def test_locked_without_a_group_plans_the_rest(files, full):
    r = mp.Robot.from_urdf(files[0], locked={"torso_lift": 0.15, "r_grip": 0.01})
    assert r.group is None
    assert r.locked == {"torso_lift": 0.15, "r_grip": 0.01, "r_grip_mimic": -0.01}
    assert r.dof_names == [n for n in ALL if n not in ("torso_lift", "r_grip")]


def test_locked_links_stay_where_they_are_set(files):
    r = load(files, group="left_arm", locked={"r_j1": 0.4, "r_j2": -0.5})
    names = [l.name for l in r.links]
    a, b = r.link_poses([0.0, 0.0, 0.0]), r.link_poses([1.0, -1.0, 1.5])
    for n in ("torso", "r_link1", "r_link2", "r_link3", "r_finger_b"):
        np.testing.assert_array_equal(a[names.index(n)], b[names.index(n)])
    assert not np.allclose(a[names.index("l_link3")], b[names.index("l_link3")])


@settings(max_examples=40, deadline=None)
@given(
    locked=st.fixed_dictionaries(
        {"torso_lift": st.floats(-0.1, 0.2), "r_j1": st.floats(-1.5, 1.5), "r_j2": st.floats(-1.2, 1.2), "r_j3": st.floats(-10, 10), "r_grip": st.floats(0, 0.04), "l_grip": st.floats(0, 0.04)}
    ),
    planned=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)
def test_locked_link_poses_are_the_full_robots_at_the_same_values(files, full, locked, planned):
    r = load(files, group="left_arm", locked=locked)
    values = dict(r.locked, l_j1=planned[0], l_j2=planned[1], l_j3=planned[2])
    np.testing.assert_allclose(r.link_poses(planned), full.link_poses(full_config(full, values)), atol=1e-9)


def test_robot_copies_keep_the_selection(files):
    r = load(files, group="right_arm", locked={"l_j1": 0.3})
    for c in (r.simplified(), r.spherized(0.02)):
        assert c.group == "right_arm" and c.locked == r.locked and c.dof_names == r.dof_names


def test_locked_joints_are_not_welds_for_self_collision(files, full):
    """Links that no longer move relative to each other are not checked against each other;
    every other pair is checked as with the joints free: a held joint is not a weld, so the
    planned arm's first link is still checked against the locked arm beside it."""
    r = load(files, group="left_arm")  # torso and the whole right arm: one rigid group
    before, after = pair_names(full), pair_names(r)
    assert after < before
    rigid = {"base_link", "torso", "r_link1", "r_link2", "r_link3", "r_tool", "r_finger_a", "r_finger_b"}
    # Inside the rigid group: no pair left (torso/r_link2 was checked before locking).
    assert ("r_link2", "torso") in before
    assert not any(a in rigid and b in rigid for a, b in after)
    # Every pair between a planned link and a locked one that was checked before still is.
    planned = {"l_link1", "l_link2", "l_link3", "l_tool", "l_finger_a", "l_finger_b"}
    lost = {p for p in before - after if (p[0] in planned) != (p[1] in planned)}
    assert not lost, lost
    assert ("l_link1", "r_link3") in after
    # A locked joint's own two links were never a checked pair (parent and child).
    assert ("r_link1", "torso") not in before


def _err(files, match, field=None, **kw):
    with pytest.raises(RobotError, match=match) as e:
        load(files, **kw)
    if field is not None:
        assert e.value.field == field
    return e.value


def test_bad_groups_are_typed_errors(files):
    e = _err(files, "left_arm", field="group", group="left_ram")
    assert "right_arm" in str(e) and e.value == "left_ram"
    _err(files, r"cycle: loop_a -> loop_b -> loop_c -> loop_a", group="loop_a")
    _err(files, "nonexistent", group="dangling")
    _err(files, "l_grip_mimic.*mimics joint 'l_grip'.*not in the group", field="group", group="half_gripper")
    _err(files, "no movable joints", group="fixed_only")
    with pytest.raises(RobotError, match="needs srdf"):
        mp.Robot.from_urdf(files[0], group="left_arm")
    _err(files, "must be a group name", group=3)


def test_bad_group_states_are_typed_errors(files):
    _err(files, "no such group_state.*home", field="group_state", group="left_arm", group_state="away")
    _err(files, "several groups.*left_arm/tucked.*right_arm/tucked", group="torso", group_state="tucked")
    _err(files, "no_such_joint", group="left_arm", group_state="ghost")
    _err(files, r"0\.5.*limits \[-0\.1, 0\.2\]", group="left_arm", group_state="too_high")
    _err(files, "needs group=", group_state="home")


def test_bad_locked_values_are_typed_errors(files):
    e = _err(files, "joint 'l_j2' is in group 'left_arm'; remove it from locked or choose another group", field="locked", group="left_arm", locked={"l_j2": 0.1})
    assert e.value == "l_j2"
    e = _err(files, r"r_j1.*2\.0.*limits \[-1\.5, 1\.5\]", group="left_arm", locked={"r_j1": 2.0})
    assert e.field == "locked['r_j1']" and e.value == 2.0
    _err(files, "did you mean .*'r_j1'", field="locked", group="left_arm", locked={"r_j": 0.0})
    _err(files, "fixed joint", locked={"l_tool_joint": 0.0})
    _err(files, "mimics joint 'l_grip': lock 'l_grip' instead", locked={"l_grip_mimic": 0.0})
    _err(files, "must be a number", locked={"r_j1": "0.3"})
    _err(files, "must be a number", locked={"r_j1": True})
    _err(files, "finite", locked={"r_j3": float("nan")})
    _err(files, "mapping", locked=[("r_j1", 0.0)])
    _err(files, "nothing is left to plan", locked=dict.fromkeys(ALL, 0.0))


def test_a_mimic_pushed_out_of_its_limits_names_both_joints(files, tmp_path):
    narrow = tmp_path / "narrow.urdf"
    narrow.write_text(URDF.replace('lower="-0.04" upper="0"', 'lower="-0.02" upper="0"', 1))
    with pytest.raises(RobotError, match=r"l_grip.*mimic joint 'l_grip_mimic'.*limits \[-0\.02, 0"):
        mp.Robot.from_urdf(str(narrow), locked={"l_grip": 0.03})
    # The default (0 clamped) respects the mimic's limits too.
    assert mp.Robot.from_urdf(str(narrow), srdf=files[1], group="arms").locked["l_grip"] == 0.0


def test_a_small_roadmap_plans_for_the_group(files):
    r = load(files, group="left_arm", group_state="home")
    scene = mp.Scene([-1.5, -1.5, -0.1], [1.5, 1.5, 2.0], name="two boxes")
    scene.add_box("crate", [0.2, 0.2, 0.2], mp.geometry.pose([0.45, 0.6, 0.6]))
    scene.add_box("post", [0.1, 0.1, 0.5], mp.geometry.pose([-0.4, 0.3, 0.25]))
    rm = mp.Roadmap.build(scene, r, samples=300, seed=1, topology=False)
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([0.9, -0.5, 0.8])
    assert rm.is_valid(start) and rm.is_valid(goal)
    path = rm.query(start, goal)
    assert path.configs.shape[1] == 3
    np.testing.assert_allclose(path.configs[0], start) and np.testing.assert_allclose(path.configs[-1], goal)


# -- scene files


def _scene_doc(files, **robot):
    return {"kind": "urdf", "file": os.path.basename(files[0]), "srdf": os.path.basename(files[1]), **robot}


def test_scene_file_robot_takes_group_locked_and_group_state(files):
    base = os.path.dirname(files[0])
    r = scenefile.robot_from_dict(_scene_doc(files, group="left_arm", group_state="home", locked={"r_j2": 0.1}), base)
    assert r.group == "left_arm" and r.dof_names == ["l_j1", "l_j2", "l_j3"] and r.locked["r_j2"] == 0.1 and r.locked["r_j1"] == -0.5


@pytest.mark.parametrize(
    "extra, field",
    [
        ({"group": 3}, "robot.group"),
        ({"group_state": ["home"]}, "robot.group_state"),
        ({"locked": [["r_j1", 0.1]]}, "robot.locked"),
        ({"locked": {"r_j1": "0.1"}}, "robot.locked.r_j1"),
        ({"locked": {"r_j1": True}}, "robot.locked.r_j1"),
        ({"grup": "left_arm"}, "robot.grup"),
    ],
)
def test_scene_file_robot_fields_are_type_checked(files, extra, field):
    with pytest.raises(SceneError) as e:
        scenefile.robot_from_dict(_scene_doc(files, **extra), os.path.dirname(files[0]))
    assert e.value.field == field


def test_scene_file_robot_errors_from_the_srdf_are_robot_errors(files):
    with pytest.raises(RobotError, match="left_ram"):
        scenefile.robot_from_dict(_scene_doc(files, group="left_ram"), os.path.dirname(files[0]))


# -- real robots (example-robot-data), kept tiny: their meshes are slow in the current core


def _robots_dir():
    roots = list(site.getsitepackages()) + [sysconfig.get_paths()["purelib"]]
    for r in roots:
        hits = glob.glob(os.path.join(r, "cmeel.prefix", "share", "example-robot-data", "robots"))
        if hits:
            return hits[0]
    pytest.skip("example-robot-data not installed: pip install example-robot-data")


def _plan(robot, q0, q1):
    """A 300-sample roadmap of the robot as loaded (its meshes as convex pieces) among two
    boxes, and a query between two free configurations."""
    scene = mp.Scene([-2, -2, -0.5], [2, 2, 2.5], name="two boxes")
    scene.add_box("far_box", [0.2, 0.2, 0.2], mp.geometry.pose([1.6, 1.6, 0.2]))
    scene.add_box("other_box", [0.2, 0.2, 0.2], mp.geometry.pose([-1.6, 1.6, 0.2]))
    rm = mp.Roadmap.build(scene, robot, samples=300, seed=1, topology=False)
    assert rm.is_valid(q0) and rm.is_valid(q1), "the chosen configurations are free"
    path = rm.query(q0, q1)
    assert path is not None and path.configs.shape[1] == robot.dof
    np.testing.assert_allclose(path.configs[0], q0)
    np.testing.assert_allclose(path.configs[-1], q1)


def _assert_links_still(robot, q0, q1, planned_prefix):
    """Links below no planned joint keep their pose; the planned joints' links are all named
    with planned_prefix (and move)."""
    moves = set()
    for j in robot.joints:  # parents are listed before children in a URDF's breadth-first links
        if j.type != "fixed" or j.parent in moves:
            moves.add(j.child)
    for _ in robot.joints:  # joints in any order: propagate to a fixed point
        moves |= {j.child for j in robot.joints if j.parent in moves}
    names = [l.name for l in robot.links]
    a, b = robot.link_poses(q0), robot.link_poses(q1)
    assert moves and all(names[i].startswith(planned_prefix) for i in moves)
    still = [i for i in range(len(names)) if i not in moves]
    assert len(still) > 10
    for i in still:
        np.testing.assert_array_equal(a[i], b[i], err_msg=names[i])


def test_pr2_right_arm_by_group(tmp_path):
    d = os.path.join(_robots_dir(), "pr2_description")
    r = mp.Robot.from_urdf(os.path.join(d, "urdf", "pr2.urdf"), srdf=os.path.join(d, "srdf", "pr2.srdf"), group="right_arm", group_state="tuck_left_arm")
    assert r.dof_names == ["r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_forearm_roll_joint", "r_elbow_flex_joint", "r_wrist_flex_joint", "r_wrist_roll_joint"]
    assert r.locked["l_elbow_flex_joint"] == -1.68339
    q0, q1 = np.zeros(7), np.array([-0.5, 0.3, -0.5, 0.5, -0.6, -0.5, 0.5])
    _assert_links_still(r, q0, q1, "r_")
    _plan(r, q0, q1)


def test_baxter_left_arm_by_group(tmp_path):
    d = os.path.join(_robots_dir(), "baxter_description")
    # baxter_manipulation.srdf has only a whole_body group, with joint names ("baxter/left_s0")
    # that the URDF does not use ("left_s0"): its disabled pairs are used, the group is ours.
    pairs = [l for l in open(os.path.join(d, "srdf", "baxter_manipulation.srdf")) if "disable_collisions" in l]
    srdf = tmp_path / "baxter.srdf"
    srdf.write_text('<robot name="baxter"><group name="left_arm"><chain base_link="torso" tip_link="left_gripper"/></group>' + "".join(pairs) + "</robot>")
    urdf = os.path.join(d, "urdf", "baxter.urdf")
    with pytest.raises(RobotError, match="baxter/head_pan"):
        mp.Robot.from_urdf(urdf, srdf=os.path.join(d, "srdf", "baxter_manipulation.srdf"), group="whole_body")
    r = mp.Robot.from_urdf(urdf, srdf=str(srdf), group="left_arm", locked={"right_s1": -0.5})
    assert r.dof_names == ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]
    q0, q1 = np.zeros(7), np.array([0.3, -0.3, 0.3, 0.5, 0.3, 0.3, 0.3])
    _assert_links_still(r, q0, q1, ("left_", "l_gripper"))
    _plan(r, q0, q1)
