"""Write python/morseplan/data/pipes.json: the built-in Pipes scene (the project's own geometry,
after the paper's Fig. 4c; the authors' tunnel mesh was never published).

A 40 x 40 x 40 solid block with a network of square pipes 8 units wide carved into it: the
twelve edges of a cube of side 24 around the centre, and one pipe across the middle of each face.
Between opposite corners there are many routes. The solid is stored as boxes (the voxels of the
block outside the pipes, merged greedily), so the scene is exact and fast to check.
Run it again after changing the layout: `python scripts/make_pipes.py`.
"""

from __future__ import annotations

import itertools
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "python", "morseplan", "data", "pipes.json")

HALF = 20.0  # the block is [-20, 20]^3
CELL = 1.0
W = 8.0  # pipe width
E = 12.0  # the cube's edges are at +-E


def pipes():
    """(axis, centre of the cross-section, extent along the axis) of every pipe."""
    out = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        for a, b in itertools.product((-E, E), repeat=2):
            c = [0.0, 0.0, 0.0]
            c[others[0]], c[others[1]] = a, b
            out.append((axis, c, (-E - W / 2, E + W / 2)))
    # One pipe across the middle of each face: on the faces normal to k, along axis (k + 1) % 3.
    for k in range(3):
        axis = (k + 1) % 3
        other = (k + 2) % 3
        for s in (-E, E):
            c = [0.0, 0.0, 0.0]
            c[k] = s
            c[other] = 0.0
            out.append((axis, c, (-E, E)))
    return out


def main() -> None:
    n = int(2 * HALF / CELL)
    centres = -HALF + CELL * (np.arange(n) + 0.5)
    X, Y, Z = np.meshgrid(centres, centres, centres, indexing="ij")
    P = np.stack([X, Y, Z], axis=-1)
    empty = np.zeros((n, n, n), dtype=bool)
    for axis, c, (lo, hi) in pipes():
        inside = (P[..., axis] >= lo) & (P[..., axis] <= hi)
        for k in range(3):
            if k != axis:
                inside &= np.abs(P[..., k] - c[k]) < W / 2
        empty |= inside
    solid = ~empty
    # Greedy merge of solid voxels into boxes: grow along x, then y, then z.
    used = np.zeros_like(solid)
    boxes = []
    for i, j, k in zip(*np.nonzero(solid)):
        if used[i, j, k]:
            continue
        i1 = i
        while i1 + 1 < n and solid[i1 + 1, j, k] and not used[i1 + 1, j, k]:
            i1 += 1
        j1 = j
        while j1 + 1 < n and np.all(solid[i : i1 + 1, j1 + 1, k]) and not np.any(used[i : i1 + 1, j1 + 1, k]):
            j1 += 1
        k1 = k
        while k1 + 1 < n and np.all(solid[i : i1 + 1, j : j1 + 1, k1 + 1]) and not np.any(used[i : i1 + 1, j : j1 + 1, k1 + 1]):
            k1 += 1
        used[i : i1 + 1, j : j1 + 1, k : k1 + 1] = True
        lo = -HALF + CELL * np.array([i, j, k])
        hi = -HALF + CELL * (np.array([i1, j1, k1]) + 1)
        boxes.append({"name": f"rock{len(boxes)}", "shape": "box", "size": [float(x) for x in hi - lo], "xyz": [float(x) for x in (lo + hi) / 2]})
    doc = {
        "format": "morseplan.scene/1",
        "name": "pipes",
        "description": "3D network of square pipes (8 wide) carved in a 40 x 40 x 40 block, after the paper's Fig. 4c: the edges of a cube of side 24 and a pipe across each face; the robot is a free-flying chain of four 1.6 x 0.2 x 0.2 links joined by three revolute joints (9 DOF). The default query goes between opposite corners of the cube.",
        "planar": False,
        "bounds": {"lower": [-HALF, -HALF, -HALF], "upper": [HALF, HALF, HALF]},
        "robot": {"kind": "free_chain", "name": "chain", "links": 4, "link_size": [1.6, 0.2, 0.2]},
        "query": {"start": [-13, -12, -12, 0, 0, 0, 0, 0, 0], "goal": [13, 12, 12, 0, 0, 3.141592653589793, 0, 0, 0]},
        "defaults": {"samples": 10000, "obstacle_range": [5, 25]},
        "obstacles": boxes,
    }
    text = json.dumps({k: v for k, v in doc.items() if k != "obstacles"}, indent=2)[:-2]
    text += ',\n  "obstacles": [\n' + ",\n".join("    " + json.dumps(o) for o in boxes) + "\n  ]\n}\n"
    with open(OUT, "w") as fh:
        fh.write(text)
    json.load(open(OUT))
    print(f"wrote {OUT}: {len(boxes)} boxes, {empty.mean():.1%} of the block is pipe")


if __name__ == "__main__":
    main()
