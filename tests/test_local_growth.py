"""Local growth (issue #20): a query whose start or goal straight links cannot join to the
roadmap, or join to different components of it, is connected by a local tree grown from its
endpoints. The paths through the tree's nodes pass the independent checker, the roadmap is not
changed, growth is deterministic, and the planners, the closed loop and the online planner
use those nodes as any other (among moving bodies, from mid-edge states)."""

from __future__ import annotations

import numpy as np
import pytest

import morseplan as mp
from independent import SpaceTimeChecker, count_collisions

START, GOAL = (-6.0, -6.0, 0.0), (6.0, -6.0, 0.3)


def walled_room() -> mp.Scene:
    """A wall across the room at x = 0 with a 4-unit door: small roadmaps often leave the
    two sides unjoined."""
    s = mp.Scene((-10, -10, -1), (10, 10, 1), name="walled", planar=True)
    s.add_box("wall_n", (1, 8, 2), mp.pose((0, 6, 0)))
    s.add_box("wall_s", (1, 8, 2), mp.pose((0, -6, 0)))
    return s


ROBOT = mp.Robot.planar_box((2.0, 1.0, 1.0))


def local_nodes(path: mp.Path) -> int:
    """Nodes of the path that are neither roadmap vertices nor its ends."""
    return int(np.sum(np.asarray(path.vertices)[1:-1] < 0))


def test_queries_straight_links_cannot_join_are_connected_by_a_local_tree():
    scene = walled_room()
    grown = 0
    for seed in range(1, 13):
        rm = mp.Roadmap.build(scene, ROBOT, samples=25, seed=seed, topology=False)
        before = (rm.num_vertices, rm.num_edges, rm.vertices().copy())
        p = rm.query(START, GOAL)
        assert p.success, (seed, p.reason)
        assert count_collisions(scene, ROBOT, p.configs, rm.space["resolution"]) == 0, seed
        assert np.allclose(p.configs[0], START) and np.allclose(p.configs[-1], GOAL)
        grown += local_nodes(p) > 0
        again = rm.query(START, GOAL)
        assert np.array_equal(again.configs, p.configs), "growth is deterministic"
        assert (rm.num_vertices, rm.num_edges) == before[:2] and np.array_equal(rm.vertices(), before[2]), "the roadmap is not changed"
    assert grown >= 3, f"the test needs roadmaps that do not join the query by straight links ({grown})"


def test_a_goal_no_straight_link_reaches_is_joined_from_a_pocket():
    """The goal deep in a bent pocket: no roadmap vertex sees it, a local tree finds the way out."""
    s = walled_room()
    # A room in the north-west corner whose only door, in its east wall, is at its north end;
    # the goal at its south-west end.
    s.add_box("pocket_s", (4.8, 0.4, 2), mp.pose((-7.6, 5.0, 0)))
    s.add_box("pocket_e", (0.4, 2.8, 2), mp.pose((-5.4, 6.6, 0)))
    s.add_box("pocket_n", (4.8, 0.4, 2), mp.pose((-7.6, 9.8, 0)))
    goal = (-8.5, 6.3, 0.0)
    rm = mp.Roadmap.build(s, ROBOT, samples=60, seed=1, topology=False)
    p = rm.query(START, goal)
    assert p.success, p.reason
    assert local_nodes(p) > 0, "the pocket needed local nodes"
    assert count_collisions(s, ROBOT, p.configs, rm.space["resolution"]) == 0


def off_roadmap(rm: mp.Roadmap, configs: np.ndarray) -> int:
    """Interior waypoints that are not roadmap vertices."""
    v = rm.vertices()
    return sum(1 for q in configs[1:-1] if not np.any(np.all(np.isclose(v, q), axis=1)))


