"""Every option of `morseplan run` and `morseplan build` reaches the call it configures (issue
#23): each is given a value other than its default, and the library call it configures is seen
receiving that value (the entry points are wrapped to record their arguments) or its output is
seen written. A test also checks that the table below names every option the two parsers have,
so an option added without reaching anything fails here."""

from __future__ import annotations

import argparse
import json
from typing import Any, Callable, Dict, List, Tuple

import pytest

import morseplan as mp
from morseplan import cli
from morseplan.execution import Execution
from morseplan.obstacles import MovingObstacles
from morseplan.planner import RecoveryPlanner
from morseplan.roadmap import Roadmap

Calls = Dict[str, List[Tuple[tuple, dict]]]


@pytest.fixture
def calls(monkeypatch) -> Calls:
    """Wrap the entry points the CLI calls; each call's (args, kwargs) recorded by name."""
    seen: Calls = {}

    def wrap(owner: Any, name: str, key: str, kind: str) -> None:
        original = getattr(owner, name)

        def recorder(*a: Any, **kw: Any) -> Any:
            seen.setdefault(key, []).append((a, kw))
            return original(*a, **kw)

        monkeypatch.setattr(owner, name, staticmethod(recorder) if kind == "static" else recorder)

    wrap(Roadmap, "build", "Roadmap.build", "static")
    wrap(MovingObstacles, "random", "MovingObstacles.random", "static")
    wrap(RecoveryPlanner, "__init__", "RecoveryPlanner", "method")
    wrap(RecoveryPlanner, "plan", "plan", "method")
    wrap(Execution, "__init__", "Execution", "method")
    return seen


def kw(calls: Calls, key: str) -> dict:
    assert key in calls, f"{key} was not called"
    return calls[key][-1][1]


BASE = ["run", "house", "--samples", "200", "--obstacles", "2"]

#: option -> (extra arguments, check(calls, tmp_path)). The values differ from the defaults.
RUN: Dict[str, Tuple[List[str], Callable[[Calls, Any], None]]] = {
    "--samples": (["--samples", "150"], lambda c, _: kw(c, "Roadmap.build")["samples"] == 150 or pytest.fail("samples")),
    "--seed": (["--seed", "5"], lambda c, _: (kw(c, "Roadmap.build")["seed"], kw(c, "MovingObstacles.random")["seed"]) == (5, 5) or pytest.fail("seed")),
    "-k": (["-k", "4"], lambda c, _: kw(c, "RecoveryPlanner")["k"] == 4 or pytest.fail("k")),
    "--diversity": (["--diversity", "signature"], lambda c, _: kw(c, "RecoveryPlanner")["diversity"] == "signature" or pytest.fail("diversity")),
    "--validation": (["--validation", "resolution"], lambda c, _: kw(c, "Roadmap.build")["validation"] == "resolution" or pytest.fail("validation")),
    "--hulls": (["--hulls"], lambda c, _: "hull" in c["Roadmap.build"][-1][0][1].name or pytest.fail(f"hulls: {c['Roadmap.build'][-1][0][1].name}")),
    "--obstacles": (["--obstacles", "3"], lambda c, _: c["MovingObstacles.random"][-1][0][1] == 3 or pytest.fail("obstacles")),
    "--planner": (["--planner", "replan"], lambda c, _: c["plan"][-1][0][2] == "replan" or pytest.fail("planner")),
    "--no-smooth": (["--no-smooth"], lambda c, _: kw(c, "plan")["smooth"] is False or pytest.fail("no-smooth")),
    "--no-wait": (["--no-wait"], lambda c, _: kw(c, "plan")["wait"] is False or pytest.fail("no-wait")),
    "--improve-effort": (["--improve-effort", "0.25"], lambda c, _: kw(c, "plan")["improve_effort"] == 0.25 or pytest.fail("improve-effort")),
    "--speed": (["--speed", "0.7"], lambda c, _: (kw(c, "plan")["speed"], kw(c, "MovingObstacles.random")["speed"]) == (0.7, 0.7) or pytest.fail("speed")),
    "--velocity-scale": (["--velocity-scale", "0.5"], lambda c, _: kw(c, "plan")["velocity_scale"] == 0.5 or pytest.fail("velocity-scale")),
    "--timing": (["--timing", "uniform"], lambda c, _: kw(c, "plan")["timing"] == "uniform" or pytest.fail("timing")),
    "--acceleration": (["--acceleration", "2.5"], lambda c, _: kw(c, "plan")["acceleration"] == [2.5] * 3 or pytest.fail("acceleration")),
    "--obstacle-speed": (["--obstacle-speed", "0.4"], lambda c, _: kw(c, "MovingObstacles.random")["speed"] == 0.4 or pytest.fail("obstacle-speed")),
    "--deviation": (["--deviation", "0.2"], lambda c, _: kw(c, "Execution")["deviation"] == 0.2 or pytest.fail("deviation")),
    "--control-period": (["--control-period", "0.3"], lambda c, _: kw(c, "Execution")["control_period"] == 0.3 or pytest.fail("control-period")),
    "--no-replan": (["--deviation", "0.1", "--no-replan"], lambda c, _: kw(c, "Execution")["strategy"] == "none" or pytest.fail("no-replan")),
    "--json": (["--json", "{tmp}/r.json"], lambda c, d: json.loads((d / "r.json").read_text())["format"] or pytest.fail("json")),
    "--trace": (["--trace", "{tmp}/t.json"], lambda c, d: json.loads((d / "t.json").read_text())["frames"] or pytest.fail("trace")),
    "--trace-stride": (["--trace", "{tmp}/t.json", "--trace-stride", "7"], lambda c, d: _strided_like_full(d) or pytest.fail("trace-stride")),
    "--plot": (["--plot", "{tmp}/p.png"], lambda c, d: (d / "p.png").stat().st_size > 0 or pytest.fail("plot")),
    "--animate": (["--animate", "{tmp}/a.gif", "--frames", "3"], lambda c, d: (d / "a.gif").stat().st_size > 0 or pytest.fail("animate")),
    "--frames": (["--animate", "{tmp}/a.gif", "--frames", "2"], lambda c, d: _gif_frames(d / "a.gif") == 2 or pytest.fail("frames")),
    "--fps": (["--animate", "{tmp}/a.gif", "--frames", "2", "--fps", "4"], lambda c, d: _gif_duration_ms(d / "a.gif") == 250 or pytest.fail(f"fps: {_gif_duration_ms(d / 'a.gif')}")),
}
#: Options whose effect another test covers, with where.
ELSEWHERE = {
    "--roadmap": "tests/test_saved_roadmaps_and_animations.py (a saved roadmap is loaded, refused for another scene)",
    "--robot": "PMPL scenes: tests/test_pmpl.py",
    "--query": "PMPL scenes: tests/test_pmpl.py",
}


