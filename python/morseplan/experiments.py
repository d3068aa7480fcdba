"""The paper's experiments (Section 5): every scene x obstacle count x seed x planner, one CSV
row per run, then Figures 5-7, Table 1 beside the paper's values, and a summary of ratios.

    python benches/paper.py [--quick] [--out DIR] [--scheduler ADDRESS] [--workers N]
    morseplan bench ...                       (the same)

Runs go to a local process pool by default, or to a Dask cluster with ``--scheduler``. A job is
one (scene, seed): the roadmap is built once (the paper averages DMT time over seeds), the query
prepared once, then every obstacle count and planner is run on it.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from . import _core
from ._output import atomic_write
from .errors import ConfigError, field_error

#: The experiments' planners: the paper's model (t2, t1, replan: the robot never waits), and
#: the same planners with waiting (safe-interval searches; `-wait`).
#: What the paper's Table 1 and Figures 5-7 use (the core's planners).
PAPER_PLANNERS: Tuple[str, ...] = tuple(_core.PLANNERS)
PLANNERS: Tuple[str, ...] = PAPER_PLANNERS + ("t2-wait", "replan-wait")


def planner_and_wait(name: str) -> tuple:
    """("t2", True) for "t2-wait", ("t2", False) for "t2"."""
    return (name[: -len("-wait")], True) if name.endswith("-wait") else (name, False)


def default_paper_envs() -> str:
    """Where the authors' data is looked for: $MORSEPLAN_PAPER_ENVS, else ../shared/paper-envs
    from the working directory (a checkout's root), else beside the package's source tree (an
    editable install); the first that exists, or the working-directory one."""
    candidates = [
        os.environ.get("MORSEPLAN_PAPER_ENVS", ""),
        os.path.join(os.getcwd(), "..", "shared", "paper-envs"),
        os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "paper-envs"),
    ]
    found = [c for c in candidates if c and os.path.isdir(c)]
    return os.path.normpath(found[0] if found else candidates[1])


DEFAULT_PAPER_ENVS = default_paper_envs()

#: Obstacle counts per scene (the paper's ranges).
GRID: Dict[str, List[int]] = {
    "office": [5, 10, 15, 20, 25],
    "house": [2, 4, 6, 8, 10],
    "pipes": [5, 10, 15, 20, 25],
    "pipes-hetero": [5, 20, 35, 50, 70],
    "tabletop": [3, 6, 9, 12, 15, 18],
    "authors-office": [5, 10, 15, 20, 25],
    "authors-house": [2, 4, 6, 8, 10],
}
QUICK_GRID: Dict[str, List[int]] = {"house": [2, 10], "office": [5, 25]}

#: The authors' scenes, read from their PMPL files: folder, env, robot, run configuration, and
#: whether to plan with the robot's convex hull (the House robot is a 12k-triangle mesh).
AUTHORS = {
    "authors-office": ("Office", "bright-furnished.env", "boxy.robot", "CfgExamplesBright.xml", False),
    "authors-house": ("House", "kuka.env", "boxy.robot", "CfgExamplesKuka.xml", True),
}

#: The paper's Table 1: obstacles -> (path length T1, T2, query time T1, T2, original length T1, T2).
PAPER_TABLE1 = {
    "Office": {
        5: (3420, 3420, 62.1, 11.2, 3005, 3005),
        10: (4092, 3992, 111, 11.6, 3121, 3215),
        15: (4092, 3992, 172, 19.5, 3121, 3215),
        20: (4220, 4110, 248, 20.3, 3121, 3215),
        25: (4220, 4220, 315, 26.0, 3121, 3129),
    },
    "House": {
        2: (4806, 4806, 25.6, 28.0, 3827, 3832),
        4: (4973, 4921, 97.0, 30.9, 3861, 3944),
        6: (4991, 4954, 103, 42.6, 3861, 3944),
        8: (5003, 5003, 131, 48.2, 3944, 3944),
        10: (5033, 5033, 155, 50.3, 3944, 3944),
    },
}

COLUMNS = [
    "scene",
    "dof",
    "seed",
    "obstacles",
    "planner",
    "success",
    "strategy",
    "build_time_s",
    "prepare_time_s",
    "repair_time_s",
    "query_time_s",
    "length",
    "original_length",
    "max_deflection",
    "collision_checks",
    "paths_tried",
    "vertices",
    "edges",
    "critical_points",
    "regions",
    "samples",
    "diversity",
    "arrival_time_s",
    "wait_time_s",
]


def load_scene(name: str, paper_envs: str):
    """(scene, robot, start, goal, samples, obstacle body, obstacle bounds)."""
    import morseplan as mp
    from morseplan import pmpl

    if name in AUTHORS:
        folder, env, robot, xml, hulls = AUTHORS[name]
        base = os.path.join(paper_envs, folder)
        if not os.path.isdir(base):
            raise FileNotFoundError(f"the authors' data is not at {paper_envs} (pass --paper-envs DIR): {folder} missing")
        scene = mp.Scene.from_pmpl(os.path.join(base, env))
        rob = mp.Robot.from_pmpl(os.path.join(base, robot))
        if hulls:
            rob = rob.simplified()
        s, g = pmpl.read_xml_query(os.path.join(base, xml), rob.dof)
        return scene, rob, pmpl.denormalise(s, rob.angular_dofs), pmpl.denormalise(g, rob.angular_dofs), 10_000, None, None
    b = mp.scenes.load(name)
    return b.scene, b.robot, b.start, b.goal, b.samples, b.obstacle_robot, b.obstacle_bounds


#: The harness's diversity rule by default: the paper's (every new signature), for Table 1's
#: fidelity; ``--diversity homotopy`` runs the users' default instead.
DEFAULT_DIVERSITY = "signature"


def run_job(
    scene_name: str, seed: int, counts: Sequence[int], planners: Sequence[str], paper_envs: str, samples: Optional[int] = None, max_expansions: int = 20_000, diversity: str = DEFAULT_DIVERSITY
) -> List[dict]:
    """Build once, prepare once (diverse paths by the `diversity` rule), then plan every
    (count, planner). Never raises for a planning failure: that is a row with success = False."""
    import morseplan as mp

    scene, robot, start, goal, default_samples, body, bounds = load_scene(scene_name, paper_envs)
    n = samples or default_samples
    # The paper's rule for motions (every configuration at the resolution): Table 1's fidelity.
    rm = mp.Roadmap.build(scene, robot, samples=n, seed=seed, validation="resolution")
    planner = mp.RecoveryPlanner(rm, start, goal, diversity=diversity)
    topo = rm.topology
    rows = []
    for count in counts:
        obstacles = mp.MovingObstacles.random(rm, count, seed=seed, body=body, avoid=start, bounds=bounds)
        for p in planners:
            name, wait = planner_and_wait(p)
            # timing="uniform": the paper's rule (speed 1.0, whatever the joint velocity limits);
            # smooth=False: the paper's paths as its planners return them.
            r = planner.plan(obstacles, name, wait=wait, max_expansions=max_expansions, timing="uniform", smooth=False)
            m = r.metrics
            rows.append(
                {
                    "scene": scene_name,
                    "dof": robot.dof,
                    "seed": seed,
                    "obstacles": count,
                    "planner": p,
                    "success": int(r.success),
                    "strategy": r.strategy,
                    "build_time_s": rm.build_time_s,
                    "prepare_time_s": m["prepare_time_s"],
                    "repair_time_s": m["repair_time_s"],
                    "query_time_s": m["query_time_s"],
                    "length": m["length"] if r.success else float("nan"),
                    "original_length": m["original_length"],
                    "max_deflection": m["max_deflection"],
                    "collision_checks": m["collision_checks"],
                    "paths_tried": m["paths_tried"],
                    "vertices": rm.num_vertices,
                    "edges": rm.num_edges,
                    "critical_points": topo.num_critical,
                    "regions": topo.num_regions,
                    "samples": n,
                    "diversity": diversity,
                    "arrival_time_s": m["arrival_time_s"],
                    "wait_time_s": m["wait_time_s"],
                }
            )
    return rows


def _check_out(out: str) -> None:
    try:
        os.makedirs(out, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out):
            pass
    except OSError as e:
        raise field_error(ConfigError, "--out", out, f"cannot write there: {e.strerror or e}") from e


def _dask_client(address: str, timeout: float):
    try:
        from distributed import Client
    except ImportError as e:
        raise field_error(ConfigError, "--scheduler", address, "needs the 'distributed' package (pip install distributed)") from e
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as e:
        raise field_error(ConfigError, "--scheduler", address, f"the scheduler did not answer within {timeout:g} s ({type(e).__name__})") from e


def run_sweep(jobs: List[tuple], scheduler=None, workers: Optional[int] = None, progress: bool = True, timeout: float = 10.0) -> List[dict]:
    """Run (scene, seed, counts, planners, paper_envs, samples) jobs; rows in a stable order.
    `scheduler`: None (process pool), a Dask address, or a distributed.Client."""
    from tqdm import tqdm

    rows: List[dict] = []
    bar = tqdm(total=len(jobs), desc="runs", unit="job", disable=not progress, file=sys.stderr)
    if scheduler is None:
        # Spawned, not forked: a fork would copy the core's thread pool in a broken state.
        import multiprocessing

        with ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(run_job, *j) for j in jobs]
            for f in as_completed(futures):
                rows.extend(f.result())
                bar.update(1)
    else:
        client = _dask_client(scheduler, timeout) if isinstance(scheduler, str) else scheduler
        from distributed import as_completed as dask_completed

        futures = [client.submit(run_job, *j, pure=False) for j in jobs]
        for f in dask_completed(futures):
            rows.extend(f.result())
            bar.update(1)
        if isinstance(scheduler, str):
            client.close()
    bar.close()
    order = {name: i for i, name in enumerate(GRID)}
    rows.sort(key=lambda r: (order.get(r["scene"], 99), r["seed"], r["obstacles"], PLANNERS.index(r["planner"])))
    return rows


def write_csv(rows: List[dict], path: str) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({k: r[k] for k in COLUMNS})
    _atomic_text(path, buf.getvalue())


def _atomic_text(path: str, text: str) -> None:
    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, write)


# ----------------------------------------------------------------------------- aggregation


def _groups(rows: Iterable[dict], scene: str, planner: str) -> Dict[int, List[dict]]:
    out: Dict[int, List[dict]] = {}
    for r in rows:
        if r["scene"] == scene and r["planner"] == planner:
            out.setdefault(int(r["obstacles"]), []).append(r)
    return dict(sorted(out.items()))


def _mean(rows: List[dict], key: str, solved_only: bool = False) -> float:
    xs = [float(r[key]) for r in rows if (r["success"] or not solved_only) and math.isfinite(float(r[key]))]
    return float(np.mean(xs)) if xs else float("nan")


def _median(rows: List[dict], key: str) -> float:
    xs = [float(r[key]) for r in rows if math.isfinite(float(r[key]))]
    return float(np.median(xs)) if xs else float("nan")


def figures(rows: List[dict], out: str) -> List[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plot import save

    scenes = [s for s in GRID if any(r["scene"] == s for r in rows)]
    written = []

    def panels(title: str):
        n = len(scenes)
        cols = min(n, 4)
        rws = int(math.ceil(n / cols))
        fig, axes = plt.subplots(rws, cols, figsize=(4.2 * cols, 3.4 * rws), squeeze=False)
        for ax in axes.flat[n:]:
            ax.axis("off")
        fig.suptitle(title)
        return fig, list(axes.flat[:n])

    fig, axes = panels("Fig. 5: average query time (T2, T1, replanning) and DMT computation time vs moving obstacles")
    for ax, s in zip(axes, scenes):
        for p, style in zip(PAPER_PLANNERS, ("-o", "--s", ":^")):
            g = _groups(rows, s, p)
            ax.plot(list(g), [1000 * _mean(v, "query_time_s") for v in g.values()], style, label=f"query {p}")
        ax.set_yscale("log")
        ax.set_xlabel("moving obstacles")
        ax.set_ylabel("query time (ms, log)")
        ax2 = ax.twinx()
        g = _groups(rows, s, "t2")
        ax2.plot(list(g), [_mean(v, "build_time_s") for v in g.values()], "-", color="0.5", lw=3, alpha=0.5, label="DMT")
        ax2.set_ylabel("DMT time (s)")
        ax2.set_ylim(bottom=0)
        ax.set_title(s)
        if s == scenes[0]:
            ax.legend(fontsize=7, loc="upper left")
            ax2.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    written.append(os.path.join(out, "fig5.png"))
    save(fig, written[-1])

    fig, axes = panels("Fig. 6: original vs solution (deflected) path length, T2")
    for ax, s in zip(axes, scenes):
        g = _groups(rows, s, "t2")
        ax.plot(list(g), [_mean(v, "original_length", True) for v in g.values()], "--o", label="original diverse path")
        ax.plot(list(g), [_mean(v, "length", True) for v in g.values()], "-s", label="solution")
        ax.set_title(s)
        ax.set_xlabel("moving obstacles")
        ax.set_ylabel("path length")
        if s == scenes[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(os.path.join(out, "fig6.png"))
    save(fig, written[-1])

    fig, axes = panels("Fig. 7: maximum deflected distance (eq. 4), T2")
    for ax, s in zip(axes, scenes):
        g = _groups(rows, s, "t2")
        ax.plot(list(g), [_mean(v, "max_deflection", True) for v in g.values()], "-o")
        ax.set_title(s)
        ax.set_xlabel("moving obstacles")
        ax.set_ylabel("max deflected distance")
        ax.set_ylim(bottom=0)
    fig.tight_layout()
    written.append(os.path.join(out, "fig7.png"))
    save(fig, written[-1])
    return written


def table1(rows: List[dict]) -> str:
    """T1 vs T2 on Office and House (built-in and the authors'), with the paper's values."""
    lines = [
        "# Table 1: T1 vs T2 (path length, average query time in ms, original path length)",
        "",
        "Ours: means over seeds of solved runs (lengths) and over all runs (times). Our lengths are in",
        "the scene's metric (weighted C-space distance); the paper's are PMPL resolution steps, so",
        "compare the T1 / T2 relations, not the numbers. The paper's query times are as printed in",
        "its Table 1.",
        "",
        "| environment | obstacles | length T1 | length T2 | query ms T1 | query ms T2 | orig. length T1 | orig. length T2 | paper: length T1 / T2 | paper: query T1 / T2 | paper: orig. T1 / T2 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, paper_name in (("office", "Office"), ("authors-office", "Office"), ("house", "House"), ("authors-house", "House")):
        t1, t2 = _groups(rows, scene, "t1"), _groups(rows, scene, "t2")
        for n in sorted(set(t1) & set(t2)):
            p = PAPER_TABLE1[paper_name].get(n)
            paper = f"{p[0]} / {p[1]} | {p[2]} / {p[3]} | {p[4]} / {p[5]}" if p else "- | - | -"
            lines.append(
                f"| {scene} | {n} | {_mean(t1[n], 'length', True):.1f} | {_mean(t2[n], 'length', True):.1f} | {1000 * _mean(t1[n], 'query_time_s'):.2f} | {1000 * _mean(t2[n], 'query_time_s'):.2f} | "
                f"{_mean(t1[n], 'original_length', True):.1f} | {_mean(t2[n], 'original_length', True):.1f} | {paper} |"
            )
    return "\n".join(lines) + "\n"


def summary(rows: List[dict]) -> str:
    lines = [
        "# Summary",
        "",
        "Per scene at its largest obstacle count: medians over seeds. query = diverse paths + planning",
        "(the paper's query time); repair = planning for a prepared query.",
        "",
        "| scene | obstacles | T2 solved | T2 query ms | T2 repair ms | T1 query ms | replan ms | T1 / T2 (query) | replan / T2 (query) | T1 / T2 (repair) | length T1 / T2 | length replan / T2 | DMT s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in GRID:
        g2 = _groups(rows, s, "t2")
        if not g2:
            continue
        n = max(g2)
        a = g2[n]
        b = _groups(rows, s, "t1").get(n, [])
        c = _groups(rows, s, "replan").get(n, [])
        q2, r2 = _median(a, "query_time_s"), _median(a, "repair_time_s")
        q1, r1, qr = _median(b, "query_time_s"), _median(b, "repair_time_s"), _median(c, "query_time_s")
        l2, l1, lr = _mean(a, "length", True), _mean(b, "length", True), _mean(c, "length", True)
        solved = f"{sum(r['success'] for r in a)}/{len(a)}"
        lines.append(
            f"| {s} | {n} | {solved} | {1000 * q2:.2f} | {1000 * r2:.2f} | {1000 * q1:.2f} | {1000 * qr:.2f} | {q1 / q2:.1f} | {qr / q2:.1f} | {r1 / r2:.1f} | {l1 / l2:.3f} | {lr / l2:.3f} | {_mean(a, 'build_time_s'):.2f} |"
        )
    return "\n".join(lines) + "\n"


def waiting_summary(rows: List[dict]) -> str:
    """The robot may wait: T2 with waiting and replanning with waiting beside the paper's T2."""
    lines = [
        "# Waiting",
        "",
        "Per scene at its largest obstacle count: solved runs, median query time, mean arrival time",
        "(solved runs) and mean time spent waiting, for the paper's T2 (never waits), T2 with waiting",
        "and replanning from scratch with waiting (SIPP over the whole roadmap), on the same roadmaps",
        "and obstacles.",
        "",
        "| scene | obstacles | T2 solved | T2-wait solved | replan-wait solved | T2 query ms | T2-wait query ms | replan-wait query ms | T2-wait / T2 (query) | replan-wait / T2-wait (query) | arrival T2 | arrival T2-wait | arrival replan-wait | wait s (T2-wait) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in GRID:
        g2, gw, gr = (_groups(rows, s, p) for p in ("t2", "t2-wait", "replan-wait"))
        if not gw:
            continue
        n = max(gw)
        a, w, r = g2.get(n, []), gw[n], gr.get(n, [])
        q2, qw, qr = (_median(x, "query_time_s") for x in (a, w, r))
        solved = [f"{sum(x['success'] for x in v)}/{len(v)}" for v in (a, w, r)]
        arr = [_mean(v, "arrival_time_s", True) for v in (a, w, r)]
        lines.append(
            f"| {s} | {n} | {solved[0]} | {solved[1]} | {solved[2]} | {1000 * q2:.2f} | {1000 * qw:.2f} | {1000 * qr:.2f} | {qw / q2:.1f} | {qr / qw:.1f} | {arr[0]:.2f} | {arr[1]:.2f} | {arr[2]:.2f} | {_mean(w, 'wait_time_s', True):.2f} |"
        )
    return "\n".join(lines) + "\n"


def parser() -> argparse.ArgumentParser:
    from .cli import _Parser  # one-line usage errors, as every morseplan command

    ap = _Parser(prog="morseplan bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a reduced grid (House and Office, 2 counts, 2 seeds, 3000 samples): seconds")
    ap.add_argument("--out", default="bench-out", help="output folder")
    ap.add_argument("--seeds", type=int, default=None, help="seeds 1..N (default 10, quick 2)")
    ap.add_argument("--scenes", nargs="+", default=None, help=f"subset of {', '.join(GRID)}")
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=PLANNERS)
    ap.add_argument("--samples", type=int, default=None, help="override every scene's roadmap samples")
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS, help="the authors' data (authors-* scenes)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786); default: a local process pool")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: the number of cores)")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the Dask scheduler")
    ap.add_argument(
        "--diversity",
        choices=("signature", "homotopy"),
        default=DEFAULT_DIVERSITY,
        help="diverse paths: the paper's rule (default, every new signature) or the homotopy rule (pairwise different classes first)",
    )
    return ap


