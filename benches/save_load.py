"""Build once, plan many: build each scene's roadmap (its default samples), save it, and load it
back; median load time over repeats and the build / load ratio. Also times an animation of one
planning result per scene.

    python benches/save_load.py [--scenes house office pipes tabletop] [--repeats 5] [--animate DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

import morseplan as mp
from common import machine


def one(name: str, repeats: int, folder: str, animate: str) -> None:
    b = mp.scenes.load(name)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=b.samples, seed=1)
    path = os.path.join(folder, f"{name}.mpmap")
    t = time.perf_counter()
    rm.save(path)
    save_s = time.perf_counter() - t
    loads = []
    for _ in range(repeats):
        t = time.perf_counter()
        back = mp.Roadmap.load(path, b.scene, b.robot)
        loads.append(time.perf_counter() - t)
    load_s = float(np.median(loads))
    size = os.path.getsize(path) / 1e6
    print(
        f"{name:9s} {rm.num_vertices:6d} vertices {rm.num_edges:8d} edges  file {size:6.1f} MB  build {rm.build_time_s:7.2f} s  save {1000 * save_s:7.1f} ms  load {1000 * load_s:7.1f} ms  build/load {rm.build_time_s / load_s:6.0f}x",
        flush=True,
    )
    if animate:
        lo = b.obstacle_range[0]
        obstacles = mp.MovingObstacles.random(back, lo, seed=1, avoid=b.start, body=b.obstacle_robot, bounds=b.obstacle_bounds)
        r = mp.RecoveryPlanner(back, b.start, b.goal).plan(obstacles)
        if r.success:
            info = r.animate(os.path.join(animate, f"{name}.gif"))
            print(f"{'':9s} animation: {info.frames} frames in {info.render_s:.1f} s ({1000 * info.render_s / info.frames:.0f} ms a frame), {r.strategy}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["house", "office", "pipes", "tabletop"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--animate", metavar="DIR", help="also write and time one animation per scene into DIR")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as folder:
        for name in args.scenes:
            one(name, args.repeats, folder, args.animate)


if __name__ == "__main__":
    main()
