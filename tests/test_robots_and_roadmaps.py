"""Robots and roadmaps: solid collision, roadmap building, static queries, determinism and the
typed errors for bad input."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import morseplan as mp
from independent import count_collisions, forward_kinematics
from morseplan import ConfigError, QueryError, RobotError, SceneError


def corridor_scene() -> mp.Scene:
    s = mp.Scene((-10, -10, -1), (10, 10, 1), name="corridor", planar=True)
    s.add_box("wall_n", (2, 16, 2), mp.pose((0, 6, 0)))
    s.add_box("wall_s", (2, 6, 2), mp.pose((0, -7, 0)))
    return s


# ----------------------------------------------------------------------------- solid obstacles


def test_link_entirely_inside_a_mesh_obstacle_collides():
    """Obstacles are solid: a small robot wholly inside a closed (non-convex) mesh collides,
    although it touches none of the mesh's triangles."""
    outline = [(0, 0), (8, 0), (8, 2), (2, 2), (2, 8), (0, 8)]  # an L: not convex
    v = [(x, y, z) for z in (-1.0, 1.0) for x, y in outline]
    n = len(outline)
    f = [[0, 2, 1], [0, 3, 2], [0, 4, 3], [0, 5, 4]]
    f += [[a + n, b + n, c + n] for a, c, b in f]
    for i in range(n):
        j = (i + 1) % n
        f += [[i, j, j + n], [i, j + n, i + n]]
    scene = mp.Scene((-5, -5, -1), (12, 12, 1), planar=True)
    scene.add_mesh("L", (np.array(v), np.array(f)))
    assert scene.core().piece_kinds() == ["mesh"]
    robot = mp.Robot.planar_box((0.5, 0.5, 0.5))
    rm = mp.Roadmap.build(scene, robot, samples=50, seed=0, topology=False)
    assert not rm.is_valid([1.0, 5.0, 0.3]), "inside the L's arm"
    assert not rm.is_valid([6.0, 1.0, 0.0]), "inside the L's foot"
    assert rm.is_valid([5.0, 5.0, 0.0]), "in the notch of the L: outside"
    assert rm.is_valid([-3.0, -3.0, 0.0])


def test_box_meshes_become_exact_boxes_and_stay_solid():
    import trimesh

    scene = mp.Scene((-5, -5, -5), (5, 5, 5))
    scene.add_mesh("cube", trimesh.creation.box(extents=(4, 4, 4)))
    assert scene.core().piece_kinds() == ["box"]
    robot = mp.Robot.free_box((0.2, 0.2, 0.2))
    rm = mp.Roadmap.build(scene, robot, samples=20, seed=0, topology=False)
    assert not rm.is_valid([0, 0, 0, 0.1, 0.2, 0.3])
    assert rm.is_valid([3.5, 3.5, 3.5, 0, 0, 0])


# ----------------------------------------------------------------------------- roadmap and queries


def test_static_query_is_collision_free_by_an_independent_check():
    scene = corridor_scene()
    robot = mp.Robot.planar_box((1.6, 0.8, 1.0))
    rm = mp.Roadmap.build(scene, robot, samples=1500, seed=2)
    path = rm.query([-6, 0, 0], [6, 1, 1.0])
    assert path.success, path.reason
    assert np.allclose(path.configs[0], [-6, 0, 0]) and np.allclose(path.configs[-1], [6, 1, 1.0])
    assert count_collisions(scene, robot, path.configs, rm.space["resolution"]) == 0
    assert path.length >= rm.distance([-6, 0, 0], [6, 1, 1.0]) - 1e-9


def test_same_seed_same_roadmap_and_path_other_seed_differs():
    scene = corridor_scene()
    robot = mp.Robot.planar_box((1.6, 0.8, 1.0))
    a = mp.Roadmap.build(scene, robot, samples=800, seed=5)
    b = mp.Roadmap.build(scene, robot, samples=800, seed=5)
    c = mp.Roadmap.build(scene, robot, samples=800, seed=6)
    assert np.array_equal(a.vertices(), b.vertices())
    assert np.array_equal(a.edges(), b.edges())
    assert not np.array_equal(a.vertices(), c.vertices())
    pa, pb = a.query([-6, 0, 0], [6, 1, 0]), b.query([-6, 0, 0], [6, 1, 0])
    assert np.array_equal(pa.configs, pb.configs)


def test_radius_is_chosen_and_reported():
    scene = corridor_scene()
    robot = mp.Robot.planar_box((1.6, 0.8, 1.0))
    auto = mp.Roadmap.build(scene, robot, samples=500, seed=1, topology=False)
    given = mp.Roadmap.build(scene, robot, samples=500, seed=1, radius=1.5, topology=False)
    assert auto.build_stats["radius_auto"] and not given.build_stats["radius_auto"]
    assert auto.radius > 0 and given.radius == 1.5
    assert given.num_edges < auto.num_edges


