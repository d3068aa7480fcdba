"""An interactive 3D viewer of a motion trace (``morseplan view TRACE.json``), built on viser
(the optional ``viewer`` extra): the static scene, the robot and the moving bodies in a web
page, with a time slider, a play button and a speed setting, the paths the robot traces and
markers where it deflects or waits.

The server listens on the loopback address by default; open the printed URL in a browser.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any, Dict, List, Optional

import numpy as np

from ._validate import input_file_reason
from .errors import ConfigError, MorseplanError, field_error
from .replay import Body, Event, Replay, matrices

TRACE_FORMAT = "morseplan.trace/1"
ROLE_COLOURS = {"robot": (214, 39, 40), "static": (150, 155, 165)}
MOVING_COLOURS = [(44, 160, 44), (148, 103, 189), (23, 190, 207), (188, 189, 34), (255, 127, 14), (0, 128, 128), (106, 90, 205), (184, 134, 11)]


def _require_viser():
    try:
        import viser
    except ImportError:
        raise field_error(ConfigError, "viewer", "viser", 'the 3D viewer needs viser: pip install "morseplan[viewer]"') from None
    return viser


def _trace_error(path: str, reason: str) -> ConfigError:
    return field_error(ConfigError, "trace file", path, reason)  # type: ignore[return-value]


def _read_json(path: str) -> Dict[str, Any]:
    reason = input_file_reason(path)
    if reason is not None:
        raise _trace_error(path, reason)
    try:
        with open(path, "r", encoding="utf-8") as fh:
            doc = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise _trace_error(path, f"malformed JSON: {e}") from None
    except RecursionError:
        raise _trace_error(path, "malformed JSON: nested too deeply") from None
    except ValueError as e:  # json's own limits (an integer of more than 4,300 digits)
        raise _trace_error(path, f"malformed JSON: {e}") from None
    except OSError as e:
        raise _trace_error(path, f"could not be read: {e.strerror or e}") from None
    if not isinstance(doc, dict) or doc.get("format") != TRACE_FORMAT:
        raise _trace_error(path, f"not a motion trace (expected \"format\": {TRACE_FORMAT!r}; write one with 'morseplan run ... --trace FILE')")
    return doc


def _bodies(doc: Dict[str, Any], path: str) -> List[Body]:
    out = []
    for i, b in enumerate(doc.get("bodies", [])):
        try:
            v = np.asarray(b["vertices"], dtype=np.float64).reshape(-1, 3)
            f = np.asarray(b["faces"], dtype=np.int64).reshape(-1, 3)
            pose = matrices(np.asarray(b["pose"], dtype=np.float64)) if "pose" in b else None
            out.append(Body(str(b["name"]), str(b.get("role", "moving")), v, f, pose))
        except (KeyError, TypeError, ValueError) as e:
            raise _trace_error(path, f"bodies[{i}] is malformed ({e})") from None
    return out


def _frames(doc: Dict[str, Any], bodies: List[Body], path: str, max_frames: int) -> tuple:
    frames = doc.get("frames") or []
    if not frames:
        raise _trace_error(path, "the trace has no frames")
    keep = np.unique(np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int))
    times = np.array([float(frames[k]["t"]) for k in keep])
    poses = {}
    for b in bodies:
        if b.role == "static":
            continue
        try:
            poses[b.name] = matrices(np.array([frames[k]["poses"][b.name] for k in keep], dtype=np.float64))
        except (KeyError, TypeError, ValueError):
            raise _trace_error(path, f"frames miss the poses of body '{b.name}'") from None
    return times, poses


def load_trace(path: str, max_frames: int = 600) -> Replay:
    """A trace file (docs/result-format.md) as a replay, keeping at most ``max_frames`` frames
    evenly spread over it."""
    doc = _read_json(path)
    try:
        return _replay(doc, path, max_frames)
    except MorseplanError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as e:
        # A trace edited by hand: a field of the wrong type or shape, or missing.
        raise _trace_error(path, f"not a valid motion trace ({type(e).__name__}: {e})") from None


def _replay(doc: Dict[str, Any], path: str, max_frames: int) -> Replay:
    """The replay of a trace's document (load_trace)."""
    bodies = _bodies(doc, path)
    times, poses = _frames(doc, bodies, path, max_frames)
    pts = np.concatenate([b.vertices for b in bodies]) if bodies else np.zeros((1, 3))
    b = doc.get("bounds") or {"lower": pts.min(axis=0).tolist(), "upper": pts.max(axis=0).tolist()}
    paths = {k: np.asarray(v, dtype=np.float64).transpose(1, 0, 2) for k, v in (doc.get("paths") or {}).items() if len(v)}
    events = [Event(str(e["kind"]), float(e["t0"]), float(e["t1"]), np.asarray(e["points"], dtype=np.float64).reshape(-1, 3)) for e in doc.get("events", [])]
    return Replay(
        str(doc.get("scene", "")),
        bool(doc.get("planar", False)),
        np.asarray(b["lower"], dtype=np.float64),
        np.asarray(b["upper"], dtype=np.float64),
        bodies,
        times,
        poses,
        paths,
        events,
        str(doc.get("scene", "")),
    )


def _wxyz_xyz(m: np.ndarray) -> tuple:
    from .result import _xyzq

    p = _xyzq(m)
    return tuple(p[3:]), tuple(p[:3])


