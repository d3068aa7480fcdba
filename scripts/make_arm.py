"""Generate the built-in `arm` scene: a 7-DOF arm with Panda-class proportions whose collision
geometry is spheres (the common "spherized" form), its SRDF, and a table with a shelf of 12
primitives. Writes python/morseplan/data/arm.urdf, arm.srdf and arm.json.

The URDF is written the way public spherized arm models are: fixed joints carry
`<axis xyz="0 0 0"/>`, a finger joint carries a `<mimic>` tag, every link's collision geometry is
a list of `<sphere>`s. Run: python scripts/make_arm.py
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "python", "morseplan", "data")

HALF_PI = math.pi / 2

# (name, parent, xyz, rpy, limits) of the seven revolute joints, all about their local z.
JOINTS = [
    ("j1", "link0", (0.0, 0.0, 0.34), (0.0, 0.0, 0.0), (-2.8, 2.8)),
    ("j2", "link1", (0.0, 0.0, 0.0), (-HALF_PI, 0.0, 0.0), (-1.7, 1.7)),
    ("j3", "link2", (0.0, -0.32, 0.0), (HALF_PI, 0.0, 0.0), (-2.8, 2.8)),
    ("j4", "link3", (0.08, 0.0, 0.0), (HALF_PI, 0.0, 0.0), (-3.0, -0.1)),
    ("j5", "link4", (-0.08, 0.39, 0.0), (-HALF_PI, 0.0, 0.0), (-2.8, 2.8)),
    ("j6", "link5", (0.0, 0.0, 0.0), (HALF_PI, 0.0, 0.0), (0.0, 3.7)),
    ("j7", "link6", (0.09, 0.0, 0.0), (HALF_PI, 0.0, 0.0), (-2.8, 2.8)),
]

# Spheres of each link in its own frame: (x, y, z, r).
SPHERES = {
    "link0": [(0.0, 0.0, 0.05, 0.09), (0.0, 0.0, 0.17, 0.07), (-0.06, 0.0, 0.06, 0.07)],
    "link1": [(0.0, -0.07, 0.0, 0.065), (0.0, -0.02, 0.0, 0.065), (0.0, 0.0, -0.11, 0.065), (0.0, 0.0, -0.17, 0.065)],
    "link2": [(0.0, 0.0, 0.03, 0.065), (0.0, 0.0, 0.08, 0.065), (0.0, -0.11, 0.0, 0.06), (0.0, -0.17, 0.0, 0.06)],
    "link3": [(0.0, 0.0, -0.1, 0.06), (0.0, 0.0, -0.05, 0.055), (0.08, 0.06, 0.0, 0.055), (0.08, 0.02, 0.0, 0.055)],
    "link4": [(-0.08, 0.1, 0.0, 0.06), (0.0, 0.0, 0.02, 0.055), (0.0, 0.0, 0.06, 0.055), (-0.08, 0.06, 0.0, 0.055)],
    "link5": [
        (0.0, 0.055, 0.0, 0.06),
        (0.0, 0.08, 0.0, 0.06),
        (0.0, 0.0, -0.22, 0.06),
        (0.0, 0.05, -0.18, 0.05),
        (0.01, 0.08, -0.14, 0.025),
        (0.01, 0.085, -0.11, 0.025),
        (0.01, 0.09, -0.08, 0.025),
        (0.01, 0.095, -0.05, 0.025),
        (-0.01, 0.08, -0.14, 0.025),
        (-0.01, 0.085, -0.11, 0.025),
        (-0.01, 0.09, -0.08, 0.025),
        (-0.01, 0.095, -0.05, 0.025),
    ],
    "link6": [(0.0, 0.0, 0.0, 0.05), (0.08, -0.01, 0.0, 0.05), (0.08, 0.035, 0.0, 0.052)],
    "link7": [(0.0, 0.0, 0.07, 0.05), (0.02, 0.04, 0.08, 0.025), (0.04, 0.02, 0.08, 0.025), (0.04, 0.06, 0.085, 0.02), (0.06, 0.04, 0.085, 0.02)],
    "hand": [(0.0, y, z, r) for z, r in ((0.01, 0.028), (0.03, 0.026), (0.05, 0.024)) for y in (-0.075, -0.045, -0.015, 0.015, 0.045, 0.075)],
    "finger_left": [(0.0, 0.015, 0.022, 0.012), (0.0, 0.008, 0.044, 0.012)],
    "finger_right": [(0.0, -0.015, 0.022, 0.012), (0.0, -0.008, 0.044, 0.012)],
}

# Fixed joints: (name, parent, child, xyz, rpy, mimic of).
FIXED = [
    ("flange", "link7", "link8", (0.0, 0.0, 0.11), (0.0, 0.0, 0.0), None),
    ("hand_joint", "link8", "hand", (0.0, 0.0, 0.0), (0.0, 0.0, -math.pi / 4), None),
    ("finger_joint_left", "hand", "finger_left", (0.0, 0.04, 0.058), (0.0, 0.0, 0.0), None),
    ("finger_joint_right", "hand", "finger_right", (0.0, -0.04, 0.058), (0.0, 0.0, 0.0), "finger_joint_left"),
    ("tcp_joint", "hand", "tcp", (0.0, 0.0, 0.105), (0.0, 0.0, 0.0), None),
]

LINKS = ["link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "link8", "hand", "finger_left", "finger_right", "tcp"]


def fmt(v) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def urdf() -> str:
    out = ['<?xml version="1.0"?>', '<robot name="arm7">']
    for name in LINKS:
        out.append(f'  <link name="{name}">')
        for x, y, z, r in SPHERES.get(name, []):
            out.append(f'    <collision><origin xyz="{fmt((x, y, z))}" rpy="0 0 0"/><geometry><sphere radius="{r}"/></geometry></collision>')
        out.append("  </link>")
    for k, (name, parent, xyz, rpy, (lo, hi)) in enumerate(JOINTS):
        child = f"link{k + 1}"
        out.append(
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="50" velocity="2.0"/></joint>'
        )
    for name, parent, child, xyz, rpy, mimic in FIXED:
        tag = f'<mimic joint="{mimic}"/>' if mimic else ""
        out.append(f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/><axis xyz="0 0 0"/>{tag}</joint>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def srdf() -> str:
    """Pairs that never collide or always touch (adjacent and near-adjacent links): what a MoveIt
    setup assistant would write for this arm."""
    chain = ["link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand", "finger_left", "finger_right"]
    pairs = set()
    for i, a in enumerate(chain[:8]):
        for b in chain[i + 1 : i + 3]:
            pairs.add((a, b))
    pairs |= {
        ("link0", "link3"),
        ("link1", "link3"),
        ("link2", "link4"),
        ("link3", "link5"),
        ("link3", "link6"),
        ("link3", "link7"),
        ("link4", "link6"),
        ("link4", "link7"),
        ("link5", "link7"),
        ("link5", "hand"),
        ("link6", "hand"),
        ("link6", "finger_left"),
        ("link6", "finger_right"),
        ("link7", "hand"),
        ("link7", "finger_left"),
        ("link7", "finger_right"),
        ("hand", "finger_left"),
        ("hand", "finger_right"),
        ("finger_left", "finger_right"),
        ("link4", "hand"),
        ("link4", "finger_left"),
        ("link4", "finger_right"),
    }
    lines = ['<?xml version="1.0"?>', '<robot name="arm7">', '  <group name="arm"><chain base_link="link0" tip_link="tcp"/></group>']
    for a, b in sorted(pairs):
        lines.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="Never"/>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def scene() -> dict:
    """A table in front of the arm, a two-slot shelf on it, a post and a few small objects: 12
    primitives. The query lifts the hand from beside the shelf into its upper slot."""
    obstacles = [
        {"name": "table", "shape": "box", "size": [0.8, 1.4, 0.04], "xyz": [0.65, 0.0, 0.18]},
        {"name": "shelf_left", "shape": "box", "size": [0.3, 0.02, 0.6], "xyz": [0.75, 0.26, 0.5]},
        {"name": "shelf_right", "shape": "box", "size": [0.3, 0.02, 0.6], "xyz": [0.75, -0.26, 0.5]},
        {"name": "shelf_back", "shape": "box", "size": [0.02, 0.54, 0.6], "xyz": [0.91, 0.0, 0.5]},
        {"name": "shelf_mid", "shape": "box", "size": [0.3, 0.5, 0.02], "xyz": [0.75, 0.0, 0.5]},
        {"name": "shelf_top", "shape": "box", "size": [0.3, 0.54, 0.02], "xyz": [0.75, 0.0, 0.81]},
        {"name": "post", "shape": "cylinder", "radius": 0.03, "length": 0.5, "xyz": [0.45, -0.45, 0.45]},
        {"name": "bottle", "shape": "cylinder", "radius": 0.035, "length": 0.2, "xyz": [0.45, 0.4, 0.3]},
        {"name": "ball", "shape": "sphere", "radius": 0.06, "xyz": [0.38, -0.2, 0.26]},
        {"name": "mug", "shape": "cylinder", "radius": 0.04, "length": 0.1, "xyz": [0.75, 0.05, 0.56]},
        {"name": "rail", "shape": "capsule", "radius": 0.015, "length": 0.5, "xyz": [0.3, 0.0, 0.75], "rpy_deg": [90, 0, 0]},
        {"name": "box", "shape": "box", "size": [0.1, 0.1, 0.08], "xyz": [0.72, -0.1, 0.24]},
    ]
    return {
        "format": "morseplan.scene/1",
        "name": "arm",
        "description": "A 7-DOF arm of 61 collision spheres (URDF with an SRDF) at a table with a two-slot shelf: 12 primitives; moving obstacles are 8 cm cubes over the table.",
        "planar": False,
        "bounds": {"lower": [-1.0, -1.0, -0.2], "upper": [1.3, 1.0, 1.4]},
        "robot": {"kind": "urdf", "file": "arm.urdf", "srdf": "arm.srdf"},
        "query": {"start": [-0.793, -1.363, 1.274, -2.603, -0.648, 3.684, 0.335], "goal": [1.347, 0.492, -1.561, -1.926, 0.692, 3.428, -1.11]},
        "defaults": {"samples": 10000, "obstacle_range": [2, 10]},
        "moving_obstacles": {"kind": "free_box", "name": "cube", "size": [0.08, 0.08, 0.08], "bounds": {"lower": [0.3, -0.6, 0.25], "upper": [1.0, 0.6, 1.0]}},
        "obstacles": obstacles,
    }


def model() -> dict:
    """The arm as plain data, for the core's `cargo bench` (which has no URDF reader)."""
    joints = [{"name": n, "parent": p, "child": f"link{k + 1}", "type": "revolute", "xyz": list(x), "rpy": list(r), "lower": lo, "upper": hi} for k, (n, p, x, r, (lo, hi)) in enumerate(JOINTS)]
    joints += [{"name": n, "parent": p, "child": c, "type": "fixed", "xyz": list(x), "rpy": list(r)} for n, p, c, x, r, _ in FIXED]
    return {
        "links": [{"name": n, "spheres": [list(s) for s in SPHERES.get(n, [])]} for n in LINKS],
        "joints": joints,
        "srdf_pairs": [line.split('"')[1:4:2] for line in srdf().splitlines() if "disable_collisions" in line],
    }


def main() -> None:
    with open(os.path.join(DATA, "arm.urdf"), "w") as fh:
        fh.write(urdf())
    with open(os.path.join(DATA, "arm.srdf"), "w") as fh:
        fh.write(srdf())
    with open(os.path.join(DATA, "arm.json"), "w") as fh:
        json.dump(scene(), fh, indent=1)
        fh.write("\n")
    with open(os.path.join(HERE, "..", "rust", "morseplan-core", "benches", "arm_model.json"), "w") as fh:
        json.dump(model(), fh, separators=(",", ":"))
        fh.write("\n")
    n = sum(len(v) for v in SPHERES.values())
    print(f"wrote arm.urdf ({n} spheres), arm.srdf, arm.json")


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
