"""Helpers shared by the benchmark scripts: scene loading (built-in or the authors' files) and
timing summaries."""

from __future__ import annotations

import os
import platform

import numpy as np

import morseplan as mp
from morseplan.experiments import default_paper_envs, load_scene

DEFAULT_PAPER_ENVS = default_paper_envs()


def load(name: str, paper_envs: str = DEFAULT_PAPER_ENVS):
    """(scene, robot, start, goal, samples, obstacle body, obstacle bounds) for a built-in scene
    or one of the authors' (`authors-office`, `authors-house`): the benchmark's own loader."""
    return load_scene(name, paper_envs)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, morseplan {mp.__version__}"


def median_ms(xs) -> float:
    return 1000.0 * float(np.median(xs)) if len(xs) else float("nan")


def write_text(path: str, text: str) -> None:
    """Write `text` to `path` atomically (a temporary file renamed), as the benchmarks' tables."""
    from morseplan._output import atomic_write

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            fh.write(text)

    atomic_write(path, write)
