"""Planar homotopy certificates: winding numbers of closed loops around obstacle points.

For a planar robot whose reference point lies inside its own body, a point inside an obstacle
is in the C-obstacle at every orientation, so a loop (path A, then path B reversed) that winds
around it cannot be contracted in free space: A and B are not homotopic."""

from __future__ import annotations

import itertools
from typing import List, Sequence

import numpy as np


def winding_number(loop_xy: np.ndarray, p: Sequence[float]) -> int:
    d = loop_xy - np.asarray(p, dtype=float)[None, :]
    ang = np.arctan2(d[:, 1], d[:, 0])
    steps = np.diff(np.concatenate([ang, ang[:1]]))
    steps = (steps + np.pi) % (2 * np.pi) - np.pi
    return int(round(steps.sum() / (2 * np.pi)))


def obstacle_points(scene) -> List[np.ndarray]:
    """One point strictly inside each connected obstacle footprint."""
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    polys = []
    for _, m in scene.world_meshes():
        for tri in m.vertices[m.faces][:, :, :2]:
            p = Polygon(tri)
            if p.area > 1e-12:
                polys.append(p)
    union = unary_union(polys)
    parts = getattr(union, "geoms", [union])
    return [np.array(g.representative_point().coords[0]) for g in parts]


def loop(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.vstack([a[:, :2], b[::-1, :2]])


def separating_points(a: np.ndarray, b: np.ndarray, points: Sequence[np.ndarray]) -> List[int]:
    """Indices of obstacle points around which the loop A - B winds (non-empty: not homotopic)."""
    lp = loop(a, b)
    return [i for i, p in enumerate(points) if winding_number(lp, p) != 0]


def largest_non_homotopic_set(paths: Sequence[np.ndarray], points: Sequence[np.ndarray]) -> List[int]:
    """The largest set of paths (indices) that are pairwise provably non-homotopic."""
    n = len(paths)
    differ = {(i, j): bool(separating_points(paths[i], paths[j], points)) for i in range(n) for j in range(i + 1, n)}
    for size in range(n, 1, -1):
        for combo in itertools.combinations(range(n), size):
            if all(differ[(i, j)] for i, j in itertools.combinations(combo, 2)):
                return list(combo)
    return [0] if n else []


def distinct_label_prefix(labels: Sequence[object]) -> int:
    """How many leading paths carry pairwise different labels (the core's `Path.homotopy`)."""
    seen = set()
    for n, label in enumerate(labels):
        if label in seen:
            return n
        seen.add(label)
    return len(labels)


def pairwise_non_homotopic(paths: Sequence[np.ndarray], points: Sequence[np.ndarray]) -> List[tuple]:
    """The pairs (i, j) of paths that this checker cannot prove non-homotopic (no obstacle point
    separates them): empty when every pair is."""
    return [(i, j) for i, j in itertools.combinations(range(len(paths)), 2) if not separating_points(paths[i], paths[j], points)]