@pytest.fixture(scope="module")
def grown_query():
    """A roadmap with topology whose query needs local nodes, its planner and moving bodies."""
    scene = walled_room()
    for seed in range(1, 40):
        rm = mp.Roadmap.build(scene, ROBOT, samples=30, seed=seed)
        planner = mp.RecoveryPlanner(rm, START, GOAL, k=3)
        if planner.diverse and off_roadmap(rm, planner.diverse[0].configs) > 0:
            obstacles = mp.MovingObstacles.random(rm, 3, seed=seed, body=mp.Robot.planar_box((0.8, 0.8, 0.5)), avoid=START)
            return scene, rm, planner, obstacles
    pytest.fail("no small roadmap needed local growth")


def test_plans_through_local_nodes_are_valid_among_moving_bodies(grown_query):
    scene, rm, planner, obstacles = grown_query
    chk = SpaceTimeChecker(scene, ROBOT, rm.space["weights"], rm.space["resolution"])
    bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in obstacles.bodies]
    for method in ("t2", "t1", "replan"):
        r = planner.plan(obstacles, method)
        if r.success:
            p = r.path
            assert chk.moving_collisions(p.configs, p.times, p.departures, bodies) == 0, method
            assert chk.static_collisions(p.configs) == 0, method


def test_the_closed_loop_and_the_online_planner_cross_local_edges(grown_query):
    """States in the middle of local edges: the closed loop re-recovers from them and an
    online update from such a state keeps or re-plans along the local nodes."""
    scene, rm, planner, obstacles = grown_query
    run = mp.Execution(planner, obstacles, deviation=0.3, seed=2, max_time=60.0).run()
    assert run.execution["success"] in (True, False)
    op = planner.online(obstacles)
    first = op.first.path
    assert first.configs.shape[0] >= 2
    verts = rm.vertices()
    local = [i for i, q in enumerate(first.configs) if 0 < i < len(first.configs) - 1 and not np.any(np.all(np.isclose(verts, q), axis=1))]
    assert local, "the plan goes through local nodes"
    k = local[0] - 1  # the motion into the first local node
    t = 0.5 * (first.times[k] + first.times[k + 1])
    q = first.at(t)[0]
    r = op.update(t, q, obstacles)
    assert r.online["answer"] in ("kept", "recovered", "failed"), r.online
    chk = SpaceTimeChecker(scene, ROBOT, rm.space["weights"], rm.space["resolution"])
    if r.success:
        assert np.allclose(r.path.configs[0], q) and np.allclose(r.path.configs[-1], GOAL)
        assert chk.static_collisions(r.path.configs) == 0
    # Off its plan beside a local edge: joined where it is.
    step = max(0.3, 3 * op.tolerance)
    off = next(q + step * np.array(d) for d in [(1, 1, 0), (-1, 1, 0), (1, -1, 0), (-1, -1, 0)] if rm.is_valid(q + step * np.array(d)))
    r = op.update(t, off, obstacles)
    assert r.online["off_plan"] is not None and r.online["answer"] in ("recovered", "failed"), r.online
    if r.success:
        assert np.allclose(r.path.configs[0], off) and chk.static_collisions(r.path.configs) == 0


def pocket_scene():
    s = walled_room()
    s.add_box("pocket_s", (4.8, 0.4, 2), mp.pose((-7.6, 5.0, 0)))
    s.add_box("pocket_e", (0.4, 2.8, 2), mp.pose((-5.4, 6.6, 0)))
    s.add_box("pocket_n", (4.8, 0.4, 2), mp.pose((-7.6, 9.8, 0)))
    return s, (-8.5, 6.3, 0.0)


@pytest.mark.parametrize("at", ["local node", "vertex before it"])
def test_a_robot_standing_at_a_local_node_or_before_one_re_recovers(grown_query, at):
    """The update at the exact arrival time at the first local node (or at the node before it),
    with a body parked further along: the new start takes over that node's edges, local ones
    included (this was an internal error)."""
    scene, rm, planner, _ = grown_query
    op = planner.online(mp.MovingObstacles(scene, []), margin=0.0)
    p = op.first.path
    local = [i for i in range(1, len(p.vertices) - 1) if p.vertices[i] < 0]
    k = local[0] if at == "local node" else local[0] - 1
    j = min(k + 2, len(p.configs) - 2)
    parked = mp.MovingBody("parked", mp.Robot.planar_box((0.8, 0.8, 0.5)), [[p.configs[j][0], p.configs[j][1], 0.0]], [0.0], "hold")
    r = op.update(float(p.times[k]), None, mp.MovingObstacles(scene, [parked]))
    assert r.online["answer"] in ("kept", "recovered", "failed"), r.online
    if r.success:
        chk = SpaceTimeChecker(scene, ROBOT, rm.space["weights"], rm.space["resolution"])
        assert np.allclose(r.path.configs[0], p.configs[k]) and chk.static_collisions(r.path.configs) == 0


