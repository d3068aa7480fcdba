"""The authors' PMPL files: parsing, and static queries on their House and Office whose paths
an independent checker finds collision-free."""

from __future__ import annotations

import math

import numpy as np
import pytest

import morseplan as mp
from conftest import paper_file
from independent import count_collisions
from morseplan import QueryError, RobotError, SceneError, pmpl


def test_house_env_reads_exactly_multibodies_blocks_and_recentres_meshes():
    scene = mp.Scene.from_pmpl(paper_file("House", "kuka.env"))
    assert scene.num_obstacles == 23  # the file lists 42 blocks after 'MultiBodies 23'
    assert scene.planar and np.allclose(scene.lower[:2], [-90, -90])
    box = next(o for o in scene.obstacles if o.name.startswith("box_"))
    # COM re-centring: the box mesh's vertex mean sits at the placement point.
    assert np.allclose(box.shapes[0].shape.vertices.mean(axis=0), 0, atol=1e-9)
    rotated = [o for o in scene.obstacles if not np.allclose(o.pose[:3, :3], np.eye(3))]
    assert rotated, "degrees in the env become rotations"
    angle = math.degrees(math.atan2(rotated[0].pose[1, 0], rotated[0].pose[0, 0]))
    assert angle in (30.0, pytest.approx(30.0))


def test_robot_files_planar_and_chain():
    boxy = mp.Robot.from_pmpl(paper_file("Office", "boxy.robot"))
    assert boxy.dof == 3 and boxy.base == "planar"
    chain = mp.Robot.from_pmpl(paper_file("Pipes", "boxy.robot"))
    assert chain.dof == 9 and len(chain.joints) == 3
    assert np.allclose([chain.joints[0].lower, chain.joints[0].upper], [-math.pi, math.pi])
    # Straight chain: link k's centre is 1.6 k further along x.
    poses = chain.link_poses(np.zeros(9))
    assert np.allclose(poses[3][:3, 3], [4.8, 0, 0], atol=1e-9)
    rigid = mp.Robot.from_pmpl(paper_file("Pipes", "boxyz.robot"))
    assert rigid.dof == 6


def test_queries_are_denormalised():
    q = pmpl.read_query(paper_file("House", "kuka.query"), 3)
    assert len(q) == 2
    goal = pmpl.denormalise(q[1], [False, False, True])
    assert goal[2] == pytest.approx(math.pi)
    s, g = pmpl.read_xml_query(paper_file("House", "CfgExamplesKuka.xml"), 3)
    assert s == [-56.4, 30, 0] and g == [58.8, 39.6, 0]


def test_malformed_files_are_typed_errors(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        mp.Scene.from_pmpl(tmp_path / "none.env")
    bad = tmp_path / "bad.env"
    bad.write_text("Boundary Box2D [ -1:1 ]\nMultiBodies\n1\n")
    with pytest.raises(SceneError, match="ranges"):
        mp.Scene.from_pmpl(bad)
    short = tmp_path / "short.env"
    short.write_text("Boundary Box2D [ -1:1 ; -1:1 ]\nMultiBodies\n2\nPassive\nbox.g 0 0 0 0 0 0\n")
    (tmp_path / "box.g").write_text(open(paper_file("House", "box.g")).read())
    with pytest.raises(SceneError, match="ends before"):
        mp.Scene.from_pmpl(short)
    broken = tmp_path / "broken.g"
    broken.write_text("1 3 1 3\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 2 9\n")
    env = tmp_path / "broken.env"
    env.write_text("Boundary Box2D [ -1:1 ; -1:1 ]\nMultiBodies\n1\nPassive\nbroken.g 0 0 0 0 0 0\n")
    with pytest.raises(SceneError, match="out of range"):
        mp.Scene.from_pmpl(env)
    rob = tmp_path / "bad.robot"
    rob.write_text("1\nrobot.g Flying Carpet\n")
    with pytest.raises(RobotError):
        mp.Robot.from_pmpl(rob)
    qf = tmp_path / "bad.query"
    qf.write_text("0 1 2\n")
    with pytest.raises(QueryError):
        pmpl.read_query(qf, 3)


@pytest.mark.parametrize(
    "env, robot, xml",
    [
        (("House", "kuka.env"), ("House", "boxy.robot"), ("House", "CfgExamplesKuka.xml")),
        (("Office", "bright-furnished.env"), ("Office", "boxy.robot"), ("Office", "CfgExamplesBright.xml")),
    ],
)
def test_static_query_on_the_authors_scenes_is_collision_free(env, robot, xml):
    scene = mp.Scene.from_pmpl(paper_file(*env))
    exact = mp.Robot.from_pmpl(paper_file(*robot))
    # The House robot is a 12k-triangle KukaYouBot mesh: plan with its convex hull (which
    # contains it), then check the path against the exact mesh.
    planner_robot = exact.simplified() if env[0] == "House" else exact
    s, g = pmpl.read_xml_query(paper_file(*xml), 3)
    s, g = pmpl.denormalise(s, exact.angular_dofs), pmpl.denormalise(g, exact.angular_dofs)
    rm = mp.Roadmap.build(scene, planner_robot, samples=6000, seed=1, topology=False)
    path = rm.query(s, g)
    assert path.success, path.reason
    assert count_collisions(scene, exact, path.configs, rm.space["resolution"]) == 0
