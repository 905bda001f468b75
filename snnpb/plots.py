"""Figures of the kit: scenes, retinas, trajectories, episode lengths and success tables.

Every function draws into a matplotlib Axes it is given (or makes a figure) and returns it, so
the notebooks stay short and the same pictures appear in the book, the README and the widgets.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle, Wedge

from .calibration import DEFAULT_CALIBRATION, Calibration
from .interactions import COLOURS, ROW_NAMES
from .vision import Retina, RetinaConfig, hue_to_rgb
from .world import Scene, WorldConfig


def object_colour(hue: float):
    """Matplotlib colour of an object of this hue [rad]."""
    return tuple(hue_to_rgb(np.array([hue]))[0])


def draw_scene(
    ax,
    scene: Scene,
    index: int = 0,
    pose=(0.0, 0.0, 0.0),
    trail: np.ndarray | None = None,
    world: WorldConfig = WorldConfig(),
    retina: RetinaConfig = RetinaConfig(),
    calibration: Calibration | None = DEFAULT_CALIBRATION,
    show_sectors: bool = True,
    view_range: float = 140.0,
):
    """Top view of one arena: placement area, robot, its field of view, objects, trail."""
    x, y, heading = pose
    if calibration is not None:
        c = calibration
        ax.add_patch(Rectangle((c.area_near, -c.area_width / 2), c.area_depth, c.area_width, fill=True, color="0.93", zorder=0, label="placement area"))
    half = np.degrees(retina.field_of_view / 2)
    ax.add_patch(Wedge((x, y), view_range, np.degrees(heading) - half, np.degrees(heading) + half, color="gold", alpha=0.15, zorder=1))
    if show_sectors:
        for edge in np.linspace(-retina.field_of_view / 2, retina.field_of_view / 2, retina.n_sectors + 1):
            a = heading + edge
            ax.plot([x, x + view_range * np.cos(a)], [y, y + view_range * np.sin(a)], color="goldenrod", lw=0.5, alpha=0.6, zorder=1)
    if trail is not None:
        ax.plot(trail[:, 0], trail[:, 1], color="0.3", lw=1.2, zorder=2)
    for k in range(scene.hues.shape[1]):
        if scene.present[index, k]:
            px, py = scene.positions[index, k]
            ax.add_patch(Circle((px, py), world.object_radius, facecolor=object_colour(scene.hues[index, k]), edgecolor="k", lw=1.5 if k == 0 else 0.5, zorder=3))
    ax.add_patch(Circle((x, y), world.robot_radius, facecolor="white", edgecolor="k", zorder=4))
    ax.plot([x, x + world.robot_radius * np.cos(heading)], [y, y + world.robot_radius * np.sin(heading)], color="k", lw=2, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlim(-75, 140)
    ax.set_ylim(-95, 95)
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    return ax


def draw_retina(ax, retina: Retina, index: int = 0, config: RetinaConfig = RetinaConfig()):
    """The nine sectors as the robot sees them, left to right: each strip filled to its coverage
    fraction with its dominant colour (the strip's height stands for its whole area)."""
    n = config.n_sectors
    for s in range(n):
        ax.add_patch(Rectangle((s, 0), 1, 1, facecolor="white", edgecolor="0.6", lw=0.8))
        f = retina.fraction[index, s]
        if f > 0:
            ax.add_patch(Rectangle((s, 0.5 - f / 2), 1, f, facecolor=object_colour(retina.hue[index, s]), edgecolor="none"))
        ax.text(s + 0.5, -0.12, f"{f:.2f}", ha="center", va="top", fontsize=8)
    ax.set_xlim(0, n)
    ax.set_ylim(-0.3, 1.05)
    half = np.degrees(config.field_of_view / 2)
    ax.set_xticks([0, n / 2, n], [f"+{half:.0f}°", "0°", f"-{half:.0f}°"])
    ax.set_yticks([])
    ax.set_title("retina: coverage and dominant colour per sector")
    return ax


def plot_trajectories(ax, scene: Scene, poses: np.ndarray, episodes, labels=None, world: WorldConfig = WorldConfig()):
    """Overlay the trails of several episodes (poses: (T+1, E, 3)) with their objects."""
    cmap = plt.get_cmap("tab10")
    for n, e in enumerate(episodes):
        ax.plot(poses[:, e, 0], poses[:, e, 1], color=cmap(n % 10), lw=1.5, label=None if labels is None else labels[n])
        ax.plot(*poses[-1, e, :2], "o", color=cmap(n % 10), ms=3)
        for k in range(scene.hues.shape[1]):
            if scene.present[e, k]:
                ax.add_patch(Circle(scene.positions[e, k], world.object_radius, facecolor=object_colour(scene.hues[e, k]), edgecolor=cmap(n % 10), lw=1.5 if k == 0 else 0.5, alpha=0.9))
    ax.add_patch(Circle((0, 0), world.robot_radius, facecolor="none", edgecolor="k", ls="--"))
    ax.set_aspect("equal")
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    if labels is not None:
        ax.legend(fontsize=7, loc="lower right")
    return ax


def plot_length_histogram(ax, lengths: np.ndarray, paper_mean: float, title: str, accepted=None):
    """Histogram of episode lengths with our mean, the paper's and SPEC's accepted range."""
    ax.hist(lengths, bins=30, color="steelblue", alpha=0.8)
    ax.axvline(lengths.mean(), color="navy", lw=2, label=f"ours: mean {lengths.mean():.1f}")
    ax.axvline(paper_mean, color="crimson", lw=2, ls="--", label=f"paper: about {paper_mean}")
    if accepted is not None:
        ax.axvspan(*accepted, color="crimson", alpha=0.08, label=f"accepted {accepted[0]}-{accepted[1]}")
    ax.set_xlabel("steps until the teacher rests")
    ax.set_ylabel("sequences")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return ax


def plot_success_table(ax, success: np.ndarray, trained: np.ndarray | None = None, title: str = "", cmap: str = "viridis"):
    """A 6 x 6 success table as in Figs. 5-8: percent in each cell, trained cells framed."""
    pct = 100 * np.asarray(success, dtype=float)
    ax.imshow(pct, vmin=0, vmax=100, cmap=cmap)
    for r in range(6):
        for c in range(6):
            v = pct[r, c]
            text = "–" if np.isnan(v) else f"{v:.0f}"
            ax.text(c, r, text, ha="center", va="center", fontsize=9, color="white" if not np.isnan(v) and v < 60 else "black")
            if trained is not None and trained[r, c]:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, edgecolor="black", lw=2.5))
    ax.set_xticks(range(6), COLOURS, rotation=45, ha="right")
    ax.set_yticks(range(6), ROW_NAMES)
    ax.set_title(title)
    return ax


def scene_figure(seed: int = 3):
    """The picture of the README: a random scene from above and what the robot sees of it."""
    from .vision import see
    from .world import sample_scenes

    scene = sample_scenes(np.random.default_rng(seed), np.radians([180.0]), np.radians([30.0]))
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.2, 1]})
    draw_scene(ax0, scene)
    ax0.set_title("top view: field of view in 9 sectors; target has the thick rim")
    draw_retina(ax1, see(np.zeros((1, 3)), scene))
    fig.tight_layout()
    return fig
