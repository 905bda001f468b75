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
    return _table_heatmap(ax, pct, 0, 100, cmap, "{:.0f}", lambda v: v < 60, trained, title)


def _table_heatmap(ax, values, vmin, vmax, cmap, fmt: str, dark, trained, title: str):
    """A 6 x 6 heatmap with a number in every cell (white where dark(v)), trained cells framed."""
    ax.imshow(values, vmin=vmin, vmax=vmax, cmap=cmap)
    for r in range(6):
        for c in range(6):
            v = values[r, c]
            text = "–" if np.isnan(v) else fmt.format(v)
            ax.text(c, r, text, ha="center", va="center", fontsize=9, color="white" if not np.isnan(v) and dark(v) else "black")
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


def draw_architecture(ax, config=None):
    """The sNNPB in the spirit of the paper's Fig. 3, with the real layer sizes of `config`."""
    from .model import ModelConfig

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
        ax.text(x, y, label, ha="center", va="center", fontsize=8.5)
    arrow = dict(arrowstyle="->", lw=1.5)
    for a, b, text in (("VI", "H", "Eq. (7)"), ("H", "VR", "Eq. (7)"), ("VR", "MO", "Eq. (8)"), ("PB", "sC", "Eq. (9)")):
        (x0, y0, _), (x1, y1, _) = boxes[a], boxes[b]
        ax.annotate("", xy=(x1, y1 - 0.45), xytext=(x0, y0 + 0.45), arrowprops=arrow)
        ax.text(x0 - 0.12, (y0 + y1) / 2, text, fontsize=7.5, color="0.3", va="center", ha="right")
    ax.annotate("", xy=(0.05, 3.5), xytext=(2.1, 2.8), arrowprops=dict(arrowstyle="->", lw=1.5, ls="--", color="0.35"))
    ax.text(1.75, 3.6, "sets the VR -> MO\nweights", fontsize=7.5, color="0.3", ha="center")
    ax.text(0.0, -0.85, "sem-net (white)", ha="center", fontsize=8)
    ax.text(3.2, 0.55, "pb-net (grey)", ha="center", fontsize=8)
    ax.set_xlim(-2.0, 4.6)
    ax.set_ylim(-1.1, 4.9)
    ax.set_aspect("equal")
    ax.axis("off")
    return ax


def plot_second_order_weights(axes, weights: dict, titles: list[str]):
    """Heatmaps of sC (N_MO, 1 + N_VR) for several concept vectors, on one colour scale."""
    vmax = max(float(np.abs(w).max()) for w in weights.values())
    for ax, (name, w), title in zip(axes, weights.items(), titles):
        im = ax.imshow(np.asarray(w), cmap="RdBu_r", vmin=-vmax, vmax=vmax, aspect="auto")
        ax.set_yticks(range(w.shape[0]), ["vL", "vR"] if w.shape[0] == 2 else [f"MO{i}" for i in range(w.shape[0])])
        ax.set_xticks(range(w.shape[1]), ["bias"] + [str(j) for j in range(1, w.shape[1])], fontsize=7)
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


# ---------------------------------------------------------------------------------------------
# The reproduction of Figs. 5-8 (SPEC 10, 12), for the block chapters.
# `results` is `reproduction.load_results()`: {(block, setup): {seed: (6, 6) success}};
# `chance` is `reproduction.load_chance()`: {seed: (6, 6) success of a robot that never moves}.
# A (block, setup) not yet in `results` is drawn as an empty panel saying so.

from .reproduction import chance_mean, mean_table, seed_tables  # noqa: E402  (result tables, loaded there)

SETUP_TITLES = {"hue-linear": "hue + linear", "rgb-linear": "RGB + linear", "hue-gaussian": "hue + Gaussian"}
CHANCE_MARGIN = 0.05  # "above chance": the mean beats the still robot's mean by more than 5 points


def above_chance(success, chance_table, margin: float = CHANCE_MARGIN):
    """(6, 6) bool, True where success beats chance by more than margin; None without chance."""
    if chance_table is None:
        return None
    return np.asarray(success) > np.asarray(chance_table) + margin


def _blank_panel(ax, text: str, title: str = ""):
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=10, color="0.35", wrap=True, transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)
    return ax


def _cell_texts(ax):
    """{(row, column): Text} of the numbers plot_success_table wrote into ax."""
    out = {}
    for t in ax.texts:
        c, r = t.get_position()
        if float(c).is_integer() and float(r).is_integer() and 0 <= r < 6 and 0 <= c < 6:
            out[int(r), int(c)] = t
    return out


def grey_out(ax, mask):
    """Wash out the cells of a drawn success table where mask is True; their numbers stay legible."""
    texts = _cell_texts(ax)
    for r, c in zip(*np.nonzero(np.asarray(mask))):
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor="white", alpha=0.72, edgecolor="none", zorder=0.5))
        if (r, c) in texts:
            texts[r, c].set_color("0.3")
    return ax


