"""Robot description files to start from: the URDF and SRDF files shipped inside morseplan
(those of the built-in scenes) and, when the package example-robot-data is installed
(``pip install example-robot-data``; the ``test`` extra installs it), its public arms and
robots with their SRDFs::

    arm = mp.Robot.from_urdf(mp.robots.data_file("arm.urdf"), srdf=mp.robots.data_file("arm.srdf"))
    urdf, srdf = mp.robots.example_robot_data("ur5")
"""

from __future__ import annotations

import os
from typing import Dict, List, Tuple

from .errors import RobotError, field_error

#: The folder of the files shipped with morseplan (scene files, URDFs, SRDFs).
DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")

#: example-robot-data's robots by name: (URDF, SRDF) under its ``robots/`` folder.
EXAMPLE_ROBOTS: Dict[str, Tuple[str, str]] = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur3_gripper": ("ur_description/urdf/ur3_gripper.urdf", "ur_description/srdf/ur3_gripper.srdf"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf"),
    "z1": ("z1_description/urdf/z1.urdf", "z1_description/srdf/z1.srdf"),
    "kinova": ("kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf"),
    "pr2": ("pr2_description/urdf/pr2.urdf", "pr2_description/srdf/pr2.srdf"),
    "baxter": ("baxter_description/urdf/baxter.urdf", "baxter_description/srdf/baxter_manipulation.srdf"),
}


def shipped() -> List[str]:
    """The URDF and SRDF files shipped with morseplan (names for :func:`data_file`)."""
    return sorted(f for f in os.listdir(DATA) if f.endswith((".urdf", ".srdf")))


def data_file(name: str) -> str:
    """The path of a file shipped with morseplan (``arm.urdf``, ``arm.srdf``,
    ``tabletop.urdf``; see :func:`shipped`); RobotError for another name."""
    path = os.path.join(DATA, os.path.basename(str(name)))
    if os.path.basename(str(name)) != name or not os.path.isfile(path):
        raise field_error(RobotError, "data_file", name, f"not a file shipped with morseplan (shipped: {', '.join(shipped())})")
    return path


def example_robot_data_dir() -> str:
    """example-robot-data's ``robots/`` folder; RobotError with the install hint when the
    package is not installed."""
    import site
    import sysconfig

    roots = list(site.getsitepackages()) + [site.getusersitepackages(), sysconfig.get_paths()["purelib"]]
    for r in roots:
        d = os.path.join(r, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(d):
            return d
    raise field_error(RobotError, "example_robot_data", "example-robot-data", "the package is not installed: pip install example-robot-data")


def example_robot_data(name: str) -> Tuple[str, str]:
    """(URDF path, SRDF path) of one of example-robot-data's robots (``EXAMPLE_ROBOTS``:
    ur5, ur3_gripper, panda, xarm7, z1, kinova, pr2, baxter); RobotError for another name or
    when the package is not installed."""
    if name not in EXAMPLE_ROBOTS:
        raise field_error(RobotError, "example_robot_data", name, f"unknown robot (known: {', '.join(EXAMPLE_ROBOTS)})")
    root = example_robot_data_dir()
    urdf, srdf = EXAMPLE_ROBOTS[name]
    return os.path.join(root, urdf), os.path.join(root, srdf)
