"""Discrete Morse topology and diverse paths: definitions as properties on random worlds, and
diverse, independently valid, provably non-homotopic paths on the authors' House and Office."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import morseplan as mp
from conftest import paper_file
from homotopy import distinct_label_prefix, obstacle_points, pairwise_non_homotopic, separating_points, winding_number
from independent import count_collisions
from morseplan import ConfigError, pmpl


def box_world(boxes) -> mp.Scene:
    s = mp.Scene((-10, -10, -1), (10, 10, 1), planar=True)
    for i, (x, y, w, h, yaw) in enumerate(boxes):
        s.add_box(f"b{i}", (w, h, 2.0), mp.pose((x, y, 0), (0, 0, yaw)))
    return s


boxes_strategy = st.lists(
    st.tuples(st.floats(-7, 7), st.floats(-7, 7), st.floats(0.8, 4.0), st.floats(0.8, 4.0), st.floats(-3.1, 3.1)),
    min_size=1,
    max_size=6,
)

ROBOT = mp.Robot.planar_box((1.0, 0.6, 1.0))


def build(boxes, seed):
    return mp.Roadmap.build(box_world(boxes), ROBOT, samples=500, seed=seed)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes_strategy, st.integers(0, 1000))
def test_topology_definitions_hold_on_random_box_worlds(boxes, seed):
    rm = build(boxes, seed)
    t = rm.topology
    v = rm.vertices()
    # Critical points are more than 2 omega apart.
    for i in range(t.num_critical):
        for j in range(i + 1, t.num_critical):
            assert rm.distance(t.critical_points[i], t.critical_points[j]) > 2 * t.omega
    # FC(cp) = roadmap vertices within omega of cp; the sets are disjoint.
    seen = set()
    for c, fc in enumerate(t.feasible):
        d = np.array([rm.distance(t.critical_points[c], v[k]) for k in range(len(v))])
        assert set(fc.tolist()) == set(np.nonzero(d <= t.omega)[0].tolist())
        assert not seen & set(fc.tolist())
        seen |= set(fc.tolist())
    # Every vertex connected to some FC set has exactly one region; the others none.
    comp = rm.components()
    fc_components = {int(comp[k]) for fc in t.feasible for k in fc}
    for k in range(len(v)):
        assert (t.regions[k] >= 0) == (int(comp[k]) in fc_components)
    # Critical points are local extrema of f with f > 0.
    f = t.morse_values
    for i in t.critical_indices:
        assert f[i] > 0


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes_strategy, st.integers(0, 1000))
def test_same_seed_same_topology_and_paths(boxes, seed):
    a, b = build(boxes, seed), build(boxes, seed)
    ta, tb = a.topology, b.topology
    assert np.array_equal(ta.critical_points, tb.critical_points)
    assert np.array_equal(ta.regions, tb.regions)
    start, goal = [-9.0, -9.0, 0.0], [9.0, 9.0, 0.0]
    if a.is_valid(start) and a.is_valid(goal):
        pa, pb = a.diverse_paths(start, goal), b.diverse_paths(start, goal)
        assert [p.signature for p in pa] == [p.signature for p in pb]
        assert [p.homotopy for p in pa] == [p.homotopy for p in pb]
        assert all(np.array_equal(x.configs, y.configs) for x, y in zip(pa, pb))


def test_scene_without_obstacles_has_one_region_and_the_shortest_path():
    rm = mp.Roadmap.build(mp.Scene((-10, -10, -1), (10, 10, 1), planar=True), ROBOT, samples=400, seed=1)
    t = rm.topology
    assert t.num_critical == 0 and t.num_regions == 0 and len(t.obstacle_points) == 0
    assert np.all(t.regions == -1), "no critical point: nothing to flood from"
    paths = rm.diverse_paths([-8, -8, 0], [8, 8, 0])
    assert len(paths) == 1
    assert paths[0].length == pytest.approx(rm.query([-8, -8, 0], [8, 8, 0]).length)
    assert paths[0].signature == ()


def test_bad_topology_parameters(house):
    with pytest.raises(ConfigError):
        mp.Roadmap.build(house.scene, house.robot, samples=100, omega=0.0)
    with pytest.raises(ConfigError):
        mp.Roadmap.build(house.scene, house.robot, samples=100, omega=-1.0)


def test_winding_numbers():
    square = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    assert winding_number(square, (0, 0)) == 1
    assert winding_number(square[::-1], (0, 0)) == -1
    assert winding_number(square, (5, 0)) == 0
    # Two ways round an obstacle at the origin are not homotopic; the same way twice is.
    above = np.array([[-2, 0, 0], [0, 2, 0], [2, 0, 0]], dtype=float)
    below = np.array([[-2, 0, 0], [0, -2, 0], [2, 0, 0]], dtype=float)
    assert separating_points(above, below, [np.zeros(2)]) == [0]
    assert separating_points(above, above, [np.zeros(2)]) == []


def test_house_diverse_paths_are_ranked_and_distinct(house, house_roadmap):
    paths = house_roadmap.diverse_paths(house.start, house.goal, k=10, diversity="signature")
    assert len(paths) >= 5
    sigs = [p.signature for p in paths]
    assert len(set(sigs)) == len(sigs), "the paper's rule: every signature new"
    for p in paths:
        assert set(p.rank_scores) >= {"length", "visibility", "expansiveness"}
    lens = [p.length for p in paths]
    vc = house_roadmap.diverse_paths(house.start, house.goal, k=10, ranking="vertex_count", diversity="signature")
    assert [len(p) for p in vc] == sorted(len(p) for p in vc)
    assert min(lens) == pytest.approx(min(p.length for p in vc))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes_strategy, st.integers(0, 1000))
def test_paths_with_different_labels_are_not_homotopic_on_random_box_worlds(boxes, seed):
    rm = build(boxes, seed)
    start, goal = [-9.0, -9.0, 0.0], [9.0, 9.0, 0.0]
    if not (rm.is_valid(start) and rm.is_valid(goal)):
        return
    paths = rm.diverse_paths(start, goal, k=6, min_classes=6)
    if not paths:
        return
    n = distinct_label_prefix([p.homotopy for p in paths])
    # The independent checker (angle sums round points of the shapely footprints) agrees: every
    # pair of the leading paths is separated by an obstacle.
    assert pairwise_non_homotopic([p.configs for p in paths[:n]], obstacle_points(box_world(boxes))) == []
    assert len(rm.homotopy_points()) == len(paths[0].homotopy)
    shortest = min(p.length for p in paths)
    assert all(p.length <= 1.5 * shortest + 1e-9 for p in paths[:n])


def test_planar_labels_are_points_inside_obstacles_and_other_robots_have_none(house_roadmap):
    pts = house_roadmap.homotopy_points()
    assert pts is not None and len(pts) > 0
    for x, y in pts:
        for theta in np.linspace(-3.1, 3.1, 9):
            assert not house_roadmap.is_valid([x, y, theta]), "a label point blocks every orientation"
    arm = mp.Roadmap.build(mp.Scene((-2, -2, -2), (2, 2, 2)), mp.Robot.free_box((0.2, 0.2, 0.2)), samples=50, seed=1, topology=False)
    assert arm.homotopy_points() is None


def test_bad_diversity_arguments(house, house_roadmap):
    with pytest.raises(ConfigError, match="diversity"):
        house_roadmap.diverse_paths(house.start, house.goal, diversity="winding")
    with pytest.raises(ConfigError, match="budget"):
        house_roadmap.diverse_paths(house.start, house.goal, budget=0.5)
    with pytest.raises(ConfigError, match="min_classes"):
        house_roadmap.diverse_paths(house.start, house.goal, min_classes=-1)
    with pytest.raises(ConfigError, match="diversity"):
        mp.RecoveryPlanner(house_roadmap, house.start, house.goal, diversity="")


def _authors(name):
    folder, env, robot, xml = {"House": ("House", "kuka.env", "boxy.robot", "CfgExamplesKuka.xml"), "Office": ("Office", "bright-furnished.env", "boxy.robot", "CfgExamplesBright.xml")}[name]
    scene = mp.Scene.from_pmpl(paper_file(folder, env))
    exact = mp.Robot.from_pmpl(paper_file(folder, robot))
    s, g = pmpl.read_xml_query(paper_file(folder, xml), 3)
    return scene, exact, pmpl.denormalise(s, exact.angular_dofs), pmpl.denormalise(g, exact.angular_dofs)


#: Queries besides the authors' (docs/results.md, "Homotopy classes of the diverse paths").
OWN_QUERIES = {"House": ((-40.0, -70.0, 0.0), (60.0, 70.0, 0.0)), "Office": ((100.0, -50.0, 0.0), (-100.0, 50.0, 0.0))}


@pytest.mark.parametrize("name", ["House", "Office"])
def test_authors_scenes_give_valid_pairwise_non_homotopic_paths(name):
    scene, exact, s, g = _authors(name)
    planner_robot = exact.simplified() if name == "House" else exact
    points = obstacle_points(scene)
    for seed in (1, 2):
        rm = mp.Roadmap.build(scene, planner_robot, samples=4000 if name == "House" else 8000, seed=seed)
        for start, goal in ((s, g), OWN_QUERIES[name]):
            paths = rm.diverse_paths(start, goal, k=10)
            assert len(paths) >= 5
            n = distinct_label_prefix([p.homotopy for p in paths])
            assert n >= 3, f"seed {seed}: only {n} classes"
            bad = pairwise_non_homotopic([p.configs for p in paths[:n]], points)
            assert bad == [], f"seed {seed}, {start} -> {goal}: pairs {bad} not told apart independently"
            if seed == 1 and start is s:
                # Valid for the exact robot too (python-fcl; the House plans with the hull).
                for p in paths[:3]:
                    assert count_collisions(scene, exact, p.configs, rm.space["resolution"]) == 0
            plain = rm.diverse_paths(start, goal, k=10, diversity="signature")
            assert len({p.signature for p in plain}) == len(plain)
