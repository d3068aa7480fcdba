"""Long fuzz run of the loaders (tests/fuzz_targets.py): PMPL .env/.g/.obj/.robot/.query/XML,
URDF and scene JSON, mutated from small valid files and loaded through to the core; URDF trees
mutated in their structure (cycles, two parents, missing links, chains beyond the link limit);
every loader handed a FIFO, a directory, /dev/zero, links to them or a file above the size
limit.

    python benches/fuzz_loaders.py --executions 100000

Executions run in child processes of `--chunk` executions each, so that a crash (an abort of
the process) is caught and reported with the seeds that caused it; an execution running for
more than 10 s is a hang. The contract: every execution returns a valid object or raises a
typed morseplan error (not InternalError). Exit status 0 when it held for every execution."""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from typing import Dict, List, Optional

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))


def child(start: int, count: int) -> int:
    """Run executions start .. start + count - 1; print one JSON line of counters."""
    import fuzz_targets as F

    def hang(signum, frame):
        raise TimeoutError("an execution ran for more than 10 s")

    signal.signal(signal.SIGALRM, hang)
    folder = tempfile.mkdtemp(prefix="morseplan-fuzz-")
    names = list(F.TARGETS)
    counts: Dict[str, int] = collections.Counter()
    failures: List[dict] = []
    for i in range(start, start + count):
        target = names[i % len(names)]
        rng = random.Random(i)
        signal.alarm(10)
        try:
            counts[f"{target}:{F.run_one(target, folder, rng, 1 + rng.randrange(4))}"] += 1
        except Exception as e:  # the contract is broken: report the seed to replay it
            counts[f"{target}:broken"] += 1
            failures.append({"execution": i, "target": target, "error": f"{type(e).__name__}: {e}"[:300], "trace": traceback.format_exc(limit=4)[-800:]})
        finally:
            signal.alarm(0)
    print(json.dumps({"counts": counts, "failures": failures}))
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--executions", type=int, default=100_000)
    ap.add_argument("--chunk", type=int, default=5000)
    ap.add_argument("--start", type=int, default=0, help="first execution (seed)")
    ap.add_argument("--child", nargs=2, type=int, metavar=("START", "COUNT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(*args.child)
    t0 = time.perf_counter()
    total: Dict[str, int] = collections.Counter()
    failures: List[dict] = []
    crashes: List[dict] = []
    for start in range(args.start, args.start + args.executions, args.chunk):
        count = min(args.chunk, args.start + args.executions - start)
        p = subprocess.run([sys.executable, __file__, "--child", str(start), str(count)], capture_output=True, text=True, timeout=60 + 20 * count)
        last = [line for line in p.stdout.splitlines() if line.startswith("{")]
        if p.returncode != 0 or not last:
            crashes.append({"executions": [start, start + count - 1], "returncode": p.returncode, "stderr": p.stderr[-800:]})
            continue
        doc = json.loads(last[-1])
        total.update(doc["counts"])
        failures += doc["failures"]
        done = sum(total.values())
        print(f"{done} executions, {len(failures)} broken, {len(crashes)} crashed chunks, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    by_target: Dict[str, Dict[str, int]] = {}
    for key, n in total.items():
        target, outcome = key.split(":")
        by_target.setdefault(target, {})[outcome] = n
    print(json.dumps({"executions": sum(total.values()), "seconds": round(time.perf_counter() - t0, 1), "by_target": by_target, "broken": failures[:20], "crashes": crashes}, indent=1))
    return 0 if not failures and not crashes else 1


if __name__ == "__main__":
    raise SystemExit(main())