def _set_cell_fontsize(ax, size: float):
    for t in _cell_texts(ax).values():
        t.set_fontsize(size)


def plot_difference_table(ax, diff, trained=None, title: str = "", limit: float = 100.0):
    """A 6 x 6 table of differences (fractions, shown in percentage points, e.g. ours minus the
    paper's): blue where positive, red where negative, signed numbers, trained cells framed."""
    pts = 100 * np.asarray(diff, dtype=float)
    return _table_heatmap(ax, pts, -limit, limit, "RdBu", "{:+.0f}", lambda v: abs(v) > 0.6 * limit, trained, title)


def plot_mean_table(ax, block, setup: str, results: dict, chance: dict | None = None, margin: float = CHANCE_MARGIN, title: str | None = None):
    """Our mean table of one (block, setup), trained cells framed, cells not above chance washed out."""
    from .interactions import trained_mask

    tables = seed_tables(results, block, setup)
    if title is None:
        title = SETUP_TITLES[setup] if tables is None else f"{SETUP_TITLES[setup]}: ours, mean of {len(tables)} seeds (%)"
    if tables is None:
        return _blank_panel(ax, f"Block {block}, {SETUP_TITLES[setup]}:\nnot yet trained", title)
    plot_success_table(ax, tables.mean(0), trained_mask(block), title)
    weak = above_chance(tables.mean(0), chance_mean(chance or {}), margin)
    if weak is not None:
        grey_out(ax, ~weak)
    return ax


def plot_paper_table(ax, block, setup: str, title: str | None = None):
    """The paper's table for one (block, setup), or a panel saying the paper shows none."""
    from .interactions import trained_mask
    from .paper import paper_table

    paper = paper_table(block, setup)
    title = f"{SETUP_TITLES[setup]}: paper (%)" if title is None else title
    if paper is None:
        return _blank_panel(ax, f"the paper shows no\n{SETUP_TITLES[setup]} table\nfor Block {block}", title)
    return plot_success_table(ax, paper, trained_mask(block), title)


def plot_block_comparison(block, setup: str, results: dict, chance: dict | None = None, margin: float = CHANCE_MARGIN):
    """One (block, setup) as in Figs. 5-8, in four panels: our mean table (pale: not more than
    `margin` above chance), the paper's, the chance floor, and ours minus the paper's."""
    from .interactions import trained_mask
    from .paper import paper_table

    ours, paper, floor = mean_table(results, block, setup), paper_table(block, setup), chance_mean(chance or {})
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 9.2), layout="constrained")
    plot_mean_table(axes[0, 0], block, setup, results, chance, margin, title="ours: mean over seeds (%)")
    plot_paper_table(axes[0, 1], block, setup, title="paper (%)")
    if floor is None:
        _blank_panel(axes[1, 0], "chance tables not yet computed", "chance")
    else:
        plot_success_table(axes[1, 0], floor, None, "chance: a robot that never moves (%)")
    if ours is None or paper is None:
        _blank_panel(axes[1, 1], "nothing to compare", "ours minus paper")
    else:
        plot_difference_table(axes[1, 1], ours - paper, trained_mask(block), "ours minus paper (points)")
    pale = "" if floor is None else f"; pale cells: not more than {100 * margin:.0f} points above chance"
    fig.suptitle(f"Block {block}, {SETUP_TITLES[setup]}: framed cells trained{pale}", fontsize=11)
    return fig


def plot_seed_spread(block, setup: str, results: dict):
    """Each seed's table, small, and the range (max - min) over the seeds, cell by cell."""
    from .interactions import trained_mask

    tables = seed_tables(results, block, setup)
    if tables is None:
        fig, ax = plt.subplots(figsize=(4, 1.5))
        _blank_panel(ax, f"Block {block}, {SETUP_TITLES[setup]}: not yet trained")
        return fig
    seeds = sorted(results[(str(block), setup)])
    mask = trained_mask(block)
    fig, axes = plt.subplots(1, len(seeds) + 1, figsize=(3.1 * (len(seeds) + 1) + 0.6, 3.7), layout="constrained")
    for n, (ax, seed, table) in enumerate(zip(axes, seeds, tables)):
        plot_success_table(ax, table, mask, f"seed {seed} (%)")
    plot_success_table(axes[-1], tables.max(0) - tables.min(0), mask, "range over seeds (points)", cmap="magma")
    for n, ax in enumerate(axes):
        _set_cell_fontsize(ax, 7.5)
        ax.tick_params(labelsize=8)
        if n:
            ax.set_yticklabels([])
    fig.suptitle(f"Block {block}, {SETUP_TITLES[setup]}: the networks one by one", fontsize=11)
    return fig


