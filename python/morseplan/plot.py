"""Pictures of 2D scenes (drawn from above): obstacles, roadmap, Morse topology, paths, and
moving-obstacle trajectories. matplotlib only; nothing here is on a planning hot path."""

from __future__ import annotations

import os
from typing import Any, Optional, Sequence

import numpy as np

from ._output import atomic_write
from .errors import ConfigError, MorseplanError, OutputError, field_error

REGION_CMAP = "tab20"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_scene(ax, scene, color: str = "0.35") -> None:
    from matplotlib.collections import PolyCollection

    polys = []
    for _, m in scene.world_meshes():
        tri = m.vertices[m.faces][:, :, :2]
        polys.extend(tri)
    if polys:
        ax.add_collection(PolyCollection(polys, facecolors=color, edgecolors="none", zorder=2))
    ax.set_xlim(scene.lower[0], scene.upper[0])
    ax.set_ylim(scene.lower[1], scene.upper[1])
    ax.set_aspect("equal")


def draw_roadmap(ax, roadmap, color: str = "0.8", max_edges: int = 40_000) -> None:
    from matplotlib.collections import LineCollection

    v = roadmap.vertices()[:, :2]
    e = roadmap.edges()
    if len(e) > max_edges:
        e = e[:: int(np.ceil(len(e) / max_edges))]
    ax.add_collection(LineCollection(v[e], colors=color, linewidths=0.2, zorder=1))


def draw_robot(ax, robot, q: Sequence[float], color: str = "tab:red", alpha: float = 0.9, zorder: int = 6) -> None:
    """Footprint of every link of a robot at q (its meshes projected on the floor)."""
    from matplotlib.collections import PolyCollection

    poses = robot.link_poses(q)
    polys = []
    for pose, meshes in zip(poses, robot.link_meshes()):
        for m in meshes:
            w = (pose[:3, :3] @ m.vertices.T).T + pose[:3, 3]
            polys.extend(w[m.faces][:, :, :2])
    ax.add_collection(PolyCollection(polys, facecolors=color, edgecolors="none", alpha=alpha, zorder=zorder))


def draw_path(ax: Any, configs: np.ndarray, color: Any, label: Optional[str] = None, lw: float = 1.6, ls: str = "-", zorder: float = 5) -> None:
    c = np.asarray(configs)
    if len(c):
        ax.plot(c[:, 0], c[:, 1], color=color, lw=lw, ls=ls, label=label, zorder=zorder)


def topology_figure(roadmap, start=None, goal=None, paths: Sequence = (), title: str = "", out: Optional[str] = None, size: float = 9.0):
    """The method in one picture: obstacles, roadmap (light), regions (vertex colours),
    obstacle points coloured by f, critical points, and the ranked diverse paths."""
    plt = _plt()
    topo = roadmap.topology
    fig, ax = plt.subplots(figsize=(size, size * 0.92))
    draw_roadmap(ax, roadmap, color="0.88")
    v = roadmap.vertices()
    reg = topo.regions
    cmap = plt.get_cmap(REGION_CMAP)
    shuffled = (np.where(reg >= 0, reg, 0) * 7919) % 20
    colours = np.where(reg[:, None] >= 0, cmap(shuffled)[:, :4], np.array([[0.7, 0.7, 0.7, 1.0]]))
    ax.scatter(v[:, 0], v[:, 1], s=1.2, c=colours, lw=0, zorder=1.5, alpha=0.6)
    draw_scene(ax, roadmap.scene)
    op = topo.obstacle_points
    if len(op):
        sc = ax.scatter(op[:, 0], op[:, 1], s=2.5, c=topo.morse_values, cmap="viridis", lw=0, zorder=3)
        fig.colorbar(sc, ax=ax, fraction=0.035, pad=0.01, label="Morse function f = D x Gamma on obstacle points")
    for pts in topo.feasible:
        if len(pts):
            ax.scatter(v[pts, 0], v[pts, 1], s=3, c="k", lw=0, zorder=3.5, alpha=0.5)
    cp = topo.critical_points
    if len(cp):
        kinds = np.array(topo.critical_kinds)
        for kind, marker, col in (("max", "^", "tab:red"), ("min", "v", "tab:blue")):
            sel = kinds == kind
            ax.scatter(cp[sel, 0], cp[sel, 1], marker=marker, s=38, c=col, edgecolors="k", lw=0.5, zorder=7, label=f"critical point ({kind})")
    palette = plt.get_cmap("tab10")
    for i, p in enumerate(paths):
        draw_path(ax, p.configs, palette(i % 10), label=f"#{i + 1}: length {p.length:.1f}, {len(p.signature)} cps", lw=2.2 if i == 0 else 1.3, zorder=8 - i * 0.01)
    if start is not None:
        ax.scatter([start[0]], [start[1]], s=90, c="red", marker="o", edgecolors="k", zorder=9, label="start")
    if goal is not None:
        ax.scatter([goal[0]], [goal[1]], s=90, c="blue", marker="o", edgecolors="k", zorder=9, label="goal")
    ax.set_title(title or f"{roadmap.scene.name}: {roadmap.num_vertices} vertices, {topo.num_critical} critical points, {topo.num_regions} regions")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85, bbox_to_anchor=(1.16, 1.0))
    fig.tight_layout()
    if out:
        save(fig, out)
    return fig


