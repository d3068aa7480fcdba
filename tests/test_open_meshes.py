"""Open meshes as obstacles (a sheet of two triangles, one large triangle, a V-shaped fence:
no inside, zero thickness). Parry 0.25's closest points between a shape and a whole triangle
mesh called a box 6 cm from such a sheet "disjoint", so motion checks proved motions through
the sheet free and queries returned paths across it. Independent check: tests/independent.py
(python-fcl), on every path returned, in both validation modes."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

import morseplan as mp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from independent import count_collisions  # noqa: E402

SHEETS = {
    "sheet": (np.array([[0, -30, -2], [0, 30, -2], [0, 30, 2], [0, -30, 2]], float), np.array([[0, 1, 2], [0, 2, 3]])),
    "triangle": (np.array([[0, -60, -2], [0, 60, -2], [0, 0, 4]], float), np.array([[0, 1, 2]])),
    "fence": (np.array([[-6, -30, -2], [-6, -30, 2], [0, 30, -2], [0, 30, 2], [6, -30, -2], [6, -30, 2]], float), np.array([[0, 2, 3], [0, 3, 1], [2, 4, 5], [2, 5, 3]])),
}


@pytest.mark.parametrize("validation", ["certified", "resolution"])
@pytest.mark.parametrize("name", sorted(SHEETS))
def test_paths_never_cross_an_open_mesh(name, validation):
    scene = mp.Scene([-20, -20, -1], [20, 20, 1], name=name, planar=True)
    scene.add_mesh(name, SHEETS[name])
    robot = mp.Robot.planar_box([2, 1, 1])
    rm = mp.Roadmap.build(scene, robot, samples=600, seed=1, validation=validation)
    assert not rm.motion_valid([-3, 0, 0], [3, 0, 0])
    for start, goal in [([-10, 0, 0], [10, 0, 0]), ([-10, -15, 1.0], [10, 15, 2.0])]:
        p = rm.query(start, goal)
        if p.success:
            assert count_collisions(scene, robot, p.configs, np.asarray(rm.space["resolution"]) / 4) == 0, f"{name}: a path through the mesh"
        else:
            assert "different connected components" in p.reason