def test_unreachable_goal_is_a_result_not_an_exception():
    scene = mp.Scene((-10, -10, -1), (10, 10, 1), planar=True)
    scene.add_box("wall", (2, 20, 2))  # splits the world in two
    robot = mp.Robot.planar_box((1.0, 1.0, 1.0))
    rm = mp.Roadmap.build(scene, robot, samples=600, seed=1)
    p = rm.query([-5, 0, 0], [5, 0, 0])
    assert not p.success and "component" in p.reason
    assert rm.diverse_paths([-5, 0, 0], [5, 0, 0]) == []


# ----------------------------------------------------------------------------- robots


def test_free_flying_chain_forward_kinematics_matches_an_independent_one():
    robot = mp.Robot.free_chain()
    assert robot.dof == 9
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-math.pi, math.pi, 6)])
        mine = robot.link_poses(q)
        theirs = forward_kinematics(robot, q)
        assert np.allclose(mine, theirs, atol=1e-9)


def test_free_flying_rigid_body_plans_in_3d():
    scene = mp.Scene((-5, -5, -5), (5, 5, 5))
    scene.add_box("slab", (10, 10, 1), mp.pose((0, 0, 0)))
    scene.add_box("pillar", (1, 1, 10), mp.pose((3, 3, 0)))  # keeps a hole in the slab open...
    scene.obstacles[0].shapes[0].shape = mp.Box((10, 6, 1))  # ... by making the slab narrower
    scene.obstacles[0].pose = mp.pose((0, -2, 0))
    robot = mp.Robot.free_box((0.6, 0.6, 0.6))
    rm = mp.Roadmap.build(scene, robot, samples=1500, seed=4)
    p = rm.query([0, 0, -3, 0, 0, 0], [0, 0, 3, 0, 0, 0])
    assert p.success, p.reason
    assert count_collisions(scene, robot, p.configs, rm.space["resolution"]) == 0


URDF = textwrap.dedent(
    """\
    <?xml version="1.0"?>
    <robot name="two_link">
      <link name="base"><collision><geometry><box size="0.4 0.4 0.2"/></geometry></collision></link>
      <link name="upper">
        <collision><origin xyz="0.5 0 0"/><geometry><box size="1.0 0.1 0.1"/></geometry></collision>
      </link>
      <link name="fore">
        <collision><origin xyz="0.4 0 0"/><geometry><cylinder radius="0.05" length="0.8"/></geometry></collision>
      </link>
      <link name="tool"/>
      <joint name="shoulder" type="revolute">
        <parent link="base"/><child link="upper"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
        <limit lower="-3.0" upper="3.0" effort="1" velocity="1"/>
      </joint>
      <joint name="elbow" type="revolute">
        <parent link="upper"/><child link="fore"/><origin xyz="1.0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/>
      </joint>
      <joint name="flange" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="0.8 0 0"/></joint>
    </robot>
    """
)


def test_urdf_robot_loads_plans_and_matches_independent_kinematics(tmp_path):
    path = tmp_path / "two_link.urdf"
    path.write_text(URDF)
    robot = mp.Robot.from_urdf(path)
    assert robot.dof == 2 and robot.base == "fixed"
    assert [l.name for l in robot.links] == ["base", "upper", "fore", "tool"]
    q = np.array([0.7, -1.1])
    assert np.allclose(robot.link_poses(q), forward_kinematics(robot, q), atol=1e-9)
    # The tool tip of the straight arm sits 1.8 m out along x.
    tip = robot.link_poses([0.0, 0.0])[3]
    assert np.allclose(tip[:3, 3], [1.8, 0, 0.2])
    scene = mp.Scene((-2, -2, -1), (2, 2, 1))
    scene.add_box("post", (0.3, 0.3, 2.0), mp.pose((1.2, 0.0, 0.0)))
    rm = mp.Roadmap.build(scene, robot, samples=600, seed=1)
    p = rm.query([-0.5, 0.0], [0.5, 0.0])
    assert p.success, p.reason
    assert count_collisions(scene, robot, p.configs, rm.space["resolution"]) == 0


def test_self_collision_pairs_skip_adjacent_links():
    robot = mp.Robot.free_chain()
    assert robot.core().self_collision_pairs == [(0, 2), (0, 3), (1, 3)]
    scene = mp.Scene((-10, -10, -10), (10, 10, 10))
    rm = mp.Roadmap.build(scene, robot, samples=30, seed=0, topology=False)
    straight = np.zeros(9)
    folded = np.array([0, 0, 0, 0, 0, 0, 3.0, 3.0, 0.0])  # link 2 folds back onto link 0
    assert rm.is_valid(straight)
    assert not rm.is_valid(folded)


# ----------------------------------------------------------------------------- bad input


@pytest.fixture(scope="module")
def small():
    scene = corridor_scene()
    robot = mp.Robot.planar_box((1.6, 0.8, 1.0))
    return scene, robot, mp.Roadmap.build(scene, robot, samples=300, seed=1)


