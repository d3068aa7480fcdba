"""What a user reaches for after the first run: saved roadmaps (build once, plan many), scene
files on the command line, animations, and the interactive 3D viewer."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
from typing import Optional

import numpy as np
import pytest

import morseplan as mp
from morseplan import ConfigError, OutputError, RoadmapFileError, RobotError, SceneError, cli

HEADER_LEN = 48  # docs/formats.md: the fixed header of a roadmap file


def _timeless(doc):
    """A result JSON without its timings (they differ from run to run)."""
    if isinstance(doc, dict):
        return {k: _timeless(v) for k, v in doc.items() if not k.endswith("_time_s")}
    if isinstance(doc, list):
        return [_timeless(x) for x in doc]
    return doc


@pytest.fixture(scope="module")
def saved_house(house, house_roadmap, tmp_path_factory):
    path = tmp_path_factory.mktemp("maps") / "house.mpmap"
    house_roadmap.save(path)
    return path


# ----------------------------------------------------------------------------- saved roadmaps


def test_a_loaded_roadmap_answers_every_query_as_the_one_saved(house, house_roadmap, saved_house):
    rm = mp.Roadmap.load(saved_house, house.scene, house.robot)
    assert rm.source == os.fspath(saved_house) and rm.load_time_s < house_roadmap.build_time_s
    assert (rm.num_vertices, rm.num_edges, rm.num_components, rm.radius) == (house_roadmap.num_vertices, house_roadmap.num_edges, house_roadmap.num_components, house_roadmap.radius)
    assert np.array_equal(rm.vertices(), house_roadmap.vertices()) and np.array_equal(rm.edge_lengths(), house_roadmap.edge_lengths())
    assert rm.params == house_roadmap.params and rm.build_stats == house_roadmap.build_stats
    a, b = house_roadmap.topology, rm.topology
    assert np.array_equal(a.morse_values, b.morse_values) and np.array_equal(a.regions, b.regions)
    assert a.critical_kinds == b.critical_kinds and all(np.array_equal(x, y) for x, y in zip(a.feasible, b.feasible))
    p, q = house_roadmap.diverse_paths(house.start, house.goal), rm.diverse_paths(house.start, house.goal)
    assert [x.signature for x in p] == [x.signature for x in q] and all(np.array_equal(x.configs, y.configs) for x, y in zip(p, q))
    for seed in (1, 2, 3):
        results = []
        for m in (house_roadmap, rm):
            obstacles = mp.MovingObstacles.random(m, 6, seed=seed, avoid=house.start)
            results.append(_timeless(mp.RecoveryPlanner(m, house.start, house.goal).plan(obstacles).to_dict()))
        assert results[0] == results[1]


def _damaged(saved_house, tmp_path, edit) -> str:
    data = bytearray(saved_house.read_bytes())
    data = edit(data)
    out = tmp_path / "damaged.mpmap"
    out.write_bytes(bytes(data))
    return str(out)


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d[: len(d) // 2], "truncated"),
        (lambda d: d[:30], "truncated"),
        (lambda d: d[:-1], "truncated"),
        (lambda d: d[: HEADER_LEN + 700] + bytes([d[HEADER_LEN + 700] ^ 0x04]) + d[HEADER_LEN + 701 :], "checksum mismatch"),
        (lambda d: d[:-5] + bytes([d[-5] ^ 0x80]) + d[-4:], "checksum mismatch"),
        (lambda d: b"GIF89a" + d[6:], "not a morseplan roadmap"),
        (lambda d: d[:8] + (99).to_bytes(4, "little") + d[12:], "format version 99 is not supported"),
        (lambda d: d + b"\0", "after the announced end"),
    ],
    ids=["half", "in-header", "last-byte", "flipped-byte", "flipped-last-section", "magic", "version", "trailing"],
)
def test_damaged_files_are_refused_with_a_typed_error(house, saved_house, tmp_path, edit, words):
    path = _damaged(saved_house, tmp_path, edit)
    with pytest.raises(RoadmapFileError, match=words) as e:
        mp.Roadmap.load(path, house.scene, house.robot)
    assert isinstance(e.value, ConfigError) and e.value.field == "roadmap file" and e.value.value == path


def test_a_roadmap_of_another_scene_or_robot_is_refused(house, saved_house):
    office = mp.scenes.load("office")
    with pytest.raises(SceneError, match="another scene \\('house'"):
        mp.Roadmap.load(saved_house, office.scene, house.robot)
    moved = mp.scenes.load("house").scene
    moved.obstacles[5].pose[0, 3] += 1e-6
    moved._core = None
    with pytest.raises(SceneError, match="another scene"):
        mp.Roadmap.load(saved_house, moved, house.robot)
    wider = mp.Robot.planar_box((6, 4.01, 2), name=house.robot.name)
    with pytest.raises(RobotError, match="another robot \\('base'"):
        mp.Roadmap.load(saved_house, house.scene, wider)
    with pytest.raises(RoadmapFileError, match="cannot be read"):
        mp.Roadmap.load(str(saved_house) + ".missing", house.scene, house.robot)


def test_fingerprints_name_the_geometry_not_the_names(house):
    same = mp.scenes.load("house")
    same.scene.name = "renamed"
    assert same.scene.fingerprint() == house.scene.fingerprint()
    assert mp.Robot.planar_box((6, 4, 2), name="x").fingerprint() == house.robot.fingerprint()
    assert mp.Robot.planar_box((6, 4, 2.5)).fingerprint() != house.robot.fingerprint()


def test_saving_is_atomic(house_roadmap, tmp_path):
    path = tmp_path / "h.mpmap"
    house_roadmap.save(path)
    house_roadmap.save(path)
    assert os.listdir(tmp_path) == ["h.mpmap"], "no temporary file left behind"
    # An output that cannot be written is an OutputError (exit 3 on the command line).
    with pytest.raises(OutputError, match="does not exist"):
        house_roadmap.save(tmp_path / "nowhere" / "h.mpmap")


# ----------------------------------------------------------------------------- command line


def _run(capsys, *argv) -> tuple:
    rc = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_build_once_then_run_gives_the_result_of_a_run_that_builds(tmp_path, capsys):
    m, a, b = tmp_path / "h.mpmap", tmp_path / "a.json", tmp_path / "b.json"
    assert _run(capsys, "build", "house", "--samples", 1500, "--seed", 2, "--out", m)[0] == 0
    rc, out, _ = _run(capsys, "run", "house", "--roadmap", m, "--obstacles", 6, "--seed", 2, "--json", a)
    assert rc == 0 and "loaded" in out
    assert _run(capsys, "run", "house", "--samples", 1500, "--obstacles", 6, "--seed", 2, "--json", b)[0] == 0
    assert _timeless(json.loads(a.read_text())) == _timeless(json.loads(b.read_text()))
    rc, _, err = _run(capsys, "run", "house", "--roadmap", m, "--samples", 999)
    assert rc == 2 and "built with 1500 samples" in err


def test_the_cli_refuses_bad_roadmaps_with_exit_code_2_and_one_line(saved_house, tmp_path):
    cut = tmp_path / "cut.mpmap"
    cut.write_bytes(saved_house.read_bytes()[:1000])
    for scene, path, words in (("house", cut, "truncated"), ("office", saved_house, "another scene")):
        p = subprocess.run([sys.executable, "-m", "morseplan", "run", scene, "--roadmap", str(path)], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0] and "Traceback" not in p.stderr, p.stderr


SCENE_FILE = {
    "format": "morseplan.scene/1",
    "name": "corridor",
    "planar": True,
    "bounds": {"lower": [-10, -10, -1], "upper": [10, 10, 1]},
    "robot": {"kind": "planar_box", "name": "cart", "size": [1, 0.6, 1]},
    "query": {"start": [-7, 0, 0], "goal": [7, 0, 0]},
    "defaults": {"samples": 600, "obstacle_range": [1, 3]},
    "obstacles": [
        {"name": "wall_n", "shape": "box", "size": [2, 12, 2], "xyz": [0, 5, 0]},
        {"name": "wall_s", "shape": "box", "size": [2, 6, 2], "xyz": [0, -7, 0]},
    ],
}


def test_a_scene_file_runs_builds_and_shows_from_the_command_line(tmp_path, capsys):
    scene = tmp_path / "corridor.json"
    scene.write_text(json.dumps(SCENE_FILE))
    out = tmp_path / "r.json"
    rc, text, err = _run(capsys, "run", scene, "--obstacles", 2, "--json", out)
    assert rc == 0, err
    doc = json.loads(out.read_text())
    assert doc["scene"] == "corridor" and doc["robot"] == "cart" and doc["success"] and len(doc["obstacles"]) == 2
    assert doc["path"]["configs"][0] == SCENE_FILE["query"]["start"]
    assert _run(capsys, "build", scene, "--out", tmp_path / "c.mpmap")[0] == 0
    assert _run(capsys, "run", scene, "--roadmap", tmp_path / "c.mpmap", "--obstacles", 1)[0] == 0
    assert _run(capsys, "show", scene, "--roadmap", tmp_path / "c.mpmap", "--topology", tmp_path / "t.png")[0] == 0
    assert (tmp_path / "t.png").stat().st_size > 1000


# ----------------------------------------------------------------------------- animations


def _gif_frames(path) -> list:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB"), dtype=np.int16) for f in ImageSequence.Iterator(im)]


def _changed_pixels(a: np.ndarray, b: np.ndarray, skip_top: int = 70) -> int:
    """Pixels that differ between two frames below the title and clock."""
    return int(np.count_nonzero(np.abs(a[skip_top:] - b[skip_top:]).sum(axis=2) > 30))


@pytest.fixture(scope="module")
def pipes_map(tmp_path_factory):
    """A small Pipes roadmap, saved: Pipes and Pipes-hetero share its scene and robot."""
    b = mp.scenes.load("pipes")
    path = tmp_path_factory.mktemp("pipes") / "pipes.mpmap"
    mp.Roadmap.build(b.scene, b.robot, samples=600, seed=1).save(path)
    return path


@pytest.mark.parametrize("scene, samples, obstacles", [("house", 600, 2), ("office", 1000, 5), ("pipes", None, 5), ("pipes-hetero", None, 5), ("tabletop", 600, 3)])
def test_every_builtin_scene_animates(scene, samples, obstacles, pipes_map, tmp_path, capsys):
    out = tmp_path / f"{scene}.gif"
    source = ["--samples", samples] if samples else ["--roadmap", pipes_map]
    rc, text, err = _run(capsys, "run", scene, *source, "--obstacles", obstacles, "--animate", out, "--frames", 4)
    assert rc == 0, err
    assert f"wrote {out} (4 frames" in text
    frames = _gif_frames(out)
    assert len(frames) == 4 and frames[0].shape == (640, 640, 3)
    assert _changed_pixels(frames[0], frames[-1]) > 150, "the bodies move between the first and the last frame"


def _deflected(house, house_roadmap):
    planner = mp.RecoveryPlanner(house_roadmap, house.start, house.goal)
    for seed in range(1, 40):
        r = planner.plan(mp.MovingObstacles.random(house_roadmap, 10, seed=seed, avoid=house.start))
        if r.strategy == "deflected":
            return r
    pytest.fail("no deflected result on 40 seeds")


def test_result_animate_marks_deflections_and_waits(house, house_roadmap, tmp_path):
    from morseplan import replay

    r = _deflected(house, house_roadmap)
    ev = replay.events(r)
    assert [e.kind for e in ev].count("deflect") >= 1 and all(e.t0 < e.t1 for e in ev)
    # A wait: the robot stays 5 s at its fourth waypoint (times may repeat a waypoint).
    c, t = r.path.configs, r.path.times
    r.path = mp.Path(np.insert(c, 3, c[3], axis=0), r.path.length, times=np.concatenate([t[:4], t[3:] + 5.0]))
    waits = [e for e in replay.events(r) if e.kind == "wait"]
    assert len(waits) == 1 and waits[0].t1 - waits[0].t0 == pytest.approx(5.0)
    rp = replay.from_result(r, replay.frame_times(r, 6, 20.0))
    assert rp.state_at(waits[0].t0 + 2.5) == "waiting"
    info = r.animate(tmp_path / "r.gif", fps=10, frames=6)
    assert info.frames == 6 and len(_gif_frames(tmp_path / "r.gif")) == 6
    assert info.duration_s == pytest.approx(float(r.path.times[-1]))
    assert replay.frame_times(r, None, 20.0).shape == (120,), "at most 120 frames by default"


def test_animation_outputs_are_checked(house, house_roadmap, tmp_path, monkeypatch):
    r = _deflected(house, house_roadmap)
    with pytest.raises(ConfigError, match="unknown animation format"):
        r.animate(tmp_path / "r.avi")
    with pytest.raises(ConfigError, match="frames"):
        r.animate(tmp_path / "r.gif", frames=1)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(ConfigError, match="imageio-ffmpeg"):
        r.animate(tmp_path / "r.mp4")


def test_mp4_animations(house, house_roadmap, tmp_path):
    ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the 'video' extra (imageio-ffmpeg) is not installed")
    r = _deflected(house, house_roadmap)
    r.animate(tmp_path / "r.mp4", frames=5)
    reader = ffmpeg.read_frames(str(tmp_path / "r.mp4"))
    meta = next(reader)
    assert meta["size"] == (640, 640) and sum(1 for _ in reader) == 5


# ----------------------------------------------------------------------------- viewer


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.skip("no Chromium binary found (apt-get install chromium): the viewer's screenshot test needs a real browser")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Browser:
    """Headless Chromium driven over its DevTools protocol (the websocket client comes with
    viser): load a page, take screenshots while it renders, read its text."""

    def __init__(self, binary: str, profile: str) -> None:
        import json as _json
        import time
        import urllib.request

        self.port = _free_port()
        args = [
            binary,
            "--headless=new",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            f"--remote-debugging-port={self.port}",
            f"--user-data-dir={profile}",
            "--window-size=900,650",
            "about:blank",
        ]
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 30
        while True:
            try:
                pages = _json.load(urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list", timeout=2))
                self.target = next(p["webSocketDebuggerUrl"] for p in pages if p["type"] == "page")
                break
            except (OSError, StopIteration, ValueError):
                if time.monotonic() > deadline:
                    self.close()
                    pytest.fail("headless Chromium did not start")
                time.sleep(0.2)
        from websockets.sync.client import connect

        self.ws = connect(self.target, max_size=None)
        self.calls = 0

    def call(self, method: str, **params):
        self.calls += 1
        self.ws.send(json.dumps({"id": self.calls, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv(timeout=60))
            if m.get("id") == self.calls:
                return m.get("result", {})

    def screenshot(self) -> Optional[np.ndarray]:
        """The page as pixels; None when Chromium answered without an image (an error reply,
        seen while the page was still loading on a loaded machine): the caller asks again."""
        import base64
        import io

        from PIL import Image

        reply = self.call("Page.captureScreenshot", format="png")
        if "data" not in reply:
            return None
        data = base64.b64decode(reply["data"])
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.float64)

    def text(self) -> str:
        return self.call("Runtime.evaluate", expression="document.body.innerText")["result"].get("value", "")

    def close(self) -> None:
        if getattr(self, "ws", None) is not None:
            self.ws.close()
        self.proc.terminate()
        self.proc.wait(timeout=20)


def _scene_drawn(img: np.ndarray) -> tuple:
    """(share of non-background pixels, coloured pixels) in the middle of the 3D view, clear of
    the control panel (top right) and of the browser's notices (top left)."""
    h, w, _ = img.shape
    view = img[int(0.35 * h) :, int(0.1 * w) : int(0.6 * w)]
    grey = np.abs(view - view.mean(axis=2, keepdims=True)).max(axis=2) < 12
    drawn = view.sum(axis=2) < 3 * 240
    return float(drawn.mean()), int((drawn & ~grey).sum())


