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
