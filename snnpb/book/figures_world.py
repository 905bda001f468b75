"""Figures of the world and the network: scenes, retinas, trajectories, episode lengths, the
architecture, second-order weights and a learning curve (chapters 1 and 2, the README's picture).

Every function draws into a matplotlib Axes it is given (or makes a figure) and returns it, so
the notebooks stay short and the same pictures appear in the book, the README and the widgets.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle, Wedge

from ..calibration import DEFAULT_CALIBRATION, Calibration
from ..vision import Retina, RetinaConfig, hue_to_rgb
from ..world import Scene, WorldConfig


def object_colour(hue: float):
    """Matplotlib colour of an object of this hue [rad]."""
    return tuple(hue_to_rgb(np.array([hue]))[0])


def label_colour(label: str):
    """Matplotlib colour of the target of an interaction label such as "moveto-green"."""
    from ..interactions import HUES_DEG, as_interaction

    return object_colour(np.radians(HUES_DEG[as_interaction(label).colour]))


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
        ax.add_patch(
            Rectangle(
                (c.area_near, -c.area_width / 2),
                c.area_depth,
                c.area_width,
                fill=True,
                color="0.93",
                zorder=0,
                label="placement area",
            )
        )
    half = np.degrees(retina.field_of_view / 2)
    ax.add_patch(
        Wedge(
            (x, y),
            view_range,
            np.degrees(heading) - half,
            np.degrees(heading) + half,
            color="gold",
            alpha=0.15,
            zorder=1,
        )
    )
    if show_sectors:
        for edge in np.linspace(-retina.field_of_view / 2, retina.field_of_view / 2, retina.n_sectors + 1):
            a = heading + edge
            ax.plot(
                [x, x + view_range * np.cos(a)],
                [y, y + view_range * np.sin(a)],
                color="goldenrod",
                lw=0.5,
                alpha=0.6,
                zorder=1,
            )
    if trail is not None:
        ax.plot(trail[:, 0], trail[:, 1], color="0.3", lw=1.2, zorder=2)
    for k in range(scene.hues.shape[1]):
        if scene.present[index, k]:
            px, py = scene.positions[index, k]
            ax.add_patch(
                Circle(
                    (px, py),
                    world.object_radius,
                    facecolor=object_colour(scene.hues[index, k]),
                    edgecolor="k",
                    lw=1.5 if k == 0 else 0.5,
                    zorder=3,
                )
            )
    ax.add_patch(Circle((x, y), world.robot_radius, facecolor="white", edgecolor="k", zorder=4))
    ax.plot(
        [x, x + world.robot_radius * np.cos(heading)],
        [y, y + world.robot_radius * np.sin(heading)],
        color="k",
        lw=2,
        zorder=5,
    )
    ax.set_aspect("equal")
    ax.set_xlim(-75, 140)
    ax.set_ylim(-95, 95)
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    return ax


def draw_retina(ax, retina: Retina, index: int = 0, config: RetinaConfig = RetinaConfig()):
    """The nine sectors as the robot sees them, left to right: each strip filled to its coverage
    fraction with its dominant colour (the strip's height stands for its whole area); the number
    under each strip is its coverage in percent."""
    n = config.n_sectors
    for s in range(n):
        ax.add_patch(Rectangle((s, 0), 1, 1, facecolor="white", edgecolor="0.6", lw=0.8))
        f = retina.fraction[index, s]
        if f > 0:
            ax.add_patch(
                Rectangle((s, 0.5 - f / 2), 1, f, facecolor=object_colour(retina.hue[index, s]), edgecolor="none")
            )
        ax.text(s + 0.5, -0.12, f"{100 * f:.0f}", ha="center", va="top", fontsize=9)
    ax.set_xlim(0, n)
    ax.set_ylim(-0.3, 1.05)
    half = np.degrees(config.field_of_view / 2)
    ax.set_xticks([0, n / 2, n], [f"+{half:.0f}°", "0°", f"-{half:.0f}°"])
    ax.set_yticks([])
    ax.set_title("retina: coverage (%) and dominant\ncolour per sector")
    return ax


def plot_trajectories(ax, scene: Scene, poses: np.ndarray, episodes, labels=None, world: WorldConfig = WorldConfig()):
    """Overlay the trails of several episodes (poses: (T+1, E, 3)) with their objects."""
    cmap = plt.get_cmap("tab10")
    for n, e in enumerate(episodes):
        ax.plot(poses[:, e, 0], poses[:, e, 1], color=cmap(n % 10), lw=1.5, label=None if labels is None else labels[n])
        ax.plot(*poses[-1, e, :2], "o", color=cmap(n % 10), ms=3)
        for k in range(scene.hues.shape[1]):
            if scene.present[e, k]:
                ax.add_patch(
                    Circle(
                        scene.positions[e, k],
                        world.object_radius,
                        facecolor=object_colour(scene.hues[e, k]),
                        edgecolor=cmap(n % 10),
                        lw=1.5 if k == 0 else 0.5,
                        alpha=0.9,
                    )
                )
    ax.add_patch(Circle((0, 0), world.robot_radius, facecolor="none", edgecolor="k", ls="--"))
    ax.set_aspect("equal")
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    if labels is not None:
        ax.legend(fontsize=9, loc="lower right")
    return ax


def plot_length_histogram(ax, lengths: np.ndarray, paper_mean: float, title: str, accepted=None):
    """Histogram of episode lengths with our mean, the paper's, and the accepted range (book/choices.md, Teacher and episodes)."""
    ax.hist(lengths, bins=30, color="steelblue", alpha=0.8)
    ax.axvline(lengths.mean(), color="navy", lw=2, label=f"ours: mean {lengths.mean():.1f}")
    ax.axvline(paper_mean, color="crimson", lw=2, ls="--", label=f"paper: about {paper_mean}")
    if accepted is not None:
        ax.axvspan(*accepted, color="crimson", alpha=0.08, label=f"accepted {accepted[0]}-{accepted[1]}")
    ax.set_xlabel("steps until the teacher rests")
    ax.set_ylabel("sequences")
    ax.set_title(title)
    ax.legend(fontsize=9)
    return ax


def scene_figure(seed: int = 3):
    """The picture of the README: a random scene from above and what the robot sees of it."""
    from ..vision import see
    from ..world import sample_scenes

    scene = sample_scenes(np.random.default_rng(seed), np.radians([180.0]), np.radians([30.0]))
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(6.8, 3.4), gridspec_kw={"width_ratios": [1.2, 1]})
    draw_scene(ax0, scene)
    ax0.set_title("top view: the view in 9 sectors;\nthe target has the thick rim", fontsize=10)
    draw_retina(ax1, see(np.zeros((1, 3)), scene))
    fig.tight_layout()
    return fig


