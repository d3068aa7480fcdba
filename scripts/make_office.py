"""Write python/morseplan/data/office.json, the built-in 2D office (the project's own geometry,
after the paper's Fig. 4a and the scale of the authors' Office).

Two rows of five rooms along a central corridor; every room has a door to the corridor and a
door to each neighbour, so there are many ways between two rooms; desks and round tables inside.
Run it again after changing the layout: `python scripts/make_office.py`.
"""

from __future__ import annotations

import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "python", "morseplan", "data", "office.json")

H = 2.0  # walls and furniture span z in [-1, 1], as does the robot
T = 2.0  # wall thickness
X0, X1 = -170.0, 160.0  # outer walls
Y0, Y1 = -115.0, 125.0
CORRIDOR = (-12.0, 18.0)  # y range of the corridor
DOOR = 14.0
ROOMS = 5


def box(name, x0, y0, x1, y1, yaw=0.0):
    d = {"name": name, "shape": "box", "size": [round(x1 - x0, 6), round(y1 - y0, 6), H], "xyz": [round((x0 + x1) / 2, 6), round((y0 + y1) / 2, 6), 0]}
    if yaw:
        d["rpy_deg"] = [0, 0, yaw]
    return d


def wall_with_doors(name, fixed, lo, hi, doors, vertical):
    """Wall segments along [lo, hi] at coordinate `fixed`, leaving gaps of DOOR at `doors`."""
    out = []
    cuts = sorted(doors)
    a = lo
    pieces = []
    for c in cuts:
        pieces.append((a, c - DOOR / 2))
        a = c + DOOR / 2
    pieces.append((a, hi))
    for k, (p, q) in enumerate(pieces):
        if q - p <= 0:
            continue
        if vertical:
            out.append(box(f"{name}_{k}", fixed - T / 2, p, fixed + T / 2, q))
        else:
            out.append(box(f"{name}_{k}", p, fixed - T / 2, q, fixed + T / 2))
    return out


def main() -> None:
    obs = []
    obs.append(box("outer_s", X0, Y0 - T, X1, Y0))
    obs.append(box("outer_n", X0, Y1, X1, Y1 + T))
    obs.append(box("outer_w", X0 - T, Y0 - T, X0, Y1 + T))
    obs.append(box("outer_e", X1, Y0 - T, X1 + T, Y1 + T))
    width = (X1 - X0) / ROOMS
    centres = [X0 + width * (i + 0.5) for i in range(ROOMS)]
    # Corridor walls with one door per room (staggered so doors do not face each other).
    obs += wall_with_doors("corridor_n", CORRIDOR[1] + T / 2, X0, X1, [c - width * 0.2 for c in centres], vertical=False)
    obs += wall_with_doors("corridor_s", CORRIDOR[0] - T / 2, X0, X1, [c + width * 0.2 for c in centres], vertical=False)
    # Walls between rooms, each with a door to the neighbour.
    for i in range(1, ROOMS):
        x = X0 + width * i
        obs += wall_with_doors(f"rooms_n{i}", x, CORRIDOR[1] + T, Y1, [CORRIDOR[1] + 0.65 * (Y1 - CORRIDOR[1])], vertical=True)
        obs += wall_with_doors(f"rooms_s{i}", x, Y0, CORRIDOR[0] - T, [Y0 + 0.35 * (CORRIDOR[0] - Y0)], vertical=True)
    # Furniture: a desk along a wall and a round table in every room; pillars in the corridor.
    for i, c in enumerate(centres):
        obs.append(box(f"desk_n{i}", c - 16, Y1 - 16, c + 4, Y1 - 6))
        obs.append({"name": f"table_n{i}", "shape": "cylinder", "radius": 7.0, "length": H, "xyz": [round(c + 8, 6), 62.0 if i % 2 else 52.0, 0]})
        obs.append(box(f"desk_s{i}", c - 4, Y0 + 6, c + 16, Y0 + 16))
        obs.append({"name": f"table_s{i}", "shape": "cylinder", "radius": 7.0, "length": H, "xyz": [round(c - 8, 6), -55.0 if i % 2 else -65.0, 0]})
        if 0 < i:
            obs.append(box(f"pillar{i}", c - width / 2 - 3, 0.0, c - width / 2 + 3, 6.0))
    doc = {
        "format": "morseplan.scene/1",
        "name": "office",
        "description": "2D office floor after the paper's Fig. 4a: two rows of five rooms on a central corridor, every room with a door to the corridor and doors to its neighbours, desks and round tables; a 5 x 4 planar box base (x, y, theta). The default query crosses the floor from the north-west room to the south-east one.",
        "planar": True,
        "bounds": {"lower": [-180, -125, -1], "upper": [170, 135, 1]},
        "robot": {"kind": "planar_box", "name": "base", "size": [5, 4, 2]},
        "query": {"start": [-150, 100, 0], "goal": [140, -95, 0]},
        "defaults": {"samples": 10000, "obstacle_range": [5, 25]},
        "obstacles": obs,
    }
    # One obstacle per line keeps the file readable.
    text = json.dumps({k: v for k, v in doc.items() if k != "obstacles"}, indent=2)[:-2]
    text += ',\n  "obstacles": [\n' + ",\n".join("    " + json.dumps(o) for o in obs) + "\n  ]\n}\n"
    with open(OUT, "w") as fh:
        fh.write(text)
    json.load(open(OUT))
    print(f"wrote {OUT}: {len(obs)} obstacles")


if __name__ == "__main__":
    main()
