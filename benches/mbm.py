"""MotionBenchMaker problems for the Panda (Chamzas et al., RA-L 2022), as VAMP ships them:
its 59-sphere Panda (``panda_spherized.urdf``, the model VAMP and its users check) with the
Panda's SRDF, planning group ``panda_arm``, and the MBM scenes (MoveIt YAML: boxes, cylinders,
spheres) and requests (joint-space start and goal). Per problem: a roadmap with topology
(``--samples``, default 10,000), then the static query (``Roadmap.query``; median of
``--repeats`` calls); a query whose start or goal straight links cannot join to the roadmap is
joined by local growth. Every returned path is re-checked by tests/independent.py (python-fcl
spheres, its own kinematics) at a quarter of the planner's resolution.

The data come from the PyPI source distribution of ``vamp-planner`` (read from the index, about
65 MB, once; kept in ``--data``): its ``resources/panda`` folder.

    python benches/mbm.py                             # 2 problems of each of the 7 families
    python benches/mbm.py --problems 5 --out docs/results
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import tarfile
import time
from typing import Dict, List, Tuple

import numpy as np

import morseplan as mp

HERE = os.path.dirname(os.path.abspath(__file__))
VAMP = "vamp-planner==0.6.4"
FAMILIES = ["bookshelf_small", "bookshelf_tall", "bookshelf_thin", "box", "cage", "table_pick", "table_under_pick"]
JOINTS = [f"panda_joint{k}" for k in range(1, 8)]


def download_sdist(data: str) -> None:
    """The vamp-planner source distribution from the package index's simple API (PEP 503),
    checked against the index's SHA-256. Not `pip download --no-binary`: that prepares the
    sdist's metadata, building its build dependencies (CMake among them) from source first."""
    import hashlib
    import re
    import urllib.parse
    import urllib.request

    name, version = VAMP.split("==")
    # pip's own index when one is configured (a mirror), else PyPI's.
    index_url = os.environ.get("PIP_INDEX_URL", "https://pypi.org/simple").rstrip("/")
    with urllib.request.urlopen(f"{index_url}/{name}/", timeout=60) as r:
        index = r.read().decode()
    filename = f"{name.replace('-', '_')}-{version}.tar.gz"
    found = re.search(r'href="([^"#]*' + re.escape(filename) + r')#sha256=([0-9a-f]{64})"', index)
    if found is None:
        raise SystemExit(f"{filename} is not on the package index")
    with urllib.request.urlopen(urllib.parse.urljoin(f"{index_url}/{name}/", found.group(1)), timeout=600) as r:
        blob = r.read()
    if hashlib.sha256(blob).hexdigest() != found.group(2):
        raise SystemExit(f"{filename}: its SHA-256 is not the index's")
    tmp = os.path.join(data, filename + ".part")
    with open(tmp, "wb") as fh:
        fh.write(blob)
    os.replace(tmp, os.path.join(data, filename))


def fetch(data: str) -> str:
    """The folder holding panda_spherized.urdf, panda.srdf and problems/ (downloaded once)."""
    panda = os.path.join(data, "panda")
    if os.path.isdir(os.path.join(panda, "problems")):
        return panda
    os.makedirs(data, exist_ok=True)
    if not glob.glob(os.path.join(data, "vamp_planner-*.tar.gz")):
        download_sdist(data)
    sdist = sorted(glob.glob(os.path.join(data, "vamp_planner-*.tar.gz")))[-1]
    os.makedirs(panda, exist_ok=True)
    with tarfile.open(sdist) as tf:
        for m in tf.getmembers():
            parts = m.name.split("/")
            if len(parts) == 4 and parts[1:3] == ["resources", "panda"] and m.isfile():
                with open(os.path.join(panda, parts[3]), "wb") as fh:
                    fh.write(tf.extractfile(m).read())  # type: ignore[union-attr]
    with tarfile.open(os.path.join(panda, "problems.tar.bz2"), "r:bz2") as tf:
        tf.extractall(panda, filter="data")
    return panda


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def pose(p: dict) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat_matrix(p["orientation"])
    m[:3, 3] = p["position"]
    return m