def draw_architecture(ax, config=None):
    """The sNNPB in the spirit of the paper's Fig. 3, with the real layer sizes of `config`."""
    from ..model import ModelConfig

    cfg = config or ModelConfig()
    boxes = {  # name: (x, y, label)
        "VI": (0.0, 0.0, f"VI\n{cfg.n_vi} nodes\nretina code ({cfg.visual_code})"),
        "H": (0.0, 1.4, f"H\n{cfg.n_h} nodes, tanh"),
        "VR": (0.0, 2.8, f"VR\n{cfg.n_vr} nodes, tanh"),
        "MO": (0.0, 4.2, f"MO\n{cfg.n_mo} nodes, linear\n({cfg.motor_code} motor code)"),
        "PB": (3.2, 1.4, f"PB\n{cfg.n_pb} nodes\nconcept vector u"),
        "sC": (3.2, 2.8, f"sC\n{cfg.n_mo} x ({cfg.n_vr} + 1) nodes\nlinear"),
    }
    for name, (x, y, label) in boxes.items():
        grey = name in ("PB", "sC")
        ax.add_patch(Rectangle((x - 1.1, y - 0.45), 2.2, 0.9, facecolor="0.85" if grey else "white", edgecolor="k"))
        ax.text(x, y, label, ha="center", va="center", fontsize=9)
    arrow = dict(arrowstyle="->", lw=1.5)
    for a, b, text in (
        ("VI", "H", "Eq. (7)"),
        ("H", "VR", "Eq. (7)"),
        ("VR", "MO", "Eq. (8)"),
        ("PB", "sC", "Eq. (9)"),
    ):
        (x0, y0, _), (x1, y1, _) = boxes[a], boxes[b]
        ax.annotate("", xy=(x1, y1 - 0.45), xytext=(x0, y0 + 0.45), arrowprops=arrow)
        ax.text(x0 - 0.12, (y0 + y1) / 2, text, fontsize=9, color="0.3", va="center", ha="right")
    ax.annotate("", xy=(0.05, 3.5), xytext=(2.1, 2.8), arrowprops=dict(arrowstyle="->", lw=1.5, ls="--", color="0.35"))
    ax.text(1.75, 3.6, "sets the VR -> MO\nweights", fontsize=9, color="0.3", ha="center")
    ax.text(0.0, -0.85, "sem-net (white)", ha="center", fontsize=9)
    ax.text(3.2, 0.55, "pb-net (grey)", ha="center", fontsize=9)
    ax.set_xlim(-2.0, 4.6)
    ax.set_ylim(-1.1, 4.9)
    ax.set_aspect("equal")
    ax.axis("off")
    return ax


def plot_second_order_weights(axes, weights: dict, titles: list[str]):
    """Heatmaps of sC (N_MO, 1 + N_VR) for several concept vectors, on one colour scale."""
    vmax = max(float(np.abs(w).max()) for w in weights.values())
    for ax, w, title in zip(axes, weights.values(), titles):
        im = ax.imshow(np.asarray(w), cmap="RdBu_r", vmin=-vmax, vmax=vmax, aspect="auto")
        ax.set_yticks(range(w.shape[0]), ["vL", "vR"] if w.shape[0] == 2 else [f"MO{i}" for i in range(w.shape[0])])
        ax.set_xticks(range(w.shape[1]), ["bias"] + [str(j) for j in range(1, w.shape[1])], fontsize=9)
        ax.set_xlabel("VR node j (0 = bias unit)")
        ax.set_title(title, fontsize=9)
    plt.colorbar(im, ax=list(axes), shrink=0.8, label="sC_ij")
    return axes


def plot_learning_curve(ax, iterations: np.ndarray, error: np.ndarray, label: str = "", scale: str = "log"):
    """E against learning iteration (Algorithm 1)."""
    ax.plot(iterations, error, label=label)
    ax.set_yscale(scale)
    ax.set_xlabel("learning iteration T")
    ax.set_ylabel("error E (mean over samples)")
    if label:
        ax.legend()
    return ax
