"""The on-disk model cache (issue #20 item 1): a mesh robot loaded again reads its convex pieces
and sphere covers back, and what it reads back is what was computed: the same collision model
and the same roadmap, bit for bit, with the cache off, cold, warm or damaged.

Each load runs in a fresh interpreter (the cache's folder is read once, at import)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

#: An L-shaped (non-convex) link mesh: decomposed into convex pieces, then covered by spheres.
URDF = textwrap.dedent(
    """\
    <robot name="ell">
      <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
      <link name="arm"><collision><geometry><mesh filename="ell.stl"/></geometry></collision></link>
      <link name="tip"><collision><origin xyz="0.2 0 0"/><geometry><mesh filename="ell.stl" scale="0.5 0.5 0.5"/></geometry></collision></link>
      <joint name="j0" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
      <joint name="j1" type="revolute"><parent link="arm"/><child link="tip"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" velocity="1"/></joint>
    </robot>
    """
)

#: Loads the robot, builds a small roadmap among two boxes, prints what must not depend on
#: the cache (the collision model and the roadmap's vertices) and the load time.
SCRIPT = textwrap.dedent(
    """\
    import hashlib, json, sys, time
    import numpy as np
    import morseplan as mp
    t = time.perf_counter()
    robot = mp.Robot.from_urdf(sys.argv[1])
    robot.core()
    load = time.perf_counter() - t
    scene = mp.Scene((-1.5, -1.5, -0.5), (1.5, 1.5, 0.8))
    scene.add_box("post", (0.2, 0.2, 1.0), mp.pose((0.55, 0.3, 0.3)))
    scene.add_box("wall", (0.1, 0.8, 1.0), mp.pose((-0.6, 0.0, 0.3)))
    rm = mp.Roadmap.build(scene, robot, samples=150, seed=3, topology=False)
    v = np.ascontiguousarray(rm.vertices(), dtype=np.float64)
    print(json.dumps({"cache": mp.model_cache_dir(), "model": robot.collision_model, "vertices": hashlib.sha256(v.tobytes()).hexdigest(), "edges": rm.num_edges, "load_s": load}))
    """
)


@pytest.fixture(scope="module")
def robot_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("ell")
    a = trimesh.creation.box((0.5, 0.1, 0.1), trimesh.transformations.translation_matrix((0.25, 0, 0)))
    b = trimesh.creation.box((0.1, 0.4, 0.1), trimesh.transformations.translation_matrix((0.45, 0.2, 0)))
    trimesh.util.concatenate([a, b]).export(str(d / "ell_parts.stl"))
    ell = trimesh.boolean.union([a, b]) if trimesh.boolean.engines_available else None
    mesh = ell if ell is not None and ell.is_volume else l_prism()
    mesh.export(str(d / "ell.stl"))
    (d / "ell.urdf").write_text(URDF)
    return str(d / "ell.urdf")


def l_prism() -> trimesh.Trimesh:
    """An L-shaped prism, extruded from its outline (no boolean engine needed)."""
    from shapely.geometry import Polygon

    outline = Polygon([(0, -0.05), (0.5, -0.05), (0.5, 0.4), (0.4, 0.4), (0.4, 0.05), (0, 0.05)])
    return trimesh.creation.extrude_polygon(outline, 0.1)


def load(robot_file: str, cache: str) -> dict:
    env = {**os.environ, "MORSEPLAN_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", SCRIPT, robot_file], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def without_time(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in ("load_s", "cache")}


def test_a_model_read_back_is_the_model_computed(robot_file, tmp_path):
    cache = tmp_path / "cache"
    off = load(robot_file, "off")
    assert off["cache"] is None
    cold = load(robot_file, str(cache))
    assert cold["cache"] == str(cache)
    entries = sorted(os.listdir(cache))
    assert any(e.startswith("mesh-") for e in entries) and any(e.startswith("cover-") for e in entries), entries
    stamps = {e: os.stat(cache / e).st_mtime_ns for e in entries}
    warm = load(robot_file, str(cache))
    # Read, not rewritten; and the model and the roadmap are the same with the cache off, cold
    # and warm.
    assert {e: os.stat(cache / e).st_mtime_ns for e in entries} == stamps
    assert without_time(off) == without_time(cold) == without_time(warm)
    assert any(len(link["pieces"]) > 1 for link in off["model"]), "the L mesh must be decomposed (the test needs a cached decomposition)"


def test_damaged_or_foreign_entries_are_misses_and_are_rewritten(robot_file, tmp_path):
    cache = tmp_path / "cache"
    good = load(robot_file, str(cache))
    rng = np.random.default_rng(1)
    for e in os.listdir(cache):
        p = cache / e
        data = bytearray(p.read_bytes())
        if e.startswith("mesh-"):
            data[rng.integers(len(data))] ^= 0xFF  # a flipped byte
        else:
            data = data[: len(data) // 2]  # a truncated write
        p.write_bytes(bytes(data))
    again = load(robot_file, str(cache))
    assert without_time(again) == without_time(good)
    # The damaged entries were replaced by sound ones: a third load reads them.
    third = load(robot_file, str(cache))
    assert without_time(third) == without_time(good)


def test_an_unusable_cache_folder_changes_nothing(robot_file, tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would be")
    out = load(robot_file, str(blocker / "cache"))
    assert without_time(out) == without_time(load(robot_file, "off"))
    assert blocker.read_text() == "a file where the cache folder would be"


def test_off_in_any_case_turns_the_cache_off_and_relative_folders_are_made_absolute(robot_file, tmp_path):
    for off in ("OFF", " Off "):
        assert load(robot_file, off)["cache"] is None
    # Run from another folder: PYTHONPATH entries made absolute so the same package is imported.
    path = os.pathsep.join(os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)
    env = {**os.environ, "MORSEPLAN_CACHE_DIR": "relative-cache", "PYTHONPATH": path}
    out = subprocess.run([sys.executable, "-c", "import morseplan as mp; print(mp.model_cache_dir())"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(tmp_path / "relative-cache")
