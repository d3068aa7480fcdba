"""Regenerate the topology pictures in docs/: the built-in House, and the authors' House and
Office (read from ../shared/paper-envs; skipped with a message when absent).

    python scripts/topology_pictures.py [--paper-envs DIR] [--out docs]
"""

from __future__ import annotations

import argparse
import os

import morseplan as mp
from morseplan import plot, pmpl

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--paper-envs", default=os.path.join(HERE, "..", "..", "shared", "paper-envs"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "docs"))
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    house = mp.scenes.load("house")
    rm = mp.Roadmap.build(house.scene, house.robot, samples=args.samples, seed=args.seed)
    paths = rm.diverse_paths(house.start, house.goal)
    out = os.path.join(args.out, "topology-house.png")
    plot.topology_figure(
        rm, house.start, house.goal, paths, title=f"built-in house: {rm.topology.num_critical} critical points, {rm.topology.num_regions} regions, {len(paths)} diverse paths", out=out
    )
    print("wrote", out)

    authors = [
        ("House", "kuka.env", "boxy.robot", "CfgExamplesKuka.xml", True),
        ("Office", "bright-furnished.env", "boxy.robot", "CfgExamplesBright.xml", False),
    ]
    for folder, env, robot, xml, hulls in authors:
        base = os.path.join(args.paper_envs, folder)
        if not os.path.isdir(base):
            print(f"skipping the authors' {folder}: {base} not found")
            continue
        scene = mp.Scene.from_pmpl(os.path.join(base, env))
        rob = mp.Robot.from_pmpl(os.path.join(base, robot))
        if hulls:
            rob = rob.simplified()
        s, g = pmpl.read_xml_query(os.path.join(base, xml), rob.dof)
        s, g = pmpl.denormalise(s, rob.angular_dofs), pmpl.denormalise(g, rob.angular_dofs)
        rm = mp.Roadmap.build(scene, rob, samples=args.samples, seed=args.seed)
        paths = rm.diverse_paths(s, g)
        out = os.path.join(args.out, f"topology-authors-{folder.lower()}.png")
        plot.topology_figure(rm, s, g, paths, title=f"authors' {folder} ({env}): {rm.topology.num_critical} critical points, {len(paths)} diverse paths", out=out)
        print("wrote", out)


if __name__ == "__main__":
    main()
