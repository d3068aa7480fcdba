"""Shared fixtures. The authors' PMPL data is used from ../shared/paper-envs (never copied here);
tests that need it skip with a clear message when it is absent."""

from __future__ import annotations

import os
import tempfile

import pytest

# The suite's mesh models go to a cache of its own (read once, when morseplan is imported):
# every session computes them afresh, and nothing is left in the user's cache.
os.environ.setdefault("MORSEPLAN_CACHE_DIR", tempfile.mkdtemp(prefix="morseplan-test-cache-"))

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER_ENVS = os.environ.get("MORSEPLAN_PAPER_ENVS", os.path.normpath(os.path.join(HERE, "..", "..", "shared", "paper-envs")))


def paper_file(*parts: str) -> str:
    path = os.path.join(PAPER_ENVS, *parts)
    if not os.path.exists(path):
        pytest.skip(f"the authors' data is not available at {PAPER_ENVS} (set MORSEPLAN_PAPER_ENVS): {os.path.join(*parts)} missing")
    return path


@pytest.fixture(scope="session")
def house():
    import morseplan

    return morseplan.scenes.load("house")


@pytest.fixture(scope="session")
def house_roadmap(house):
    import morseplan

    return morseplan.Roadmap.build(house.scene, house.robot, samples=4000, seed=3)
