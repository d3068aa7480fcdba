"""The boundary speaks in types (issue #23): the bindings hand back read-only result objects
(`rust/morseplan-py/src/results.rs`), not dicts, and their stubs name every field with no
`Any` (stubtest checks the stubs against the module in .ci/run)."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

import morseplan as mp
from morseplan import _core

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BINDINGS = os.path.join(ROOT, "rust", "morseplan-py", "src")
STUB = os.path.join(ROOT, "python", "morseplan", "_core.pyi")


def _sources():
    if not os.path.isdir(BINDINGS):
        pytest.skip(f"the bindings' sources are not at {BINDINGS}")
    return {name: open(os.path.join(BINDINGS, name), encoding="utf-8").read() for name in sorted(os.listdir(BINDINGS)) if name.endswith(".rs")}


def test_only_the_defaults_tables_are_dicts():
    """A dict is built in one place: the core's exported names and defaults (lib.rs)."""
    for name, text in _sources().items():
        if name == "lib.rs":
            text = re.sub(r"fn add_names_and_defaults.*?\n}\n", "", text, flags=re.S)
            text = re.sub(r"^use .*$", "", text, flags=re.M)
        assert "PyDict" not in text and "set_item" not in text, f"{name} builds a dict outside the defaults tables"


def test_the_stub_has_no_any():
    text = open(STUB, encoding="utf-8").read()
    assert not re.search(r"\bAny\b", text), "the stubs type every field"


def _readable(obj):
    """Every public field of a result object, read; setting one is refused (frozen)."""
    names = [n for n in dir(type(obj)) if not n.startswith("_")]
    assert names, f"{type(obj).__name__} has no fields"
    for n in names:
        getattr(obj, n)
    with pytest.raises(AttributeError):
        setattr(obj, names[0], None)
    return names


def test_results_are_typed_read_only_objects(house, house_roadmap):
    core = house_roadmap._core
    static = core.query(list(house.start), list(house.goal))
    assert isinstance(static, _core.StaticPath) and static.success and static.vertices.dtype == np.int64
    _readable(static)
    for obj, cls in ((core.stats(), _core.RoadmapStats), (core.params(), _core.RoadmapParams), (core.space(), _core.RoadmapSpace)):
        assert isinstance(obj, cls)
        _readable(obj)
    routes = core.diverse_paths(list(house.start), list(house.goal), _core.DiverseSettings(k=3))
    assert isinstance(routes, _core.DiverseRoutes) and routes.paths and routes.reason == ""
    assert all(isinstance(p, _core.DiverseRoute) and isinstance(p.rank_scores, _core.RankScores) for p in routes.paths)
    _readable(routes.paths[0])
    planner = mp.RecoveryPlanner(house_roadmap, house.start, house.goal, k=3)
    obstacles = mp.MovingObstacles.random(house_roadmap, 3, seed=2)
    plan = planner._q.plan(obstacles._core, "t2", _core.PlanSettings(speed=1.0))
    assert isinstance(plan, _core.PlanOutcome) and all(isinstance(t, _core.TriedPath) for t in plan.tried)
    _readable(plan)
    assert plan.query_time_s >= plan.repair_time_s


def test_settings_are_checked_by_the_core_when_made():
    """A bad setting is refused where it is given, by the core's own validate, naming it."""
    for cls, kwargs, field in (
        (_core.PlanSettings, {"labels_per_node": 256}, "labels_per_node"),
        (_core.PlanSettings, {"speed": 0.0}, "speed"),
        (_core.ExecutionSettings, {"control_period": float("nan")}, "control_period"),
        (_core.ExecutionSettings, {"strategy": "t1"}, "strategy"),
        (_core.DiverseSettings, {"budget": 0.5}, "budget"),
        (_core.DiverseSettings, {"k": 0}, "k"),
    ):
        with pytest.raises(mp.ConfigError) as e:
            cls(**kwargs)
        assert e.value.field == field, (cls.__name__, kwargs, str(e.value))
    with pytest.raises(TypeError):
        _core.PlanSettings(1.0)  # keywords only: no positions to confuse


def test_errors_of_the_core_name_the_argument_and_its_value_as_given(house, house_roadmap):
    """What the core judges is blamed on the argument the user gave, with the value as given
    and a short message; a rule a value breaks is told once, by the core."""
    planner = mp.RecoveryPlanner(house_roadmap, house.start, house.goal, k=3)
    obstacles = mp.MovingObstacles.random(house_roadmap, 2, seed=1)
    cases = [
        (lambda: mp.RecoveryPlanner(house_roadmap, house.start, house.goal, k=0), "k", 0),
        (lambda: mp.RecoveryPlanner(house_roadmap, house.start, house.goal, budget=1e-300), "budget", 1e-300),
        (lambda: house_roadmap.diverse_paths(house.start, house.goal, 3, ranking="vertex_count", tolerance=float("nan")), "tolerance", None),
        (lambda: planner.plan(obstacles, horizon=-1e-300), "horizon", -1e-300),
        (lambda: planner.plan(obstacles, labels_per_node=256), "labels_per_node", 256),
        (lambda: planner.plan(obstacles, acceleration=[]), "acceleration", None),
        (lambda: mp.OnlinePlanner(planner, obstacles, t0=float("nan")), "t0", None),
        (lambda: mp.OnlinePlanner(planner, obstacles, strategy="t1"), "strategy", "t1"),
        (lambda: mp.OnlinePlanner(planner, obstacles, margin=-1e-300), "margin", -1e-300),
        (lambda: mp.Execution(planner, obstacles, recovery_checks=0), "recovery_checks", 0),
        (lambda: mp.MovingObstacles.random(house_roadmap, 2, seed=1, steps=0), "steps", 0),
    ]
    for call, field, value in cases:
        with pytest.raises(mp.MorseplanError) as e:
            call()
        assert e.value.field == field, (field, str(e.value))
        if value is not None:
            assert e.value.value == value and type(e.value.value) is type(value), (field, e.value.value)
        assert len(str(e.value)) < 200, str(e.value)
    with pytest.raises(mp.ConfigError) as e:
        planner.plan(obstacles, labels_per_node=2**64)
    assert "<=" not in str(e.value), "the type's range is not told as the rule"


def test_a_failed_static_query_is_typed_too():
    """A wall across a plane keeps its two sides apart: the core says why, with no path."""
    scene = mp.Scene(lower=[-60, -40, -1], upper=[60, 40, 1])
    scene.add_box("wall", [2, 90, 4], np.eye(4))
    rm = mp.Roadmap.build(scene, mp.Robot.planar_box([1.0, 1.0, 1.0]), samples=200, seed=1, topology=False)
    out = rm._core.query([-50.0, 30.0, 0.0], [50.0, 30.0, 0.0])
    assert isinstance(out, _core.StaticPath) and not out.success
    assert out.reason and np.isnan(out.length) and out.configs.shape == (0, rm.dof) and len(out.vertices) == 0
