"""The README's tour runs as written: its ```python blocks, in order, in one namespace, in a
fresh folder (the files it writes land there), with only the files morseplan ships and those
of example-robot-data (the test extra installs it; the tour says so where it uses it)."""

from __future__ import annotations

import os
import re

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
README = os.path.join(HERE, "..", "README.md")


def python_blocks(text: str) -> list:
    return re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)


def test_the_readme_has_a_tour():
    with open(README, encoding="utf-8") as fh:
        blocks = python_blocks(fh.read())
    assert len(blocks) >= 3 and "mp.Roadmap.build" in blocks[0]


def test_the_readme_tour_runs_as_written(tmp_path, monkeypatch):
    from morseplan import robots

    try:
        robots.example_robot_data_dir()
    except Exception as e:
        pytest.skip(f"the tour's arms come from example-robot-data, not installed here ({e})")
    with open(README, encoding="utf-8") as fh:
        blocks = python_blocks(fh.read())
    for name in ("panda_spherized.urdf", "my_arm.urdf", "pr2.urdf"):
        assert all(f'"{name}"' not in b for b in blocks), f"the tour names {name}, which is not shipped"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__readme__"}
    for k, block in enumerate(blocks):
        exec(compile(block, f"README.md python block {k + 1}", "exec"), namespace)
    assert os.path.getsize("house.mpmap") > 0 and os.path.getsize("house.gif") > 0
    assert os.path.exists("r.json") and os.path.exists("t.json")


def test_the_robot_file_helpers_name_what_exists():
    import morseplan as mp
    from morseplan.errors import RobotError

    assert {"arm.urdf", "arm.srdf", "tabletop.urdf"} <= set(mp.robots.shipped())
    assert os.path.isfile(mp.robots.data_file("arm.urdf"))
    for bad in ("nope.urdf", "../data/arm.urdf", "arm.json/"):
        with pytest.raises(RobotError, match="shipped"):
            mp.robots.data_file(bad)
    with pytest.raises(RobotError, match="known: ur5"):
        mp.robots.example_robot_data("nope")