@pytest.mark.parametrize(
    "start, field",
    [
        ([0, 0], "start"),
        ([0, 0, 0, 0], "start"),
        ([float("nan"), 0, 0], "start[0]"),
        ([float("inf"), 0, 0], "start[0]"),
        ([50, 0, 0], "start[0]"),
        ("abc", "start"),
    ],
)
def test_bad_start_raises_query_error_naming_the_field(small, start, field):
    _, _, rm = small
    with pytest.raises(QueryError) as e:
        rm.query(start, [6, 1, 0])
    assert e.value.field == field, str(e.value)


def test_start_in_collision_is_a_query_error(small):
    _, _, rm = small
    with pytest.raises(QueryError, match="collision"):
        rm.query([0, 6, 0], [6, 1, 0])


@pytest.mark.parametrize(
    "kwargs, field",
    [({"samples": 0}, "samples"), ({"samples": -5}, "samples"), ({"radius": 0.0}, "radius"), ({"radius": -1.0}, "radius"), ({"seed": -1}, "seed"), ({"radius": float("nan")}, "radius")],
)
def test_bad_build_parameters_are_config_errors(small, kwargs, field):
    scene, robot, _ = small
    args = {"samples": 100, "seed": 0, **kwargs}
    with pytest.raises(ConfigError) as e:
        mp.Roadmap.build(scene, robot, **args)
    assert e.value.field == field


def test_bad_meshes_are_scene_errors():
    scene = mp.Scene((-1, -1, -1), (1, 1, 1))
    scene.add_mesh("empty", (np.zeros((0, 3)), np.zeros((0, 3), dtype=int)))
    with pytest.raises(SceneError, match="empty"):
        scene.core()
    scene = mp.Scene((-1, -1, -1), (1, 1, 1))
    scene.add_mesh("flat", (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.array([[0, 1, 2]])))
    with pytest.raises(SceneError, match="degenerate"):
        scene.core()
    scene = mp.Scene((-1, -1, -1), (1, 1, 1))
    scene.add_mesh("nan", (np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]])))
    with pytest.raises(SceneError, match="finite"):
        scene.core()
    scene = mp.Scene((-1, -1, -1), (1, 1, 1))
    with pytest.raises(SceneError) as e:  # refused when added (it was at core() before)
        scene.add_mesh("idx", (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 9]])))
    assert "faces[0]" in e.value.field
    with pytest.raises(SceneError):
        mp.Scene((1, 1, 1), (0, 0, 0))
    with pytest.raises(SceneError):
        mp.Scene((0, 0, float("nan")), (1, 1, 1))


def test_bad_robots_are_robot_errors(tmp_path):
    with pytest.raises(RobotError):
        mp.Robot("r", "hovercraft", [mp.Link("a")])
    with pytest.raises(RobotError, match="not found"):
        mp.Robot.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>")
    with pytest.raises(RobotError):
        mp.Robot.from_urdf(bad)
    garbage = tmp_path / "garbage.urdf"
    garbage.write_text("this is not xml <<<")
    with pytest.raises(RobotError):
        mp.Robot.from_urdf(garbage)
    # A joint whose child is the root link, or a link that hangs from nothing.
    links = [mp.Link("a", [mp.Placed(mp.Box((1, 1, 1)))]), mp.Link("b", [mp.Placed(mp.Box((1, 1, 1)))])]
    with pytest.raises(RobotError):
        mp.Robot("r", "fixed", links).core()
    with pytest.raises(RobotError):
        mp.Robot("r", "fixed", links, [mp.Joint("j", 1, 0, "revolute")]).core()
    with pytest.raises(RobotError):
        mp.Robot("r", "fixed", links, [mp.Joint("j", 0, 1, "revolute", lower=1.0, upper=-1.0)]).core()


def test_no_free_space_is_a_scene_error():
    scene = mp.Scene((-1, -1, -1), (1, 1, 1), planar=True)
    scene.add_box("block", (10, 10, 10))
    with pytest.raises(SceneError, match="free.*without the scene's obstacles 256 of 256 samples are valid"):
        mp.Roadmap.build(scene, mp.Robot.planar_box((0.5, 0.5, 0.5)), samples=10, seed=0)
    # A robot that meets itself everywhere (its first and last links overlap at every angle)
    # is told apart from a crowded scene.
    links = [mp.Link(n, [mp.Placed(mp.Box((0.4, 0.4, 0.4)))]) for n in "abc"]
    joints = [mp.Joint("j1", 0, 1, "revolute"), mp.Joint("j2", 1, 2, "revolute")]
    with pytest.raises(SceneError, match="256 of 256 samples are invalid: the robot meets itself"):
        mp.Roadmap.build(mp.Scene((-2, -2, -2), (2, 2, 2)), mp.Robot("r", "fixed", links, joints), samples=10, seed=0)


def test_bad_diverse_parameters(small):
    _, _, rm = small
    with pytest.raises(ConfigError):
        rm.diverse_paths([-6, 0, 0], [6, 1, 0], k=0)
    with pytest.raises(ConfigError):
        rm.diverse_paths([-6, 0, 0], [6, 1, 0], ranking="alphabetical")