def test_the_viewer_shows_the_scene_in_a_real_browser(pipes_map, tmp_path):
    """Serve a Pipes trace on loopback, load the page in headless Chromium, and check that what
    it shows is the scene (many drawn and coloured pixels in the 3D view) with the time slider
    and the play button."""
    pytest.importorskip("viser", reason="the 'viewer' extra (viser) is not installed")
    binary = _chromium()
    import time

    from PIL import Image

    from morseplan import viewer

    b = mp.scenes.load("pipes")
    rm = mp.Roadmap.load(pipes_map, b.scene, b.robot)
    r = mp.RecoveryPlanner(rm, b.start, b.goal).plan(mp.MovingObstacles.random(rm, 5, seed=1, avoid=b.start))
    trace = tmp_path / "trace.json"
    r.write_trace(trace, stride=40)
    v = viewer.Viewer(viewer.load_trace(str(trace)), "127.0.0.1", _free_port())
    browser = _Browser(binary, str(tmp_path / "profile"))
    try:
        browser.call("Page.navigate", url=v.url)
        deadline, share, coloured, img = time.monotonic() + 60, 0.0, 0, None
        while time.monotonic() < deadline and not (share > 0.05 and coloured > 150):
            time.sleep(1.0)
            shot = browser.screenshot()
            if shot is not None:
                img = shot
                share, coloured = _scene_drawn(img)
        text = browser.text()
    finally:
        browser.close()
        v.stop()
    assert img is not None, "Chromium never returned a screenshot within 60 s"
    Image.fromarray(img.astype(np.uint8)).save(tmp_path / "viewer.png")
    assert share > 0.05, f"the 3D view is blank ({share:.3f} of it drawn; see {tmp_path / 'viewer.png'})"
    assert coloured > 150, f"no coloured body or path in the 3D view ({coloured} pixels)"
    assert "time (s)" in text and "Play / pause" in text and "5 moving bodies" in text, text
