"""Load times of arms as shipped with the model cache cold and warm (issue #20 item 1).

    python benches/model_cache.py [--arms ur5,panda,xarm7,z1,kinova,ur3_gripper] [--runs 3]

Per arm and run: a fresh interpreter loads the arm (example-robot-data URDF + SRDF,
``Robot.from_urdf`` then its collision model) with an empty cache folder (cold: the convex
pieces and covers computed and stored), then another with that folder (warm: read back).
Medians over --runs; every warm load's model must equal the cold one's (else the run stops).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from common import machine  # noqa: E402

SCRIPT = textwrap.dedent(
    """\
    import json, sys, time
    sys.path.insert(0, sys.argv[2])
    from robots import arm_files
    import morseplan as mp
    urdf, srdf = arm_files(sys.argv[1])
    t = time.perf_counter()
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    robot.core()
    print(json.dumps({"s": time.perf_counter() - t, "model": robot.collision_model}))
    """
)


def load(arm: str, cache: str) -> dict:
    env = {**os.environ, "MORSEPLAN_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", SCRIPT, arm, HERE], env=env, capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arms", default="ur5,panda,xarm7,z1,kinova,ur3_gripper")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    print("| arm | cold load (s, median) | warm load (s, median) | speed-up |\n|---|---|---|---|")
    for arm in args.arms.split(","):
        cold, warm = [], []
        for _ in range(args.runs):
            with tempfile.TemporaryDirectory(prefix="morseplan-cache-bench-") as d:
                c = load(arm, d)
                w = load(arm, d)
                if c["model"] != w["model"]:
                    raise SystemExit(f"{arm}: the model read back differs from the one computed")
                cold.append(c["s"])
                warm.append(w["s"])
        mc, mw = float(np.median(cold)), float(np.median(warm))
        print(f"| {arm} | {mc:.2f} | {mw:.2f} | {mc / mw:.0f}x |", flush=True)


if __name__ == "__main__":
    main()
