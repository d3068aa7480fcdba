"""Animations of planning results: the robot and every moving body over time, the original and
the repaired path, a clock, and markers where the robot deflects or waits. 2D scenes are drawn
from above, 3D scenes as a shaded perspective view (matplotlib's mplot3d). Written as GIF
(Pillow) or MP4 (imageio-ffmpeg, the optional ``video`` extra), atomically.

Every artist is made once and updated per frame; the number of frames is bounded (120 by
default), so an animation costs seconds, not minutes.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

from ._output import atomic_write, check_writable
from ._validate import as_float, as_int, as_opt_int, as_path
from .errors import ConfigError, field_error
from .replay import Replay, frame_times, from_result

FORMATS = (".gif", ".mp4")
#: The most frames an animation may have (``frames`` and ``max_frames`` above it are refused).
MAX_FRAMES = 100_000
#: The frame rates accepted (a GIF frame lasts 1/fps s, stored in hundredths of a second).
FPS_RANGE = (0.01, 1000.0)
#: The most memory the frames of a GIF may take (they are kept until the file is written:
#: frames x PIXELS x PIXELS x 3 bytes); a larger GIF is refused before any rendering (an MP4 is
#: streamed frame by frame and only bounded by MAX_FRAMES).
MAX_GIF_BYTES = 2 * 2**30
#: Frame size in pixels: a multiple of 16 so that video encoders need not rescale.
PIXELS = 640
DPI = 80
# No reds: red is the robot.
MOVING_COLOURS = ["tab:green", "tab:purple", "tab:cyan", "tab:olive", "darkorange", "teal", "slateblue", "darkgoldenrod", "mediumseagreen", "steelblue"]
ROBOT_COLOUR = "tab:red"
LIGHT = np.array([0.35, -0.45, 0.82]) / np.linalg.norm([0.35, -0.45, 0.82])


@dataclass
class AnimationInfo:
    """What was written: the file, its frame count and rate, the motion's duration (seconds of
    planned time) and how long rendering took (wall seconds)."""

    path: str
    frames: int
    fps: float
    duration_s: float
    render_s: float


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def check_options(fps: object = 20.0, frames: object = None, max_frames: object = 120, *, names: Tuple[str, str, str] = ("fps", "frames", "max_frames")) -> Tuple[float, Optional[int], int]:
    """(fps, frames, max_frames) checked (ConfigError naming the one out of range, by `names`):
    fps in FPS_RANGE, frames None or in [2, MAX_FRAMES], max_frames in [2, MAX_FRAMES]."""
    f = as_float(names[0], fps)
    if not FPS_RANGE[0] <= f <= FPS_RANGE[1]:
        raise field_error(ConfigError, names[0], fps, f"must be between {FPS_RANGE[0]:g} and {FPS_RANGE[1]:g} frames per second")
    n = as_opt_int(names[1], frames, lo=2, hi=MAX_FRAMES)
    mx = as_int(names[2], max_frames, lo=2, hi=MAX_FRAMES)
    return f, n, mx


def check_memory(ext: str, frames: int) -> None:
    """ConfigError when a GIF of `frames` frames would hold more than MAX_GIF_BYTES."""
    need = frames * PIXELS * PIXELS * 3
    if ext == ".gif" and need > MAX_GIF_BYTES:
        raise field_error(
            ConfigError,
            "frames",
            frames,
            f"a GIF keeps every frame in memory: {need / 2**30:.1f} GiB is more than {MAX_GIF_BYTES / 2**30:g} GiB (at most {MAX_GIF_BYTES // (PIXELS * PIXELS * 3)} frames; or write an .mp4)",
        )


def check_output(out: object) -> str:
    """The extension of an animation path, or a ConfigError naming what is wrong."""
    out = as_path("animation", out)
    ext = os.path.splitext(out)[1].lower()
    if ext not in FORMATS:
        raise field_error(ConfigError, "animation", out, f"unknown animation format (valid: {', '.join(FORMATS)})")
    if ext == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise field_error(ConfigError, "animation", out, 'writing .mp4 needs imageio-ffmpeg: pip install "morseplan[video]" (or write a .gif)') from None
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise field_error(ConfigError, "animation", out, "folder does not exist")
    return ext


def _world_vertices(body, pose: np.ndarray) -> np.ndarray:
    """A body's vertices placed by one (4, 4) or many (n, 4, 4) poses."""
    v = body.vertices
    return np.einsum("...ij,vj->...vi", pose[..., :3, :3], v) + pose[..., None, :3, 3]


