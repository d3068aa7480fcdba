"""A slice of the re-check campaign (benches/recheck.py): every path returned for random
queries (static, diverse, t2/t1/replan among random moving obstacles) passes the independent
checker. The full campaign (10,000 queries over every scene) is in docs/results.md."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "benches"))


# The house at the planner's own resolution; the arm, whose hand moves centimetres per
# resolution step, 10x finer: certified motions (the default) hold between the samples too.
@pytest.mark.parametrize("scene, queries, factor", [("house", 30, 1.0), ("arm", 8, 10.0)])
def test_returned_paths_pass_the_independent_checker(scene, queries, factor):
    import recheck
    from morseplan.experiments import DEFAULT_PAPER_ENVS

    r = recheck.recheck_scene(scene, queries, seed=7, paper_envs=DEFAULT_PAPER_ENVS, samples=1500, factor=factor)
    assert r["queries"] >= queries
    assert r["paths"] >= queries // 2, r
    assert r["invalid"] == 0, r["examples"]
    assert {"static", "diverse"} <= set(r["by_kind"]), r["by_kind"]


@pytest.mark.parametrize("scene", ["arm", "tabletop", "pipes", "house"])
def test_the_broad_phase_checker_agrees_with_the_piece_by_piece_one(scene):
    """FclChecker.collides moves the robot's pieces in a broad-phase manager and tests it
    against the scene's in one call; collides_piecewise (one fcl call per piece) is the
    reference: they agree on free and colliding configurations."""
    import numpy as np

    import morseplan as mp
    from independent import FclChecker

    b = mp.scenes.load(scene)
    chk = FclChecker(b.scene, b.robot)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=60, seed=1, topology=False)
    lo, hi = np.asarray(rm.space["lower"]), np.asarray(rm.space["upper"])
    qs = np.vstack([np.asarray(rm.vertices()), lo + (hi - lo) * np.random.default_rng(1).random((120, len(lo)))])
    got = [chk.collides(q) for q in qs]
    assert got == [chk.collides_piecewise(q) for q in qs]
    assert 0 < sum(got) < len(got)