def problem(panda: str, family: str, index: int) -> Tuple[mp.Scene, np.ndarray, np.ndarray]:
    """The MoveIt scene (a primitive per collision object) and the request's start and goal."""
    import yaml

    folder = os.path.join(panda, "problems", f"{family}_panda")
    with open(os.path.join(folder, f"scene{index:04d}.yaml")) as fh:
        doc = yaml.safe_load(fh)
    scene = mp.Scene([-1.5] * 3, [1.5] * 3, name=f"{family}{index}")
    for co in doc["world"]["collision_objects"]:
        base = pose(co["pose"]) if "pose" in co else np.eye(4)
        for prim, prim_pose in zip(co["primitives"], co["primitive_poses"]):
            m, dims, name = base @ pose(prim_pose), prim["dimensions"], co["id"]
            if prim["type"] == "box":
                scene.add_box(name, dims, m)
            elif prim["type"] == "cylinder":
                scene.add_cylinder(name, dims[1], dims[0], m)
            elif prim["type"] == "sphere":
                scene.add_sphere(name, dims[0], m)
            else:
                raise ValueError(f"{folder}: unknown primitive {prim['type']!r}")
    with open(os.path.join(folder, f"request{index:04d}.yaml")) as fh:
        req = yaml.safe_load(fh)
    js = req["start_state"]["joint_state"]
    start = np.array([js["position"][js["name"].index(j)] for j in JOINTS])
    goal_of = {c["joint_name"]: c["position"] for c in req["goal_constraints"][0]["joint_constraints"]}
    return scene, start, np.array([goal_of[j] for j in JOINTS])


def run_problem(robot: mp.Robot, scene: mp.Scene, start, goal, args) -> Dict[str, object]:
    from independent import count_collisions

    t0 = time.perf_counter()
    rm = mp.Roadmap.build(scene, robot, samples=args.samples, seed=args.seed)
    row: Dict[str, object] = {"build_s": time.perf_counter() - t0, "components": rm.num_components, "edges": rm.num_edges}
    times: List[float] = []
    path = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        path = rm.query(start, goal)
        times.append(time.perf_counter() - t0)
    assert path is not None
    row["query_ms"] = 1000.0 * float(np.median(times))
    row["first_query_ms"] = 1000.0 * times[0]
    row["solved"] = bool(path.success)
    row["reason"] = path.reason
    if path.success:
        v = np.asarray(path.vertices)
        row["local_nodes"] = int(np.sum(v[1:-1] < 0))
        row["length"] = float(path.length)
        res = np.asarray(rm.space["resolution"]) / 4.0
        row["collisions"] = count_collisions(scene, robot, path.configs, res)
    return row


def markdown(rows: List[dict], header: str) -> str:
    out = [
        header,
        "",
        "| problem | build + topology s | components | static query ms (median; first) | solved | local nodes | length | collisions (independent) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        solved = "yes" if r["solved"] else f"no: {r['reason']}"
        out.append(
            f"| {r['problem']} | {r['build_s']:.2f} | {r['components']} | {r['query_ms']:.2f}; {r['first_query_ms']:.2f} | {solved} | {r.get('local_nodes', '-')} | {r.get('length', float('nan')):.2f} | {r.get('collisions', '-')} |"
        )
    solved = [r for r in rows if r["solved"]]
    out += [
        "",
        f"solved {len(solved)} of {len(rows)}; build median {np.median([r['build_s'] for r in rows]):.2f} s; static query median {np.median([r['query_ms'] for r in rows]):.2f} ms; "
        f"colliding configurations on re-check: {sum(int(r.get('collisions', 0)) for r in solved)}",
    ]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(os.path.expanduser("~"), ".cache", "morseplan-bench", "vamp"), help="where the vamp-planner sources are kept")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--problems", type=int, default=2, help="problems per family (request/scene 1..N)")
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None, help="folder for mbm.md")
    args = ap.parse_args()
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from common import machine, write_text

    panda = fetch(args.data)
    robot = mp.Robot.from_urdf(os.path.join(panda, "panda_spherized.urdf"), srdf=os.path.join(panda, "panda.srdf"), group="panda_arm")
    rows = []
    for family in args.families.split(","):
        for index in range(1, args.problems + 1):
            scene, start, goal = problem(panda, family, index)
            row = {"problem": f"{family} {index}", **run_problem(robot, scene, start, goal, args)}
            print(f"{row['problem']}: build {row['build_s']:.2f} s, query {row['query_ms']:.2f} ms, solved {row['solved']} {row.get('local_nodes', '')}", flush=True)
            rows.append(row)
    header = f"# MotionBenchMaker, Panda (VAMP's 59-sphere model)\n\nmachine: {machine()}; samples {args.samples}, seed {args.seed}, query median of {args.repeats}. `python benches/mbm.py {' '.join(sys.argv[1:])}`"
    md = markdown(rows, header)
    print("\n" + md)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        write_text(os.path.join(args.out, "mbm.md"), md + "\n")
        print(f"wrote {os.path.join(args.out, 'mbm.md')}")


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    main()