def plot_setup_overview(block, results: dict, chance: dict | None = None, setups=tuple(SETUP_TITLES), margin: float = CHANCE_MARGIN):
    """One block under every setup: our mean tables (top row) above the paper's (bottom row)."""
    fig, axes = plt.subplots(2, len(setups), figsize=(4.2 * len(setups), 8.6), layout="constrained")
    for n, setup in enumerate(setups):
        plot_mean_table(axes[0, n], block, setup, results, chance, margin, title=f"{SETUP_TITLES[setup]}: ours")
        plot_paper_table(axes[1, n], block, setup, title=f"{SETUP_TITLES[setup]}: paper")
    for ax in axes[:, 1:].ravel():
        ax.set_yticklabels([])
    pale = "" if not chance else f", pale: not more than {100 * margin:.0f} points above chance"
    fig.suptitle(f"Block {block}: success (%) under the three setups (framed: trained{pale})", fontsize=11)
    return fig


def hue_distance_deg(colour_a: str, colour_b: str) -> float:
    """Distance of two object colours on the hue circle, in degrees (0-180)."""
    from .interactions import HUES_DEG

    d = abs(HUES_DEG[colour_a] - HUES_DEG[colour_b]) % 360
    return float(min(d, 360 - d))


def transfer_profile(success, colour: str = "cyan", offset_deg: int = 0, exclude=None):
    """Success along the two lines of the table through orientto-`colour`+`offset_deg`: the cells of
    that offset's row grouped by hue distance from `colour`, and the cells of that colour's column
    grouped by offset distance from `offset_deg` (mean within a group); cells where `exclude` is True
    (e.g. the trained ones) are left out. Returns (by_hue, by_offset), {distance [deg]: success}."""
    from .interactions import OFFSETS_DEG

    success = np.asarray(success, dtype=float)
    keep = np.ones((6, 6), bool) if exclude is None else ~np.asarray(exclude)
    row, column = 1 + OFFSETS_DEG.index(offset_deg), COLOURS.index(colour)
    hue_d = np.array([hue_distance_deg(c, colour) for c in COLOURS])
    off_d = np.abs(np.array(OFFSETS_DEG) - offset_deg)
    by_hue, by_offset = {}, {}
    for d in sorted(set(hue_d)):
        cells = success[row][(hue_d == d) & keep[row]]
        if cells.size:
            by_hue[float(d)] = float(cells.mean())
    for d in sorted(set(off_d)):
        cells = success[1:, column][(off_d == d) & keep[1:, column]]
        if cells.size:
            by_offset[float(d)] = float(cells.mean())
    return by_hue, by_offset


def plot_transfer_profiles(axes, profiles: dict, chance_profile=None, colour: str = "cyan", offset_deg: int = 0):
    """Two panels from `transfer_profile`: success against hue distance and against offset distance. profiles:
    {label: (by_hue, by_offset)} from `transfer_profile`; a label naming a setup ('hue + linear')
    takes that setup's colour, and one containing 'paper' is drawn dashed."""
    cmap = plt.get_cmap("tab10")
    for n, (label, (by_hue, by_offset)) in enumerate(profiles.items()):
        line_colour = next((cmap(k) for k, t in enumerate(SETUP_TITLES.values()) if t in label), cmap(n))
        style = dict(ls="--", marker="s", mfc="none", color=line_colour) if "paper" in label else dict(ls="-", marker="o", color=line_colour)
        axes[0].plot(list(by_hue), [100 * v for v in by_hue.values()], label=label, **style)
        axes[1].plot(list(by_offset), [100 * v for v in by_offset.values()], label=label, **style)
    if chance_profile is not None:
        axes[0].plot(list(chance_profile[0]), [100 * v for v in chance_profile[0].values()], color="0.5", ls=":", label="chance")
        axes[1].plot(list(chance_profile[1]), [100 * v for v in chance_profile[1].values()], color="0.5", ls=":", label="chance")
    hue_ticks = sorted({d for by_hue, _ in profiles.values() for d in by_hue})
    offset_ticks = sorted({d for _, by_offset in profiles.values() for d in by_offset})
    axes[0].set_xticks(hue_ticks, [f"{d:.0f}" for d in hue_ticks])
    axes[1].set_xticks(offset_ticks, [f"{d:.0f}" for d in offset_ticks])
    axes[0].set_xlabel(f"hue distance from {colour} [°]")
    axes[0].set_title(f"along the row orient{offset_deg:+d}")
    axes[1].set_xlabel(f"offset distance from {offset_deg:+d}° [°]")
    axes[1].set_title(f"along the column {colour}")
    for ax in axes:
        ax.set_ylabel("success (%)")
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    return axes