def test_closed_loops_through_local_nodes_finish_without_internal_errors(grown_query):
    scene, rm, planner, _ = grown_query
    for seed in range(1, 5):
        obstacles = mp.MovingObstacles.random(rm, 4, seed=seed, body=mp.Robot.planar_box((0.8, 0.8, 0.5)), avoid=START)
        run = mp.Execution(planner, obstacles, deviation=0.5, seed=seed, max_time=60.0).run()
        assert run.execution["success"] in (True, False)


def test_a_robot_off_a_local_branch_is_joined_to_its_local_nodes():
    """Off its plan beside a local edge in the pocket, where no roadmap vertex and not the goal
    are in straight sight: it is joined to the local nodes it sees and re-recovers."""
    s, goal = pocket_scene()
    rm = mp.Roadmap.build(s, ROBOT, samples=60, seed=1)
    planner = mp.RecoveryPlanner(rm, START, goal, k=3)
    empty = mp.MovingObstacles(s, [])
    op = planner.online(empty, margin=0.0)
    p = op.first.path
    verts, rng, found = rm.vertices(), np.random.default_rng(0), None
    for k in range(len(p.configs) - 1):
        if p.vertices[k] >= 0 and p.vertices[k + 1] >= 0:
            continue
        for f in (0.25, 0.5, 0.75):
            q_on = p.at(p.times[k] + f * (p.times[k + 1] - p.times[k]))[0]
            for _ in range(40):
                off = q_on + np.r_[rng.normal(0, 0.3, 2), rng.normal(0, 0.1)]
                if np.linalg.norm(off - q_on) < 2 * op.tolerance or not rm.is_valid(off):
                    continue
                if any(rm.motion_valid(off, v) for v in verts) or rm.motion_valid(off, goal):
                    continue
                if rm.motion_valid(off, p.configs[k + 1]) or rm.motion_valid(off, p.configs[k]):
                    found = (p.times[k] + f * (p.times[k + 1] - p.times[k]), off)
                    break
            if found:
                break
        if found:
            break
    assert found, "the test needs a spot that sees only local nodes"
    t, off = found
    r = op.update(t, off, empty)
    assert r.online["answer"] == "recovered", r.online
    assert np.allclose(r.path.configs[0], off) and np.allclose(r.path.configs[-1], goal)
    assert count_collisions(s, ROBOT, r.path.configs, rm.space["resolution"]) == 0


def test_growth_gives_up_where_no_extension_fits():
    """A goal in a cell 5 cm wider than the robot on each side: no extension fits, and the
    growth ends within its attempts (it used to loop forever) with the usual reason."""
    s = mp.Scene((-20, -20, -1), (20, 20, 1), name="tight", planar=True)
    gx = 10.0
    s.add_box("n", (3.0, 0.5, 2), mp.pose((gx, 0.8, 0)))
    s.add_box("s", (3.0, 0.5, 2), mp.pose((gx, -0.8, 0)))
    s.add_box("e", (0.5, 2.1, 2), mp.pose((gx + 1.3, 0, 0)))
    s.add_box("w", (0.5, 2.1, 2), mp.pose((gx - 1.3, 0, 0)))
    rm = mp.Roadmap.build(s, ROBOT, samples=200, seed=1, topology=False)
    p = rm.query((-10.0, 0.0, 0.0), (gx, 0.0, 0.0))
    assert not p.success and "goal could not be joined" in p.reason