def main(argv: Optional[List[str]] = None) -> int:

    args = parser().parse_args(argv)
    grid = QUICK_GRID if args.quick else GRID
    names = args.scenes or list(grid)
    for s in names:
        if s not in GRID:
            raise field_error(ConfigError, "--scenes", s, f"unknown scene (valid: {', '.join(GRID)})")
    seeds = args.seeds or (2 if args.quick else 10)
    samples = args.samples or (3000 if args.quick else None)
    _check_out(args.out)
    jobs = []
    for s in names:
        if s in AUTHORS and not os.path.isdir(os.path.join(args.paper_envs, AUTHORS[s][0])):
            print(f"skipping {s}: the authors' data is not at {args.paper_envs} (pass --paper-envs DIR)", file=sys.stderr)
            continue
        counts = grid.get(s, GRID[s])
        for seed in range(1, seeds + 1):
            jobs.append((s, seed, counts, args.planners, args.paper_envs, samples, 20_000, args.diversity))
    t0 = time.time()
    rows = run_sweep(jobs, scheduler=args.scheduler, workers=args.workers, timeout=args.timeout)
    write_csv(rows, os.path.join(args.out, "results.csv"))
    written = figures(rows, args.out)
    _atomic_text(os.path.join(args.out, "table1.md"), table1(rows))
    _atomic_text(os.path.join(args.out, "summary.md"), summary(rows))
    _atomic_text(os.path.join(args.out, "waiting.md"), waiting_summary(rows))
    print(summary(rows))
    print(waiting_summary(rows))
    print(f"{len(rows)} runs in {time.time() - t0:.0f} s; wrote results.csv, {', '.join(os.path.basename(w) for w in written)}, table1.md, summary.md, waiting.md to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