def plot_cells_by_setup(ax, block, cells, results: dict, chance: dict | None = None, setups=tuple(SETUP_TITLES)):
    """Bars: our mean success of some cells of one block per setup, one dot per seed, the paper's
    value as a black bar-wide tick, chance as a grey tick. cells: [(row, column), ...]."""
    from .interactions import ALL_INTERACTIONS
    from .paper import paper_table

    floor = chance_mean(chance or {})
    width = 0.8 / len(setups)
    cmap = plt.get_cmap("tab10")
    for n, setup in enumerate(setups):
        tables = seed_tables(results, block, setup)
        paper = paper_table(block, setup)
        xs = np.arange(len(cells)) + (n - (len(setups) - 1) / 2) * width
        for x, (r, c) in zip(xs, cells):
            if tables is not None:
                ax.bar(x, 100 * tables[:, r, c].mean(), width * 0.9, color=cmap(n), alpha=0.75, label=SETUP_TITLES[setup] if (r, c) == cells[0] else None)
                ax.plot(np.full(len(tables), x), 100 * tables[:, r, c], "o", ms=3.5, color="k", alpha=0.7)
            if paper is not None:
                ax.plot([x - width / 2, x + width / 2], [100 * paper[r, c]] * 2, color="k", lw=2.5, label="paper" if (n, r, c) == (0, *cells[0]) else None)
            if floor is not None:
                ax.plot([x - width / 2, x + width / 2], [100 * floor[r, c]] * 2, color="0.55", lw=2, label="chance" if (n, r, c) == (0, *cells[0]) else None)
    labels = [ALL_INTERACTIONS[6 * r + c].label for r, c in cells]
    ax.set_xticks(range(len(cells)), labels, rotation=20 if len(cells) > 3 else 0, ha="right" if len(cells) > 3 else "center")
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 122)
    ax.set_yticks(range(0, 101, 20))
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7.5, ncol=5, loc="upper center", columnspacing=1.0, handlelength=1.5)
    return ax


def plot_bearing_error_table(ax, error_deg, trained=None, title: str = "", tolerance_deg: float = 6.0):
    """Median |final bearing - asked bearing| of the orientto cells (rows -30..+30), in degrees, on a
    log colour scale; cells beyond the test's tolerance are printed in bold."""
    from matplotlib.colors import LogNorm

    err = np.asarray(error_deg, dtype=float)[1:]
    ax.imshow(np.clip(err, 0.3, 100), cmap="viridis_r", norm=LogNorm(0.3, 100))
    for r in range(5):
        for c in range(6):
            v = err[r, c]
            ax.text(c, r, "–" if np.isnan(v) else f"{v:.1f}", ha="center", va="center", fontsize=8.5,
                    color="white" if not np.isnan(v) and v > 10 else "black", fontweight="bold" if v > tolerance_deg else "normal")
            if trained is not None and trained[r + 1, c]:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, edgecolor="black", lw=2.5))
    ax.set_xticks(range(6), COLOURS, rotation=45, ha="right")
    ax.set_yticks(range(5), ROW_NAMES[1:])
    ax.set_title(title)
    return ax


def plot_error_against_success(ax, error_deg, success, trained=None, tolerance_deg: float = 6.0):
    """Scatter of the orientto cells: median final bearing error against success, trained cells
    filled, untrained open; the test's tolerance as a vertical line."""
    err, suc = np.asarray(error_deg, dtype=float)[1:].ravel(), 100 * np.asarray(success, dtype=float)[1:].ravel()
    tr = np.zeros_like(err, bool) if trained is None else np.asarray(trained)[1:].ravel()
    ax.plot(err[~tr], suc[~tr], "o", mfc="none", color="tab:blue", label="untrained")
    ax.plot(err[tr], suc[tr], "o", color="tab:blue", label="trained")
    ax.axvline(tolerance_deg, color="crimson", ls="--", label=f"tolerance {tolerance_deg:.0f}°")
    ax.set_xscale("log")
    ticks = [t for t in (0.3, 1, 3, 10, 30, 100) if np.nanmin(err) / 2 <= t <= max(2 * np.nanmax(err), 10)]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("median |final bearing error| [°]")
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def block_summary(results: dict, chance: dict | None = None, margin: float = CHANCE_MARGIN) -> list[dict]:
    """One row per (block, setup) with results: seeds, mean of the trained cells, mean and lowest of
    the untrained ones, share of untrained cells above chance, and the paper's untrained mean."""
    from .interactions import trained_mask
    from .paper import paper_table

    floor = chance_mean(chance or {})
    rows = []
    for block in ("1", "2", "3", "4"):
        for setup in SETUP_TITLES:
            tables = seed_tables(results, block, setup)
            if tables is None:
                continue
            mean, mask, paper = tables.mean(0), trained_mask(block), paper_table(block, setup)
            weak = above_chance(mean, floor, margin)
            rows.append({"block": block, "setup": setup, "seeds": len(tables), "trained": float(mean[mask].mean()),
                         "untrained": float(mean[~mask].mean()), "untrained_min": float(mean[~mask].min()),
                         "above_chance": None if weak is None else float(weak[~mask].mean()),
                         "paper_untrained": None if paper is None else float(paper[~mask].mean())})
    return rows