class Viewer:
    """A viser server showing a replay. ``url`` is where to point a browser; ``stop()`` ends it."""

    def __init__(self, replay: Replay, host: str = "127.0.0.1", port: int = 8080) -> None:
        viser = _require_viser()
        self.replay = replay
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{self.server.get_port()}"
        self._handles: Dict[str, Any] = {}
        self._playing = threading.Event()
        self._stopped = threading.Event()
        self.server.scene.set_up_direction("+z")
        self._add_bodies()
        self._add_paths()
        self._add_gui()
        self._place_camera()
        self.show(0)
        self._player = threading.Thread(target=self._play_loop, daemon=True)
        self._player.start()

    def _extent(self) -> float:
        return float(np.max(self.replay.upper - self.replay.lower))

    def _add_bodies(self) -> None:
        owners = sorted({b.name.split("/")[0] for b in self.replay.bodies if b.role == "moving"})
        static_opacity = 1.0 if self.replay.planar else 0.18
        for b in self.replay.bodies:
            colour = ROLE_COLOURS.get(b.role) or MOVING_COLOURS[owners.index(b.name.split("/")[0]) % len(MOVING_COLOURS)]
            wxyz, xyz = _wxyz_xyz(b.pose if b.pose is not None else self.replay.poses[b.name][0])
            opacity = static_opacity if b.role == "static" else None
            self._handles[b.name] = self.server.scene.add_mesh_simple(
                f"/bodies/{b.name}", b.vertices.astype(np.float32), b.faces.astype(np.uint32), color=colour, opacity=opacity, flat_shading=True, side="double", wxyz=wxyz, position=xyz
            )

    def _add_paths(self) -> None:
        for key, colour in (("original", (31, 119, 180)), ("solution", (214, 39, 40))):
            p = self.replay.paths.get(key)
            if p is None or len(p) < 2:
                continue
            for k in range(p.shape[1]):
                seg = np.stack([p[:-1, k], p[1:, k]], axis=1).astype(np.float32)
                self.server.scene.add_line_segments(f"/paths/{key}/{k}", seg, colour, thickness=2.0, thickness_units="screen")
        r = 0.008 * self._extent()
        for i, e in enumerate(self.replay.events):
            colour = (255, 140, 0) if e.kind == "deflect" else (20, 20, 20)
            for j, q in enumerate(e.points):
                self.server.scene.add_icosphere(f"/events/{e.kind}{i}_{j}", radius=r, color=colour, position=tuple(q))

    def _add_gui(self) -> None:
        gui = self.server.gui
        t0, t1 = float(self.replay.times[0]), float(self.replay.times[-1])
        bodies = len({b.name.split("/")[0] for b in self.replay.bodies if b.role == "moving"})
        gui.add_markdown(f"**{self.replay.title or 'morseplan'}**: {bodies} moving bodies")
        self.clock = gui.add_markdown("")
        self.slider = gui.add_slider("time (s)", min=t0, max=max(t1, t0 + 1e-6), step=max((t1 - t0) / 1000, 1e-6), initial_value=t0)
        self.play = gui.add_button("Play / pause")
        self.speed = gui.add_number("speed (x)", initial_value=max(1.0, (t1 - t0) / 20.0), min=0.01, step=0.5)
        self.slider.on_update(lambda _: self.show_time(float(self.slider.value)))
        self.play.on_click(lambda _: self._playing.clear() if self._playing.is_set() else self._playing.set())

    def _place_camera(self) -> None:
        lo, hi = self.replay.lower, self.replay.upper
        centre, ext = (lo + hi) / 2, self._extent()
        offset = np.array([0.0, -0.05, 1.3]) if self.replay.planar else np.array([0.9, -1.3, 0.8])
        cam = self.server.initial_camera
        cam.position = tuple(centre + ext * offset)
        cam.look_at = tuple(centre)
        cam.up = (0.0, 0.0, 1.0)

    def frame_at(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.replay.times, t, side="right") - 1, 0, len(self.replay.times) - 1))

    def show_time(self, t: float) -> None:
        self.show(self.frame_at(t), t)

    def show(self, frame: int, t: Optional[float] = None) -> None:
        """Place every moving body and the robot at a frame."""
        t = float(self.replay.times[frame]) if t is None else t
        with self.server.atomic():
            for name, poses in self.replay.poses.items():
                wxyz, xyz = _wxyz_xyz(poses[frame])
                h = self._handles[name]
                h.wxyz, h.position = wxyz, xyz
        self.clock.content = f"t = {t:.2f} s of {self.replay.times[-1]:.2f} s, robot {self.replay.state_at(t)}"

    def _play_loop(self) -> None:
        last = time.perf_counter()
        while not self._stopped.wait(1 / 30):
            now = time.perf_counter()
            if self._playing.is_set():
                t = float(self.slider.value) + (now - last) * float(self.speed.value)
                self.slider.value = t if t <= self.replay.times[-1] else float(self.replay.times[0])
            last = now

    def stop(self) -> None:
        self._stopped.set()
        self.server.stop()


def main(args) -> int:
    """``morseplan view TRACE.json``: serve until interrupted."""
    _require_viser()
    if args.max_frames < 2:
        raise field_error(ConfigError, "--max-frames", args.max_frames, "must be >= 2")
    replay = load_trace(args.trace, args.max_frames)
    v = Viewer(replay, args.host, args.port)
    print(f"morseplan view: {args.trace} ({len(replay.times)} frames, {replay.times[-1]:.1f} s) at {v.url} (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        v.stop()
    return 0
