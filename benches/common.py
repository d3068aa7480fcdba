"""Helpers shared by the benchmark scripts: scene loading (built-in or the authors' files) and
timing summaries."""

from __future__ import annotations

import os
import platform
from typing import Dict, Optional, Tuple

import numpy as np

import morseplan as mp
from morseplan import pmpl

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_PAPER_ENVS = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "paper-envs"))

#: The authors' scenes: folder, env, robot, run configuration, plan with convex-hull links.
AUTHORS = {
    "authors-office": ("Office", "bright-furnished.env", "boxy.robot", "CfgExamplesBright.xml", False),
    "authors-house": ("House", "kuka.env", "boxy.robot", "CfgExamplesKuka.xml", True),
}


def load(name: str, paper_envs: str = DEFAULT_PAPER_ENVS):
    """(scene, robot, start, goal, samples, obstacle body or None) for a built-in scene name or
    one of AUTHORS. Raises FileNotFoundError with a clear message when the data is absent."""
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
        return scene, rob, pmpl.denormalise(s, rob.angular_dofs), pmpl.denormalise(g, rob.angular_dofs), 10_000, None
    b = mp.scenes.load(name)
    return b.scene, b.robot, b.start, b.goal, b.samples, b.obstacle_robot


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