def plot_block_summary(ax, rows: list[dict]):
    """Bars: mean success of the untrained cells per block and setup (ours), the paper's as ticks."""
    cmap = plt.get_cmap("tab10")
    setups = list(SETUP_TITLES)
    width = 0.8 / len(setups)
    seen = set()
    for row in rows:
        n = setups.index(row["setup"])
        x = int(row["block"]) - 1 + (n - 1) * width
        ax.bar(x, 100 * row["untrained"], width * 0.9, color=cmap(n), alpha=0.8, label=None if row["setup"] in seen else SETUP_TITLES[row["setup"]])
        seen.add(row["setup"])
        if row["paper_untrained"] is not None:
            ax.plot([x - width / 2, x + width / 2], [100 * row["paper_untrained"]] * 2, color="k", lw=2.5, label=None if "paper" in seen else "paper")
            seen.add("paper")
    ax.set_xticks(range(4), [f"Block {b}" for b in "1234"])
    ax.set_ylabel("mean success of the untrained cells (%)")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return ax


# --- network dissection (Figs. 9-20) ---
# Figures of snnpb.analysis: behaviour maps, concept space, sC fits, VR codes. Each takes the data
# an analysis function returned and draws into the Axes it is given.

OFFSET_MARKERS = {-30: "v", -18: "<", 0: "o", 18: ">", 30: "^", None: "s"}  # orientto offsets; None = moveto


def _colour_of_label(label: str):
    from .interactions import HUES_DEG, as_interaction

    return object_colour(np.radians(HUES_DEG[as_interaction(label).colour]))


def plot_behaviour_map(ax, bm, wheel: int = 1, extrapolation=None, title: str | None = None):
    """Fig. 9: wheel speed against direction, one line per distance; network solid, teacher dashed.
    bm: analysis.BehaviourMap; wheel 1 = vR; extrapolation: (directions_deg, v) drawn dotted."""
    cmap = plt.get_cmap("viridis")
    n = len(bm.distances)
    for k, r in enumerate(bm.distances):
        col = cmap(k / max(n - 1, 1))
        ax.plot(bm.directions_deg, bm.network[:, k, wheel], color=col, lw=1.8, label=f"{r:.0f} cm")
        ax.plot(bm.directions_deg, bm.teacher[:, k, wheel], color=col, lw=1, ls="--")
    if extrapolation is not None:
        ax.plot(*extrapolation, color="crimson", ls=":", lw=2, label="extrapolation (r = 35)")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.axvline(0, color="0.6", lw=0.5)
    ax.set_xlabel("target direction [deg] (+ = left)")
    ax.set_ylabel("vR [cm/step]" if wheel == 1 else "vL [cm/step]")
    ax.set_title(bm.label if title is None else title)
    ax.legend(fontsize=7, title="solid: network, dashed: teacher", title_fontsize=7)
    return ax


def plot_hue_direction_map(ax, speeds, hues_deg, directions_deg, title: str = "", wheel: int = 1, target_hue=None, vmax: float = 0.6):
    """Fig. 10: wheel speed (colour) over object hue (x) and direction (y). speeds (n_hue, n_dir, 2)."""
    im = ax.imshow(speeds[..., wheel].T, origin="lower", aspect="auto", cmap="RdBu_r", vmin=-vmax, vmax=vmax,
                   extent=[hues_deg[0], hues_deg[-1], directions_deg[0], directions_deg[-1]])
    if target_hue is not None:
        ax.axvline(target_hue, color="k", ls="--", lw=1)
    ax.set_xlabel("object hue [deg]")
    ax.set_ylabel("object direction [deg]")
    ax.set_title(title)
    return im


def plot_offset_maps(ax, maps: dict, directions_deg, trained=(), wheel: int = 1):
    """Fig. 11: vR against direction for each offset; network solid, Eq. (5) dashed; untrained offsets thin."""
    cmap = plt.get_cmap("coolwarm")
    for k, (off, (net_v, teach_v)) in enumerate(sorted(maps.items())):
        col = cmap(k / max(len(maps) - 1, 1))
        ax.plot(directions_deg, net_v[:, wheel], color=col, lw=2 if off in trained else 1.2,
                label=f"{off:+d}" + (" (trained)" if off in trained else ""))
        ax.plot(directions_deg, teach_v[:, wheel], color=col, lw=1, ls="--")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel("target direction [deg]")
    ax.set_ylabel("vR [cm/step]")
    ax.legend(fontsize=7, title="offset [deg]", title_fontsize=7)
    return ax