def _top_faces(body) -> np.ndarray:
    """Faces seen from above (normal mostly along z): enough for footprints of planar bodies."""
    tri = body.vertices[body.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    keep = np.abs(n[:, 2]) > 0.5 * np.linalg.norm(n, axis=1)
    return body.faces[keep] if keep.any() else body.faces


def _shade(tris: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """Lambert shading of triangles (n, 3, 3) of colours (n, 3): one light, no shadows."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    k = 0.4 + 0.6 * np.abs(n @ LIGHT)
    return np.clip(rgb * k[:, None], 0, 1)


class _Layer:
    """One set of moving bodies drawn as one polygon collection: the faces of each body,
    their colours, and the vertices of every polygon at a frame."""

    def __init__(self, replay: Replay, names: Sequence[str], colours: Sequence, planar: bool) -> None:
        from matplotlib.colors import to_rgb

        by_name = {b.name: b for b in replay.bodies}
        self.bodies = [by_name[n] for n in names]
        self.faces = [_top_faces(b) if planar else b.faces for b in self.bodies]
        self.poses = [replay.poses[n] for n in names]
        self.rgb = np.vstack([np.tile(to_rgb(c), (len(f), 1)) for c, f in zip(colours, self.faces)]) if names else np.zeros((0, 3))

    def triangles(self, frame: int) -> np.ndarray:
        if not self.bodies:
            return np.zeros((0, 3, 3))
        return np.concatenate([_world_vertices(b, p[frame])[f] for b, p, f in zip(self.bodies, self.poses, self.faces)])


def _layers(replay: Replay, planar: bool) -> tuple:
    robot = [b.name for b in replay.bodies if b.role == "robot"]
    moving = [b.name for b in replay.bodies if b.role == "moving"]
    owner = sorted({n.split("/")[0] for n in moving})
    colours = [MOVING_COLOURS[owner.index(n.split("/")[0]) % len(MOVING_COLOURS)] for n in moving]
    return _Layer(replay, robot, [ROBOT_COLOUR] * len(robot), planar), _Layer(replay, moving, colours, planar)


def _static_triangles(replay: Replay) -> np.ndarray:
    tris = [_world_vertices(b, b.pose)[b.faces] for b in replay.bodies if b.role == "static" and b.pose is not None]
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def _clock(replay: Replay, frame: int) -> str:
    t = replay.times[frame]
    return f"t = {t:6.2f} s / {replay.times[-1]:.2f} s   robot {replay.state_at(t)}"


def _legend_handles() -> list:
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], color="tab:blue", ls="--", lw=1.4, label="original diverse path"),
        Line2D([], [], color=ROBOT_COLOUR, lw=1.8, label="solution"),
        Line2D([], [], color="darkorange", marker="X", ls="", ms=8, label="deflects (leaves / rejoins)"),
        Line2D([], [], color="k", marker="s", ls="", ms=7, mfc="none", label="waits"),
    ]


def _event_points(replay: Replay, kind: str) -> np.ndarray:
    pts = [e.points for e in replay.events if e.kind == kind]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


class _View2D:
    """From above: static footprints, paths, markers, and the bodies' footprints per frame."""

    def __init__(self, fig, replay: Replay) -> None:
        from matplotlib.collections import PolyCollection

        ax = fig.add_axes([0.02, 0.02, 0.96, 0.9])
        self.replay = replay
        ax.add_collection(PolyCollection(list(_static_triangles(replay)[:, :, :2]), facecolors="0.35", edgecolors="none", zorder=2))
        ax.set_xlim(replay.lower[0], replay.upper[0])
        ax.set_ylim(replay.lower[1], replay.upper[1])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for key, style in (("original", dict(color="tab:blue", ls="--", lw=1.4)), ("solution", dict(color=ROBOT_COLOUR, lw=0.9, alpha=0.45))):
            if key in replay.paths:
                p = replay.paths[key]
                for k in range(p.shape[1]):
                    ax.plot(p[:, k, 0], p[:, k, 1], zorder=5, **style)
        d, w = _event_points(replay, "deflect"), _event_points(replay, "wait")
        ax.scatter(d[:, 0], d[:, 1], marker="X", s=70, c="darkorange", edgecolors="k", lw=0.5, zorder=9)
        ax.scatter(w[:, 0], w[:, 1], marker="s", s=60, facecolors="none", edgecolors="k", lw=1.2, zorder=9)
        ends = replay.paths["solution"][[0, -1], 0]
        ax.scatter(ends[:, 0], ends[:, 1], s=70, c=["red", "blue"], edgecolors="k", zorder=9)
        self.robot, self.moving = _layers(replay, planar=True)
        self.robot_pc = ax.add_collection(PolyCollection([], facecolors=self.robot.rgb, edgecolors="none", zorder=8))
        self.moving_pc = ax.add_collection(PolyCollection([], facecolors=self.moving.rgb, edgecolors="none", alpha=0.85, zorder=7))
        (self.trail,) = ax.plot([], [], color=ROBOT_COLOUR, lw=2.0, zorder=6)
        self.trail_xy = replay.paths["solution"][:, 0, :2]
        ax.legend(handles=_legend_handles(), loc="lower left", fontsize=7, framealpha=0.85)

    def update(self, frame: int) -> None:
        self.robot_pc.set_verts(self.robot.triangles(frame)[:, :, :2])
        self.moving_pc.set_verts(self.moving.triangles(frame)[:, :, :2])
        r = self.replay
        share = (r.times[frame] - r.times[0]) / max(r.times[-1] - r.times[0], 1e-12)
        n = max(1, int(round(share * (len(self.trail_xy) - 1))) + 1)
        self.trail.set_data(self.trail_xy[:n, 0], self.trail_xy[:n, 1])


def _focus(replay: Replay, *layers: _Layer) -> tuple:
    """A cube around where the robot and the moving bodies go (a little padded, inside the
    scene's bounds where it can): the camera frames the motion, not the whole scene."""
    pts = [l.triangles(k).reshape(-1, 3) for l in layers for k in range(0, len(replay.times), max(1, len(replay.times) // 12))]
    pts = [p for p in pts if len(p)]
    if not pts:
        return replay.lower, replay.upper
    p = np.concatenate(pts)
    lo, hi = np.maximum(p.min(axis=0), replay.lower), np.minimum(p.max(axis=0), replay.upper)
    centre, half = (lo + hi) / 2, 0.55 * max(float(np.max(hi - lo)), 1e-9)
    return centre - half, centre + half


class _View3D:
    """A fixed perspective: the static scene translucent, bodies shaded, paths as curves."""

    def __init__(self, fig, replay: Replay) -> None:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        ax = fig.add_axes([0.0, 0.0, 1.0, 0.92], projection="3d")
        self.replay = replay
        self.robot, self.moving = _layers(replay, planar=False)
        lo, hi = _focus(replay, self.robot, self.moving)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        # Arms are seen from the side (hands reaching over the table), mobile robots from a corner.
        ax.view_init(elev=22, azim=-100 if replay.fixed_base else -58)
        ax.add_collection3d(Poly3DCollection(_static_triangles(replay), facecolors=(0.55, 0.57, 0.62, 0.045), edgecolors=(0.25, 0.25, 0.3, 0.12), linewidths=0.25))
        for key, style in (("original", dict(color="tab:blue", ls="--", lw=1.3)), ("solution", dict(color=ROBOT_COLOUR, lw=1.6))):
            if key in replay.paths:
                p = replay.paths[key]
                for k in range(p.shape[1]):
                    ax.plot(p[:, k, 0], p[:, k, 1], p[:, k, 2], **style)
        d, w = _event_points(replay, "deflect"), _event_points(replay, "wait")
        ax.scatter(d[:, 0], d[:, 1], d[:, 2], marker="X", s=60, c="darkorange", edgecolors="k", depthshade=False)
        ax.scatter(w[:, 0], w[:, 1], w[:, 2], marker="s", s=50, facecolors="none", edgecolors="k", depthshade=False)
        ends = replay.paths["solution"][[0, -1]]
        for pts, colour in ((ends[0], "red"), (ends[1], "blue")):
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=60, c=colour, edgecolors="k", depthshade=False)
        self.robot_pc = ax.add_collection3d(Poly3DCollection(np.zeros((0, 3, 3)), edgecolors="none"))
        self.moving_pc = ax.add_collection3d(Poly3DCollection(np.zeros((0, 3, 3)), edgecolors="none"))
        fig.legend(handles=_legend_handles(), loc="lower left", fontsize=7, framealpha=0.85)

    def update(self, frame: int) -> None:
        for layer, pc in ((self.robot, self.robot_pc), (self.moving, self.moving_pc)):
            tris = layer.triangles(frame)
            pc.set_verts(tris)
            pc.set_facecolor(_shade(tris, layer.rgb) if len(tris) else "none")


def _writer(ext: str, path: str, fps: float) -> tuple:
    """(add(frame), close()) for the output format."""
    if ext == ".mp4":
        import imageio_ffmpeg

        gen = imageio_ffmpeg.write_frames(path, (PIXELS, PIXELS), fps=fps, quality=7, macro_block_size=16, pix_fmt_in="rgb24")
        gen.send(None)
        return (lambda f: gen.send(np.ascontiguousarray(f))), gen.close
    frames: List[np.ndarray] = []

    def close() -> None:
        _write_gif(path, frames, fps)

    return frames.append, close


def _write_gif(path: str, frames: List[np.ndarray], fps: float) -> None:
    """One palette for all frames (from the first, middle and last), no dithering: small files
    without colours flickering from frame to frame."""
    from PIL import Image

    pick = np.concatenate([frames[0], frames[len(frames) // 2], frames[-1]], axis=0)
    palette = Image.fromarray(pick).quantize(colors=96, method=Image.Quantize.MEDIANCUT)
    ims = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    ims[0].save(path, format="GIF", save_all=True, append_images=ims[1:], duration=max(1, int(round(1000 / fps))), loop=0, disposal=1)


def _atomic(out: str, ext: str, write: Callable[[str], None]) -> None:
    """Every output file follows the same rules (morseplan._output: atomic, symlinks written
    through, read-only outputs refused, OutputError on failure)."""
    atomic_write(out, write, ext)


def render(replay: Replay, out: str, fps: float = 20.0) -> AnimationInfo:
    """Write the replay's frames as an animation (``.gif`` or ``.mp4``)."""
    ext = check_output(out)
    t0 = time.perf_counter()
    plt = _plt()
    fig = plt.figure(figsize=(PIXELS / DPI, PIXELS / DPI), dpi=DPI)
    try:
        view = (_View2D if replay.planar else _View3D)(fig, replay)
        fig.suptitle(replay.title, fontsize=10, y=0.985)
        clock = fig.text(0.5, 0.935, "", ha="center", fontsize=10, family="monospace")

        def write(path: str) -> None:
            add, close = _writer(ext, path, fps)
            for k in range(len(replay.times)):
                view.update(k)
                clock.set_text(_clock(replay, k))
                fig.canvas.draw()
                add(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
            close()

        _atomic(out, ext, write)
    finally:
        plt.close(fig)
    return AnimationInfo(os.fspath(out), len(replay.times), float(fps), float(replay.times[-1] - replay.times[0]), time.perf_counter() - t0)


def animate(result, out: str, *, fps: float = 20.0, frames: Optional[int] = None, max_frames: int = 120) -> AnimationInfo:
    """Animate a successful result, or what a failed closed-loop execution executed (up to
    where it failed): ``frames`` frames evenly over the motion (default: one
    per 1/fps seconds of planned time, at most ``max_frames``), played at ``fps``."""
    if not result.has_motion:
        raise field_error(ConfigError, "animation", result.reason, "a failed result has no motion to animate")
    fps, frames, max_frames = check_options(fps, frames, max_frames)
    ext = check_output(out)
    check_writable("animation", os.fspath(out))  # a FIFO, a directory, ...: before rendering
    times = frame_times(result, frames, fps, max_frames)
    check_memory(ext, len(times))
    return render(from_result(result, times), os.fspath(out), fps)
