"""Nearly flat convex pieces (a disc 0.4 mm thick, a metre wide): parry's hull of such a point
set is a two-sided fan whose faces and edges are not the points' hull. Every test that reads
faces or edges (the face planes of the sphere path, the hill-climbing support of GJK) must
still find what touches the disc. Independent geometry: a body whose centre lies inside the
rim and closer to the disc's plane than the body's half size overlaps the disc."""

import math

import numpy as np
import pytest

import morseplan as mp
from morseplan.geometry import Mesh, Placed, Sphere
from morseplan.robot import Link, Robot

RADIUS, HALF_THICKNESS = 0.5, 0.0002


def thin_disc() -> Mesh:
    """A closed convex disc of 64 rim points (two rings, 0.4 mm apart, staggered)."""
    n = 32
    v = []
    for k in range(n):
        a = 2 * math.pi * k / n
        b = a + math.pi / n
        v.append((RADIUS * math.cos(a), RADIUS * math.sin(a), HALF_THICKNESS))
        v.append((RADIUS * math.cos(b), RADIUS * math.sin(b), -HALF_THICKNESS))
    top = lambda k: 2 * (k % n)  # noqa: E731
    bottom = lambda k: 2 * (k % n) + 1  # noqa: E731
    f = [(top(0), top(k), top(k + 1)) for k in range(1, n - 1)]
    f += [(bottom(0), bottom(k + 1), bottom(k)) for k in range(1, n - 1)]
    for k in range(n):
        f += [(top(k), bottom(k), top(k + 1)), (bottom(k), bottom(k + 1), top(k + 1))]
    return Mesh(np.array(v), np.array(f))


def poses_touching_the_disc(half_size: float, m: int = 20_000) -> np.ndarray:
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 2 * math.pi, m)
    r = rng.uniform(0.0, 0.48, m)
    q = np.zeros((m, 6))
    q[:, 0], q[:, 1] = r * np.cos(a), r * np.sin(a)
    q[:, 2] = rng.uniform(-0.9, 0.9, m) * half_size
    return q


@pytest.mark.parametrize(
    "robot, half_size",
    [(Robot.free_box([0.02, 0.02, 0.02]), 0.01), (Robot("ball", "free", [Link("body", [Placed(Sphere(0.01))])]), 0.01)],
    ids=["cube", "ball"],
)
def test_bodies_touching_a_thin_disc_collide(robot: Robot, half_size: float) -> None:
    scene = mp.Scene([-1, -1, -1], [1, 1, 1])
    scene.add_mesh("disc", thin_disc())
    rm = mp.Roadmap.build(scene, robot, samples=20, seed=0, topology=False)
    q = poses_touching_the_disc(half_size)
    assert not rm.valid(q).any()