def picture_format(out: str, field: str = "output", cls: "type[MorseplanError]" = OutputError) -> str:
    """The extension of a picture path (".png" when it has none), or `cls` naming `field`
    when matplotlib cannot write that format; cheap enough to check before the work."""
    ext = os.path.splitext(out)[1] or ".png"
    fig = _plt().figure()
    try:
        supported = fig.canvas.get_supported_filetypes()
    finally:
        _plt().close(fig)
    if ext[1:].lower() not in supported:
        raise field_error(cls, field, out, f"unknown picture format {ext!r} (valid: {', '.join('.' + k for k in sorted(supported))})")
    return ext


def save(fig, out: str, dpi: int = 90) -> None:
    """Write a figure atomically (morseplan._output's rules; OutputError on failure)."""
    try:
        ext = picture_format(out)
        atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=dpi, format=ext[1:].lower()), ext)
    finally:
        _plt().close(fig)


def result_figure(result, out: Optional[str] = None, size: float = 9.0):
    """A planning result from above: static obstacles, the obstacles' trajectories (and their
    bodies at t = 0), the original diverse path, and the solution. 2D scenes only (ConfigError
    otherwise: a 3D scene seen from above is a grey square)."""
    if result.scene is not None and not result.scene.planar:
        raise field_error(ConfigError, "plot", result.scene.name, "not a 2D scene: result pictures are drawn from above for planar scenes (use an animation, which draws 3D scenes)")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(size, size * 0.92))
    scene = result.scene
    draw_scene(ax, scene)
    palette = plt.get_cmap("tab10")
    if result.obstacles is not None:
        for i, b in enumerate(result.obstacles.bodies):
            w = np.asarray(b.waypoints)
            c = palette((i + 2) % 10)
            ax.plot(w[:, 0], w[:, 1], color=c, lw=0.8, alpha=0.7, zorder=3)
            draw_robot(ax, b.robot, w[0], color=c, alpha=0.55, zorder=4)
    if result.original is not None:
        draw_path(ax, result.original.configs, "tab:blue", label=f"original diverse path ({result.original.length:.1f})", lw=1.6, ls="--", zorder=6)
    if result.success:
        draw_path(ax, result.path.configs, "tab:red", label=f"solution, {result.strategy} ({result.metrics['length']:.1f})", lw=2.2, zorder=7)
        q0, q1 = result.path.configs[0], result.path.configs[-1]
        draw_robot(ax, result.robot, q0, color="red", alpha=0.9, zorder=8)
        draw_robot(ax, result.robot, q1, color="blue", alpha=0.9, zorder=8)
    m = result.metrics
    ax.set_title(f"{scene.name}: {result.planner} {result.strategy}, {m.get('obstacles', 0)} moving obstacles, query {1000 * m['query_time_s']:.1f} ms")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    if out:
        save(fig, out)
    return fig
