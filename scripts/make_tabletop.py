"""Write python/morseplan/data/tabletop.urdf and tabletop.json: the built-in Tabletop scene (the
project's own geometry, after the paper's Fig. 4d: a PR2-like robot at a table).

The robot: a fixed base and torso with two 7-DOF arms (shoulder pan, shoulder lift, upper-arm
roll, elbow flex, forearm roll, wrist flex, wrist roll), PR2 proportions, links as boxes and
cylinders: 14 DOF. On the table stands a low panel; the default query takes both hands from in
front of it to behind it, which they can do round either side or over the top.
The query is found by a seeded search over joint space (hand positions by forward kinematics).
Run it again after changing the layout: `python scripts/make_tabletop.py`.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "python", "morseplan", "data")

TABLE_TOP = 0.74
TABLE_X = (0.25, 1.05)
TABLE_Y = (-0.7, 0.7)
CRATE = {"size": (0.04, 0.9, 0.22), "xyz": (0.6, 0.0, TABLE_TOP + 0.11)}


def box_link(name, size, xyz=(0, 0, 0)):
    return f"""  <link name="{name}">
    <collision><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry></collision>
  </link>"""


def cyl_link(name, r, length, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return f"""  <link name="{name}">
    <collision><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/><geometry><cylinder radius="{r}" length="{length}"/></geometry></collision>
  </link>"""


def joint(name, kind, parent, child, xyz, axis, limits=None):
    lim = f'\n    <limit lower="{limits[0]}" upper="{limits[1]}" effort="30" velocity="3"/>' if limits else ""
    return f"""  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{lim}
  </joint>"""


def arm(side: str, s: int) -> list:
    p = side[0]
    half = math.pi / 2
    pan = (-0.7, 2.3) if s > 0 else (-2.3, 0.7)
    roll = (-3.9, 0.8) if s > 0 else (-0.8, 3.9)
    return [
        cyl_link(f"{p}_shoulder_pan_link", 0.06, 0.14),
        joint(f"{p}_shoulder_pan_joint", "revolute", "torso", f"{p}_shoulder_pan_link", (0.05, 0.24 * s, 1.15), (0, 0, 1), pan),
        box_link(f"{p}_shoulder_lift_link", (0.08, 0.08, 0.08)),
        joint(f"{p}_shoulder_lift_joint", "revolute", f"{p}_shoulder_pan_link", f"{p}_shoulder_lift_link", (0.1, 0, 0), (0, 1, 0), (-0.5, 1.4)),
        cyl_link(f"{p}_upper_arm_link", 0.045, 0.28, xyz=(0.2, 0, 0), rpy=(0, half, 0)),
        joint(f"{p}_upper_arm_roll_joint", "revolute", f"{p}_shoulder_lift_link", f"{p}_upper_arm_link", (0, 0, 0), (1, 0, 0), roll),
        box_link(f"{p}_elbow_flex_link", (0.07, 0.07, 0.07)),
        joint(f"{p}_elbow_flex_joint", "revolute", f"{p}_upper_arm_link", f"{p}_elbow_flex_link", (0.4, 0, 0), (0, 1, 0), (-2.3, 0.0)),
        cyl_link(f"{p}_forearm_link", 0.035, 0.2, xyz=(0.16, 0, 0), rpy=(0, half, 0)),
        joint(f"{p}_forearm_roll_joint", "continuous", f"{p}_elbow_flex_link", f"{p}_forearm_link", (0, 0, 0), (1, 0, 0)),
        box_link(f"{p}_wrist_flex_link", (0.04, 0.04, 0.04)),
        joint(f"{p}_wrist_flex_joint", "revolute", f"{p}_forearm_link", f"{p}_wrist_flex_link", (0.32, 0, 0), (0, 1, 0), (-2.1, 0.0)),
        box_link(f"{p}_gripper_link", (0.12, 0.08, 0.03), xyz=(0.09, 0, 0)),
        joint(f"{p}_wrist_roll_joint", "continuous", f"{p}_wrist_flex_link", f"{p}_gripper_link", (0, 0, 0), (1, 0, 0)),
    ]


#: Pairs that touch by construction around the shoulders (an SRDF would disable them too).
IGNORE = [["l_shoulder_pan_link", "l_upper_arm_link"], ["r_shoulder_pan_link", "r_upper_arm_link"]]


def urdf() -> str:
    parts = ['<?xml version="1.0"?>', '<robot name="dual_arm">', box_link("base", (0.66, 0.66, 0.3), (0, 0, 0.15)), box_link("torso", (0.3, 0.44, 0.95), (-0.08, 0, 0.78))]
    parts.append(joint("torso_fixed", "fixed", "base", "torso", (0, 0, 0), (0, 0, 1)))
    parts.append(box_link("head", (0.2, 0.28, 0.16), (0, 0, 0)))
    parts.append(joint("head_fixed", "fixed", "torso", "head", (-0.05, 0, 1.4), (0, 0, 1)))
    parts += arm("left", 1) + arm("right", -1)
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def scene_obstacles() -> list:
    top = {"name": "table_top", "shape": "box", "size": [TABLE_X[1] - TABLE_X[0], TABLE_Y[1] - TABLE_Y[0], 0.04], "xyz": [sum(TABLE_X) / 2, 0.0, TABLE_TOP - 0.02]}
    legs = []
    for i, (x, y) in enumerate([(TABLE_X[0] + 0.04, TABLE_Y[0] + 0.04), (TABLE_X[0] + 0.04, TABLE_Y[1] - 0.04), (TABLE_X[1] - 0.04, TABLE_Y[0] + 0.04), (TABLE_X[1] - 0.04, TABLE_Y[1] - 0.04)]):
        legs.append({"name": f"table_leg{i}", "shape": "box", "size": [0.05, 0.05, TABLE_TOP - 0.04], "xyz": [x, y, (TABLE_TOP - 0.04) / 2]})
    crate = {"name": "panel", "shape": "box", "size": list(CRATE["size"]), "xyz": list(CRATE["xyz"])}
    floor = {"name": "floor", "shape": "box", "size": [3.0, 3.0, 0.02], "xyz": [0.4, 0.0, -0.011]}
    return [top] + legs + [crate, floor]


def find_query(seed: int = 7):
    """Both grippers in front of the crate (start) and behind it (goal), valid, with the
    straight joint-space motion between them blocked."""
    import morseplan as mp

    robot = mp.Robot.from_urdf(os.path.join(DATA, "tabletop.urdf"), ignore_pairs=IGNORE)
    scene = mp.Scene((-1.0, -1.5, 0.0), (2.0, 1.5, 2.0))
    from morseplan import scenefile

    scene = scenefile.scene_from_dict({"format": scenefile.FORMAT, "bounds": {"lower": [-1.0, -1.5, -0.05], "upper": [2.0, 1.5, 2.0]}, "obstacles": scene_obstacles()})
    rm = mp.Roadmap.build(scene, robot, samples=20, seed=0, topology=False)
    rng = np.random.default_rng(seed)
    names = [l.name for l in robot.links]
    lg, rg = names.index("l_gripper_link"), names.index("r_gripper_link")
    cx, cy, cz = CRATE["xyz"]
    sx, sy, sz = CRATE["size"]

    def hand(q, k):
        return robot.link_poses(q)[k][:3, 3]

    # Valid configurations, and where each puts its wrists.
    pool = mp.Roadmap.build(scene, robot, samples=40000, seed=seed, topology=False).vertices()
    wrists = {k: np.array([hand(q, k) for q in pool]) for k in (lg, rg)}

    def in_zone(p: np.ndarray, front: bool, left: bool) -> np.ndarray:
        x = (p[:, 0] > 0.3) & (p[:, 0] < cx - sx / 2 - 0.1) if front else (p[:, 0] > cx + sx / 2 + 0.05) & (p[:, 0] < TABLE_X[1] - 0.1)
        y = (p[:, 1] > 0.05) & (p[:, 1] < 0.45) if left else (p[:, 1] < -0.05) & (p[:, 1] > -0.45)
        z = (p[:, 2] > TABLE_TOP + 0.05) & (p[:, 2] < cz + sz / 2 - 0.02)
        return x & y & z

    def pick(front: bool) -> np.ndarray:
        """Left arm from one valid sample with its wrist in the zone, right arm from another:
        the combination must be valid too."""
        left = np.nonzero(in_zone(wrists[lg], front, True))[0]
        right = np.nonzero(in_zone(wrists[rg], front, False))[0]
        for i in rng.permutation(left):
            for j in rng.permutation(right)[:50]:
                q = np.concatenate([pool[i][:7], pool[j][7:]])
                if rm.is_valid(q):
                    return q
        raise RuntimeError(f"no valid {'front' if front else 'back'} configuration ({len(left)} left, {len(right)} right candidates)")

    start = pick(True)
    for _ in range(100):
        goal = pick(False)
        if not rm.motion_valid(start, goal):
            return start, goal
    raise RuntimeError("straight line never blocked")


def main() -> None:
    with open(os.path.join(DATA, "tabletop.urdf"), "w") as fh:
        fh.write(urdf())
    start, goal = find_query()
    doc = {
        "format": "morseplan.scene/1",
        "name": "tabletop",
        "description": "Table-top after the paper's Fig. 4d: a fixed-base dual-arm robot (two 7-DOF arms on a torso, PR2-like proportions: 14 DOF) at a table with a crate on it; the default query takes both grippers from in front of the crate to behind it. Moving obstacles are free-flying cubes above the table.",
        "planar": False,
        "bounds": {"lower": [-1.0, -1.5, -0.05], "upper": [2.0, 1.5, 2.0]},
        "robot": {"kind": "urdf", "name": "dual_arm", "file": "tabletop.urdf", "ignore_pairs": IGNORE},
        "query": {"start": [round(float(x), 6) for x in start], "goal": [round(float(x), 6) for x in goal]},
        "defaults": {"samples": 10000, "obstacle_range": [3, 18]},
        # Cubes (the authors' 8 cm cubeA) fly above the panel and the far half of the table: they
        # congest the way over the panel, and leave the ways round it.
        "moving_obstacles": {
            "kind": "free_box",
            "size": [0.08, 0.08, 0.08],
            "bounds": {"lower": [CRATE["xyz"][0] - 0.05, TABLE_Y[0], CRATE["xyz"][2] + CRATE["size"][2] / 2 + 0.09], "upper": [TABLE_X[1], TABLE_Y[1], 1.6]},
        },
        "obstacles": scene_obstacles(),
    }
    text = json.dumps({k: v for k, v in doc.items() if k != "obstacles"}, indent=2)[:-2]
    text += ',\n  "obstacles": [\n' + ",\n".join("    " + json.dumps(o) for o in doc["obstacles"]) + "\n  ]\n}\n"
    with open(os.path.join(DATA, "tabletop.json"), "w") as fh:
        fh.write(text)
    print("wrote tabletop.urdf and tabletop.json")


if __name__ == "__main__":
    main()