def plot_concept_pca(ax, scores, labels, dims=(0, 1), annotate: bool = False, title: str = ""):
    """Figs. 12-13: concept vectors on two principal axes; colour = target, marker = offset (square = moveto)."""
    from .interactions import as_interaction

    for lab, s in zip(labels, scores):
        it = as_interaction(lab)
        ax.scatter(s[dims[0]], s[dims[1]], color=_colour_of_label(lab), marker=OFFSET_MARKERS[it.offset_deg],
                   edgecolor="k", linewidth=0.5, s=55, zorder=3)
        if annotate:
            ax.annotate(lab.replace("orientto-", "").replace("moveto-", "m-"), (s[dims[0]], s[dims[1]]), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel(f"PC{dims[0] + 1}")
    ax.set_ylabel(f"PC{dims[1] + 1}")
    ax.set_title(title)
    return ax


def concept_pca_legend(ax, with_moveto: bool = True):
    """Marker legend for plot_concept_pca."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker=m, ls="", color="0.5", markeredgecolor="k", label=("moveto" if o is None else f"{o:+d}"))
               for o, m in OFFSET_MARKERS.items() if with_moveto or o is not None]
    ax.legend(handles=handles, fontsize=7, title="offset", title_fontsize=7, loc="best")


def plot_explained_variance(ax, ratios: dict):
    """Explained-variance ratio per component, one bar group per set {name: ratios}."""
    width = 0.8 / len(ratios)
    for k, (name, r) in enumerate(ratios.items()):
        x = np.arange(1, len(r) + 1) + (k - (len(ratios) - 1) / 2) * width
        ax.bar(x, r, width=width, label=name)
    ax.set_xlabel("principal component")
    ax.set_ylabel("explained variance ratio")
    ax.legend(fontsize=8)
    return ax


def plot_sc_parameters(axes, fits, roles=None, wheel: int = 1):
    """Fig. 14: amplitude a, phase b [deg] and offset c of every VR node (bias unit left out) for the
    five orientto offsets and moveto; moveto's c is drawn for both wheels. axes: three Axes."""
    from .analysis.weights import GROUPS

    n_vr = fits.a.shape[-1] - 1
    nodes = np.arange(n_vr)
    cmap = plt.get_cmap("coolwarm")
    for g, name in enumerate(GROUPS):
        col = "k" if name == "moveto" else cmap(g / 4)
        kw = dict(color=col, marker="o" if name != "moveto" else "s", ms=4, lw=1, label=name)
        axes[0].plot(nodes, fits.a[g, wheel, 1:], **kw)
        axes[1].plot(nodes, np.degrees(fits.b[g, wheel, 1:]), **kw)
        axes[2].plot(nodes, fits.c[g, wheel, 1:], **kw)
    axes[2].plot(nodes, fits.c[-1, 1 - wheel, 1:], color="k", marker="s", ms=4, lw=1, ls=":", label="moveto, other wheel")
    for ax, name in zip(axes, ("amplitude a", "phase b [deg]", "function offset c")):
        ax.set_ylabel(name)
        ax.set_xticks(nodes)
        ax.axhline(0, color="0.7", lw=0.5)
    axes[-1].set_xlabel("VR node")
    if roles is not None:
        for k in roles.target:
            for ax in axes[:2]:
                ax.axvspan(k - 0.4, k + 0.4, color="gold", alpha=0.25, lw=0)
        for k in roles.offset:
            axes[2].axvspan(k - 0.4, k + 0.4, color="lightgreen", alpha=0.35, lw=0)
        labels = [f"{k}\n{'m' if k in roles.moveto else ''}" for k in nodes]
        axes[-1].set_xticklabels(labels)
    axes[0].legend(fontsize=7, ncol=3)
    return axes


def plot_sc_over_hue(ax, fits, node: int, wheel: int = 1):
    """Fig. 15(a): sC_{wheel, node} over the six target hues, with the fitted sinusoids."""
    from .analysis.weights import GROUPS, sinusoid

    j = node + 1  # column 0 is the bias unit
    psi = np.linspace(0, 360, 181)
    cmap = plt.get_cmap("coolwarm")
    order = np.argsort(fits.hues_deg)
    for g, name in enumerate(GROUPS):
        col = "k" if name == "moveto" else cmap(g / 4)
        ax.scatter(fits.hues_deg[order], fits.sc[g, order, wheel, j], color=col, s=14, zorder=3)
        ax.plot(psi, sinusoid(np.radians(psi), fits.a[g, wheel, j], fits.b[g, wheel, j], fits.c[g, wheel, j]),
                color=col, lw=1, label=f"{name} (R {fits.r[g, wheel, j]:.2f})")
    ax.set_xlabel("target hue [deg]")
    ax.set_ylabel(f"sC[{'R' if wheel == 1 else 'L'}, node {node}]")
    ax.set_title(f"VR node {node}")
    ax.legend(fontsize=6)
    return ax


def plot_offset_lines(ax, fits, nodes, wheel: int = 1):
    """Fig. 16(a): the fitted function offset c against phi, with the line c = A phi + B."""
    from .interactions import OFFSETS_DEG

    phi = np.array(OFFSETS_DEG, float)
    for k in nodes:
        line = ax.plot(phi, fits.c[: len(phi), wheel, k + 1], "o", ms=5)[0]
        ax.plot(phi, fits.A[wheel, k + 1] * phi + fits.B[wheel, k + 1], color=line.get_color(),
                label=f"node {k}: A = {fits.A[wheel, k + 1]:+.4f}/deg")
    ax.set_xlabel("offset phi [deg]")
    ax.set_ylabel("function offset c")
    ax.legend(fontsize=7)
    return ax


def plot_vr_hue_direction(axes, activity, hues_deg, directions_deg, nodes=None):
    """Fig. 20: VR activity (colour, -1..1) over hue (x) and direction (y), one panel per node.
    activity (n_hue, n_dir, N_VR); axes: a flat sequence of Axes, one per node."""
    nodes = range(activity.shape[-1]) if nodes is None else nodes
    im = None
    for ax, k in zip(axes, nodes):
        im = ax.imshow(activity[..., k].T, origin="lower", aspect="auto", cmap="RdBu_r", vmin=-1, vmax=1,
                       extent=[hues_deg[0], hues_deg[-1], directions_deg[0], directions_deg[-1]])
        ax.set_title(f"VR node {k}", fontsize=9)
        ax.tick_params(labelsize=7)
    return im


def plot_distance_profiles(ax, coding, nodes, hue_index=None):
    """Figs. 17-18: VR activity against distance (object ahead); thick: mean over directions and hues,
    thin: each hue straight ahead. coding: analysis.DistanceCoding."""
    mid = coding.profiles.shape[1] // 2  # the middle direction (0 deg for the default directions)
    for k in nodes:
        line = ax.plot(coding.distances, coding.mean_profile[:, k], lw=2.2, label=f"node {k} (share {coding.share[k]:.2f})")[0]
        hues = range(coding.profiles.shape[2]) if hue_index is None else [hue_index]
        for h in hues:
            ax.plot(coding.distances, coding.profiles[:, mid, h, k], color=line.get_color(), lw=0.5, alpha=0.6)
    ax.axvline(35, color="0.5", ls=":", lw=1)
    ax.set_xlabel("object distance [cm]")
    ax.set_ylabel("VR activity")
    ax.legend(fontsize=7)
    return ax


def plot_learning_curves(ax, curves: dict, scale: str = "log"):
    """Several Algorithm 1 learning curves on one axes. curves: {label: [curve, ...]}, each curve
    the dict of a checkpoint ('iteration', 'error'); one colour per label, one line per curve."""
    cmap = plt.get_cmap("tab10")
    for n, (label, group) in enumerate(curves.items()):
        colour = next((cmap(k) for k, t in enumerate(SETUP_TITLES.values()) if t in label), cmap(n))
        for k, curve in enumerate(group):
            ax.plot(np.asarray(curve["iteration"]), np.asarray(curve["error"]), color=colour, lw=1.2, alpha=0.85, label=label if k == 0 else None)
    ax.set_yscale(scale)
    ax.set_xlabel("learning iteration T")
    ax.set_ylabel("error E (mean over samples)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_variant_findings(ax, rows: list[dict], block, metrics: list[str], paper: dict, title: str = "", labels: dict | None = None):
    """The "what it takes" grid for one block: one line per variant (rows of
    sensitivity.grid_rows), for each metric the mean over seeds (marker) and the min-max over
    seeds (bar); the paper's value of each metric as a dashed vertical line. Percent."""
    markers, cmap = ("o", "s", "^"), plt.get_cmap("tab10")
    names = [r["variant"] for r in rows]
    for m, metric in enumerate(metrics):
        colour = cmap(m)
        for y, row in enumerate(rows):
            f = row.get(f"block{block}")
            if f is None:
                continue
            if f["diverged"] == f["seeds"]:
                ax.text(50, y, "diverged", ha="center", va="center", fontsize=7, color="0.4")
                continue
            mean, lo, hi = f[metric]
            dy = (m - (len(metrics) - 1) / 2) * 0.22
            ax.plot([lo, hi], [y + dy, y + dy], color=colour, lw=1.5, alpha=0.7)
            ax.plot(mean, y + dy, marker=markers[m % 3], color=colour, ms=5, ls="none", label=(labels or {}).get(metric, metric) if y == 0 else None)
        ax.axvline(paper[metric], color=colour, ls="--", lw=1)
    ax.set_yticks(range(len(rows)), names, fontsize=8)
    ax.invert_yaxis()
    ax.axhspan(-0.5, 0.5, color="0.92", zorder=0)  # the shipped settings, first row
    ax.set_xlim(-3, 103)
    ax.set_xlabel("success [%] (marker: mean over seeds; bar: min-max; dashed: paper)", fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return ax


# --- the widgets of snnpb.widgets (book chapter 12) ---


def plot_nearest_concepts(ax, labels, distances, title: str = "nearest interaction concepts"):
    """Horizontal bars of the PB-space distance from a vector to the recognised concept vectors
    `labels` (nearest first, drawn on top); bar colour = target colour, hatched = moveto."""
    from .interactions import as_interaction

    n = len(labels)
    for k, (lab, d) in enumerate(zip(labels, distances)):
        ax.barh(n - 1 - k, d, color=_colour_of_label(lab), edgecolor="k", lw=0.5,
                hatch="//" if as_interaction(lab).is_moveto else None)
        ax.text(d, n - 1 - k, f" {d:.2f}", va="center", fontsize=7)
    ax.set_yticks(range(n), list(labels)[::-1], fontsize=8)
    ax.set_xlim(0, 1.25 * max(max(distances, default=0.0), 1e-9))
    ax.set_xlabel("distance in PB space")
    ax.set_title(title, fontsize=9)
    return ax


def plot_trails(ax, trails, labels=None, colours=None, styles=None, start: bool = True, heading_ray: float = 0.0):
    """Several robot paths on one Axes, each (T+1, 2 or 3) x, y [cm] (and heading [rad]), ending
    in a dot; with heading_ray > 0 a ray of that length [cm] shows each final heading (robots
    that only turn leave no trail). start=True marks the start pose with a dashed circle."""
    cmap = plt.get_cmap("tab10")
    for n, trail in enumerate(trails):
        trail = np.asarray(trail)
        colour = cmap(n % 10) if colours is None else colours[n]
        ls = "-" if styles is None else styles[n]
        ax.plot(trail[:, 0], trail[:, 1], color=colour, lw=1.5, ls=ls, label=None if labels is None else labels[n], zorder=6)
        ax.plot(*trail[-1, :2], "o", color=colour, ms=3.5, zorder=6)
        if heading_ray > 0 and trail.shape[1] >= 3:
            x, y, h = trail[-1, :3]
            ax.plot([x, x + heading_ray * np.cos(h)], [y, y + heading_ray * np.sin(h)], color=colour, lw=1.5, ls=ls, zorder=6)
    if start:
        ax.add_patch(Circle((0, 0), WorldConfig().robot_radius, facecolor="none", edgecolor="k", ls="--", zorder=2))
    if labels is not None:
        ax.legend(fontsize=7, loc="lower right")
    return ax


# ---------------------------------------------------------------------------------------------
# Why second order (book/13): the sNNPB beside the first-order baselines (snnpb.baselines)

MODEL_TITLES = {"snnpb": "sNNPB (second order)", "nnpb": "NNPB (first order)", "rnnpb": "RNNPB (first order, recurrent)"}


def plot_model_tables(block, results_by_model: dict, chance: dict | None = None, setup: str = "hue-linear",
                      margin: float = CHANCE_MARGIN, titles: dict | None = None):
    """One mean table per model for a block, side by side (pale: not more than `margin` above
    the still robot). results_by_model: {model: reproduction.load_results(model=...)}."""
    titles = titles or MODEL_TITLES
    fig, axes = plt.subplots(1, len(results_by_model), figsize=(5.2 * len(results_by_model), 4.6), layout="constrained")
    for ax, (model, results) in zip(np.atleast_1d(axes), results_by_model.items()):
        tables = seed_tables(results, block, setup)
        title = f"{titles.get(model, model)}" + ("" if tables is None else f", {len(tables)} seeds (%)")
        plot_mean_table(ax, block, setup, results, chance, margin, title=title)
    fig.suptitle(f"Block {block}, {SETUP_TITLES[setup]}: success per cell, trained cells framed")
    return fig


def plot_group_intervals(ax, rows: list[dict], chance: float | None = None, title: str = ""):
    """Mean success of a group of cells per model (bars), each network (dots, with its 95% Wilson
    interval over scenes) and the 95% t-interval of the mean over networks (black bar).
    rows: [{"label": str, "summary": intervals.GroupSummary}]."""
    for x, row in enumerate(rows):
        s = row["summary"]
        ax.bar(x, 100 * s.mean, color="0.8", width=0.6)
        if np.isfinite(s.seed_lo):
            ax.errorbar(x, 100 * s.mean, yerr=[[100 * (s.mean - s.seed_lo)], [100 * (s.seed_hi - s.mean)]], color="k", capsize=6, lw=2)
        offsets = np.linspace(-0.15, 0.15, len(s.per_network)) if len(s.per_network) > 1 else [0.0]
        for dx, v, lo, hi in zip(offsets, s.per_network, s.scene_lo, s.scene_hi):
            ax.errorbar(x + dx, 100 * v, yerr=[[100 * (v - lo)], [100 * (hi - v)]], fmt="o", color="tab:blue", ms=4, capsize=2, lw=1)
    if chance is not None:
        ax.axhline(100 * chance, color="0.4", ls=":", lw=1.2, label=f"robot that never moves ({100 * chance:.0f}%)")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xticks(range(len(rows)), [r["label"] for r in rows], fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success (%)")
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return ax