def _strided_like_full(d) -> bool:
    """The trace written with --trace-stride 7 holds every 7th frame of the full trace (and its
    last): the same run again at stride 1."""
    assert cli.main(BASE + ["--trace", str(d / "full.json")]) == 0
    full = [f["t"] for f in json.loads((d / "full.json").read_text())["frames"]]
    kept = [f["t"] for f in json.loads((d / "t.json").read_text())["frames"]]
    want = full[::7] + ([full[-1]] if (len(full) - 1) % 7 else [])
    return len(full) > 14 and kept == want


def _gif_frames(path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return int(getattr(im, "n_frames", 1))


def _gif_duration_ms(path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return int(im.info.get("duration", 0))


def options(name: str) -> set:
    sub = next(a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {s for a in sub.choices[name]._actions for s in a.option_strings if s not in ("-h", "--help")}


def test_the_table_names_every_option():
    assert options("run") - set(RUN) - set(ELSEWHERE) == set()
    assert options("build") - set(RUN) - set(ELSEWHERE) - {"--out"} == set()


@pytest.mark.parametrize("option", sorted(RUN))
def test_run_options_reach_their_call(option, calls, tmp_path):
    extra, check = RUN[option]
    argv = BASE + [x.replace("{tmp}", str(tmp_path)) for x in extra]
    assert cli.main(argv) == 0
    check(calls, tmp_path)


@pytest.mark.parametrize("validation", ["resolution", "certified"])
def test_build_honours_validation_samples_and_seed(validation, calls, tmp_path):
    out = tmp_path / "house.mpmap"
    assert cli.main(["build", "house", "--samples", "150", "--seed", "4", "--validation", validation, "--out", str(out)]) == 0
    assert (kw(calls, "Roadmap.build")["validation"], kw(calls, "Roadmap.build")["samples"], kw(calls, "Roadmap.build")["seed"]) == (validation, 150, 4)
    house = mp.scenes.load("house")
    rm = Roadmap.load(str(out), house.scene, house.robot)
    assert rm.validation == validation and rm.params["samples"] == 150


@pytest.mark.parametrize("value", ["1,2", "0", "-1", "nan", "inf", "1,x", ""])
def test_a_bad_acceleration_is_refused_naming_the_flag(value, capsys):
    assert cli.main(["run", "house", "--samples", "100", "--acceleration", value]) == 2
    err = capsys.readouterr().err
    assert "--acceleration" in err and "Traceback" not in err and len(err.strip().splitlines()) <= 2, err
