"""Figures of the success tables: the 6 x 6 table, ours against the paper's and chance, the
spread over seeds, transfer profiles, cells by setup, bearing errors, the block summary, learning
curves, and the sNNPB beside the first-order baselines (chapters 3-7 and 13).

`results` is `reproduction.load_results()`: {(block, setup): {seed: (6, 6) success}};
`chance` is `reproduction.load_chance()`: {seed: (6, 6) success of a robot that never moves}.
A (block, setup) not yet in `results` is drawn as an empty panel saying so.

Length: about 510 lines of figure functions of one kind (success tables and what is read off them), shared by chapters 3-7 and 13-15; one theme, so one module.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from ..analysis.locality import hue_distance_deg
from ..interactions import COLOURS, ROW_NAMES
from ..reproduction import chance_mean, mean_table, seed_tables

SETUP_TITLES = {"hue-linear": "hue + linear", "rgb-linear": "RGB + linear", "hue-gaussian": "hue + Gaussian"}
CHANCE_MARGIN = 0.05  # "above chance": the mean beats the still robot's mean by more than 5 points


def plot_success_table(
    ax, success: np.ndarray, trained: np.ndarray | None = None, title: str = "", cmap: str = "viridis"
):
    """A 6 x 6 success table as in Figs. 5-8: percent in each cell, trained cells framed."""
    pct = 100 * np.asarray(success, dtype=float)
    return _table_heatmap(ax, pct, 0, 100, cmap, "{:.0f}", lambda v: v < 60, trained, title)


def _table_heatmap(ax, values, vmin, vmax, cmap, fmt, dark, trained, title: str):
    """A 6 x 6 heatmap with a number in every cell (fmt: a format string or a function of the
    value; white where dark(v)), trained cells framed."""
    ax.imshow(values, vmin=vmin, vmax=vmax, cmap=cmap)
    for r in range(6):
        for c in range(6):
            v = values[r, c]
            text = "–" if np.isnan(v) else fmt(v) if callable(fmt) else fmt.format(v)
            ax.text(
                c,
                r,
                text,
                ha="center",
                va="center",
                fontsize=9,
                color="white" if not np.isnan(v) and dark(v) else "black",
            )
            if trained is not None and trained[r, c]:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, edgecolor="black", lw=2.5))
    ax.set_xticks(range(6), COLOURS, rotation=45, ha="right")
    ax.set_yticks(range(6), ROW_NAMES)
    ax.set_title(title)
    return ax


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
    return _table_heatmap(ax, pts, -limit, limit, "RdBu", signed_points, lambda v: abs(v) > 0.6 * limit, trained, title)


def signed_points(v: float) -> str:
    """A difference in points as a table shows it: +3, -12, and 0 (never "-0" or "+0")."""
    return "0" if round(v) == 0 else f"{v:+.0f}"


def plot_mean_table(
    ax,
    block,
    setup: str,
    results: dict,
    chance: dict | None = None,
    margin: float = CHANCE_MARGIN,
    title: str | None = None,
):
    """Our mean table of one (block, setup), trained cells framed, cells not above chance washed out."""
    from ..interactions import trained_mask

    tables = seed_tables(results, block, setup)
    if title is None:
        title = (
            SETUP_TITLES[setup] if tables is None else f"{SETUP_TITLES[setup]}: ours, mean of {len(tables)} seeds (%)"
        )
    if tables is None:
        return _blank_panel(ax, f"Block {block}, {SETUP_TITLES[setup]}:\nnot yet trained", title)
    plot_success_table(ax, tables.mean(0), trained_mask(block), title)
    weak = above_chance(tables.mean(0), chance_mean(chance or {}), margin)
    if weak is not None:
        grey_out(ax, ~weak)
    return ax


def plot_paper_table(ax, block, setup: str, title: str | None = None):
    """The paper's table for one (block, setup), or a panel saying the paper shows none."""
    from ..interactions import trained_mask
    from ..paper import paper_table

    paper = paper_table(block, setup)
    title = f"{SETUP_TITLES[setup]}: paper (%)" if title is None else title
    if paper is None:
        return _blank_panel(ax, f"the paper shows no\n{SETUP_TITLES[setup]} table\nfor Block {block}", title)
    return plot_success_table(ax, paper, trained_mask(block), title)


def plot_block_comparison(
    block, setup: str, results: dict, chance: dict | None = None, margin: float = CHANCE_MARGIN, figsize=(6.8, 7.4)
):
    """One (block, setup) as in Figs. 5-8, in four panels: our mean table (pale: not more than
    `margin` above chance), the paper's, the chance floor, and ours minus the paper's; where the
    paper has no table for the setup, only ours and the chance floor, with a title that says so. The default
    size fits the book's column (about 6.9 in at 100 dpi) with every text at 9 pt or more."""
    from ..interactions import trained_mask
    from ..paper import paper_table

    ours, paper, floor = mean_table(results, block, setup), paper_table(block, setup), chance_mean(chance or {})
    if paper is None and ours is not None and floor is not None:
        # no paper table: two panels, and the title says what is missing (no empty panels)
        fig, axes = plt.subplots(1, 2, figsize=(figsize[0], figsize[1] / 2 + 0.5), layout="constrained")
        plot_mean_table(axes[0], block, setup, results, chance, margin, title="ours: mean over seeds (%)")
        plot_success_table(axes[1], floor, None, "chance: a still robot (%)")
        axes[1].set_yticklabels([])
        for ax in axes:
            ax.title.set_fontsize(10)
        fig.suptitle(
            f"Block {block}, {SETUP_TITLES[setup]}: framed cells trained; pale cells: not more\n"
            f"than {100 * margin:.0f} points above chance. The paper shows no table for this setup.",
            fontsize=10,
        )
        return fig
    fig, axes = plt.subplots(2, 2, figsize=figsize, layout="constrained")
    plot_mean_table(axes[0, 0], block, setup, results, chance, margin, title="ours: mean over seeds (%)")
    plot_paper_table(axes[0, 1], block, setup, title="paper (%)")
    if floor is None:
        _blank_panel(axes[1, 0], "chance tables not yet computed", "chance")
    else:
        plot_success_table(axes[1, 0], floor, None, "chance: a still robot (%)")
    if ours is None or paper is None:
        _blank_panel(axes[1, 1], "nothing to compare", "ours minus paper")
    else:
        plot_difference_table(axes[1, 1], ours - paper, trained_mask(block), "ours minus paper (points)")
    for ax in axes.ravel():
        ax.title.set_fontsize(10)
    pale = "" if floor is None else f"\npale cells: not more than {100 * margin:.0f} points above chance"
    fig.suptitle(f"Block {block}, {SETUP_TITLES[setup]}: framed cells trained{pale}", fontsize=11)
    return fig


def plot_seed_spread(block, setup: str, results: dict, ncols: int = 2, panel_size=(3.4, 3.5)):
    """Each seed's table and the range (max - min) over the seeds, cell by cell, in a grid of
    `ncols` columns (the default, two, fits the book's column with 9-pt numbers)."""
    from ..interactions import trained_mask

    tables = seed_tables(results, block, setup)
    if tables is None:
        fig, ax = plt.subplots(figsize=(4, 1.5))
        _blank_panel(ax, f"Block {block}, {SETUP_TITLES[setup]}: not yet trained")
        return fig
    seeds = sorted(results[(str(block), setup)])
    mask = trained_mask(block)
    panels = len(seeds) + 1
    ncols = max(1, min(ncols, panels))
    nrows = -(-panels // ncols)
    fig, grid = plt.subplots(
        nrows, ncols, figsize=(panel_size[0] * ncols, panel_size[1] * nrows + 0.3), layout="constrained", squeeze=False
    )
    axes = grid.ravel()
    for ax, seed, table in zip(axes, seeds, tables):
        plot_success_table(ax, table, mask, f"seed {seed} (%)")
    plot_success_table(axes[panels - 1], tables.max(0) - tables.min(0), mask, "range over seeds (points)", cmap="magma")
    for n, ax in enumerate(axes):
        if n >= panels:
            ax.set_visible(False)
            continue
        ax.title.set_fontsize(10)
        if n % ncols:
            ax.set_yticklabels([])
        if n + ncols < panels:
            ax.set_xticklabels([])
    fig.suptitle(f"Block {block}, {SETUP_TITLES[setup]}: the networks one by one", fontsize=11)
    return fig


def plot_setup_overview(
    block,
    results: dict,
    chance: dict | None = None,
    setups=tuple(SETUP_TITLES),
    margin: float = CHANCE_MARGIN,
    panel_size=(3.4, 3.3),
):
    """One block under every setup, one row per setup: our mean table (left) beside the paper's
    (right); two columns fit the book's column with 9-pt numbers."""
    fig, axes = plt.subplots(
        len(setups),
        2,
        figsize=(2 * panel_size[0], panel_size[1] * len(setups) + 0.4),
        layout="constrained",
        squeeze=False,
    )
    from ..paper import paper_table

    missing = []
    for n, setup in enumerate(setups):
        plot_mean_table(axes[n, 0], block, setup, results, chance, margin, title=f"{SETUP_TITLES[setup]}: ours")
        if paper_table(block, setup) is None:  # say so in the title instead of an empty panel
            axes[n, 1].set_visible(False)
            missing.append(SETUP_TITLES[setup])
        else:
            plot_paper_table(axes[n, 1], block, setup, title=f"{SETUP_TITLES[setup]}: paper")
    for ax in axes[:, 1]:
        ax.set_yticklabels([])
    for n in range(len(setups) - 1):  # x labels only under the last table of each column
        axes[n, 0].set_xticklabels([])
        if axes[n + 1, 1].get_visible():
            axes[n, 1].set_xticklabels([])
    for ax in axes.ravel():
        ax.title.set_fontsize(10)
    pale = "" if not chance else f"; pale: not more than {100 * margin:.0f} points above chance"
    none = f"\nthe paper shows no {' or '.join(missing)} table for this block" if missing else ""
    fig.suptitle(f"Block {block}: success (%) under the three setups\n(framed: trained{pale}){none}", fontsize=10)
    return fig


def transfer_profile(success, colour: str = "cyan", offset_deg: int = 0, exclude=None):
    """Success along the two lines of the table through orientto-`colour`+`offset_deg`: the cells of
    that offset's row grouped by hue distance from `colour`, and the cells of that colour's column
    grouped by offset distance from `offset_deg` (mean within a group); cells where `exclude` is True
    (e.g. the trained ones) are left out. Returns (by_hue, by_offset), {distance [deg]: success}."""
    from ..interactions import OFFSETS_DEG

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


def plot_transfer_profiles(
    axes, profiles: dict, chance_profile=None, colour: str = "cyan", offset_deg: int = 0, legend_below: bool = False
):
    """Two panels from `transfer_profile`: success against hue distance and against offset distance. profiles:
    {label: (by_hue, by_offset)} from `transfer_profile`; a label naming a setup ('hue + linear')
    takes that setup's colour, and one containing 'paper' is drawn dashed. legend_below: one legend
    under both panels (the figure needs layout="constrained"), else one in the right panel."""
    cmap = plt.get_cmap("tab10")
    for n, (label, (by_hue, by_offset)) in enumerate(profiles.items()):
        line_colour = next((cmap(k) for k, t in enumerate(SETUP_TITLES.values()) if t in label), cmap(n))
        style = (
            dict(ls="--", marker="s", mfc="none", color=line_colour)
            if "paper" in label
            else dict(ls="-", marker="o", color=line_colour)
        )
        axes[0].plot(list(by_hue), [100 * v for v in by_hue.values()], label=label, **style)
        axes[1].plot(list(by_offset), [100 * v for v in by_offset.values()], label=label, **style)
    if chance_profile is not None:
        axes[0].plot(
            list(chance_profile[0]), [100 * v for v in chance_profile[0].values()], color="0.5", ls=":", label="chance"
        )
        axes[1].plot(
            list(chance_profile[1]), [100 * v for v in chance_profile[1].values()], color="0.5", ls=":", label="chance"
        )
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
    handles, labels = axes[0].get_legend_handles_labels()
    if legend_below:
        axes[0].figure.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=9)
    else:
        axes[1].legend(fontsize=9)
    return axes


def plot_cells_by_setup(ax, block, cells, results: dict, chance: dict | None = None, setups=tuple(SETUP_TITLES)):
    """Bars: our mean success of some cells of one block per setup, one dot per seed, the paper's
    value as a black bar-wide tick, chance as a grey tick. cells: [(row, column), ...]."""
    from ..interactions import ALL_INTERACTIONS
    from ..paper import paper_table

    floor = chance_mean(chance or {})
    width = 0.8 / len(setups)
    cmap = plt.get_cmap("tab10")
    for n, setup in enumerate(setups):
        tables = seed_tables(results, block, setup)
        paper = paper_table(block, setup)
        xs = np.arange(len(cells)) + (n - (len(setups) - 1) / 2) * width
        for x, (r, c) in zip(xs, cells):
            if tables is not None:
                ax.bar(
                    x,
                    100 * tables[:, r, c].mean(),
                    width * 0.9,
                    color=cmap(n),
                    alpha=0.75,
                    label=SETUP_TITLES[setup] if (r, c) == cells[0] else None,
                )
                ax.plot(np.full(len(tables), x), 100 * tables[:, r, c], "o", ms=3.5, color="k", alpha=0.7)
            if paper is not None:
                ax.plot(
                    [x - width / 2, x + width / 2],
                    [100 * paper[r, c]] * 2,
                    color="k",
                    lw=2.5,
                    label="paper" if (n, r, c) == (0, *cells[0]) else None,
                )
            if floor is not None:
                ax.plot(
                    [x - width / 2, x + width / 2],
                    [100 * floor[r, c]] * 2,
                    color="0.55",
                    lw=2,
                    label="chance" if (n, r, c) == (0, *cells[0]) else None,
                )
    labels = [ALL_INTERACTIONS[6 * r + c].label for r, c in cells]
    ax.set_xticks(
        range(len(cells)), labels, rotation=20 if len(cells) > 3 else 0, ha="right" if len(cells) > 3 else "center"
    )
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 122)
    ax.set_yticks(range(0, 101, 20))
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=9, ncol=5, loc="upper center", columnspacing=1.0, handlelength=1.5)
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
            ax.text(
                c,
                r,
                "–" if np.isnan(v) else f"{v:.1f}",
                ha="center",
                va="center",
                fontsize=9,
                color="white" if not np.isnan(v) and v > 10 else "black",
                fontweight="bold" if v > tolerance_deg else "normal",
            )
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
    ax.legend(fontsize=9)
    return ax


def block_summary(results: dict, chance: dict | None = None, margin: float = CHANCE_MARGIN) -> list[dict]:
    """One row per (block, setup) with results: seeds, mean of the trained cells, mean and lowest of
    the untrained ones, share of untrained cells above chance, and the paper's untrained mean."""
    from ..interactions import trained_mask
    from ..paper import paper_table

    floor = chance_mean(chance or {})
    rows = []
    for block in ("1", "2", "3", "4"):
        for setup in SETUP_TITLES:
            tables = seed_tables(results, block, setup)
            if tables is None:
                continue
            mean, mask, paper = tables.mean(0), trained_mask(block), paper_table(block, setup)
            weak = above_chance(mean, floor, margin)
            rows.append(
                {
                    "block": block,
                    "setup": setup,
                    "seeds": len(tables),
                    "trained": float(mean[mask].mean()),
                    "untrained": float(mean[~mask].mean()),
                    "untrained_min": float(mean[~mask].min()),
                    "above_chance": None if weak is None else float(weak[~mask].mean()),
                    "paper_untrained": None if paper is None else float(paper[~mask].mean()),
                }
            )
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
        ax.bar(
            x,
            100 * row["untrained"],
            width * 0.9,
            color=cmap(n),
            alpha=0.8,
            label=None if row["setup"] in seen else SETUP_TITLES[row["setup"]],
        )
        seen.add(row["setup"])
        if row["paper_untrained"] is not None:
            ax.plot(
                [x - width / 2, x + width / 2],
                [100 * row["paper_untrained"]] * 2,
                color="k",
                lw=2.5,
                label=None if "paper" in seen else "paper",
            )
            seen.add("paper")
    ax.set_xticks(range(4), [f"Block {b}" for b in "1234"])
    ax.set_ylabel("mean success of the untrained cells (%)")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=9)
    return ax


def plot_learning_curves(ax, curves: dict, scale: str = "log"):
    """Several Algorithm 1 learning curves on one axes. curves: {label: [curve, ...]}, each curve
    the dict of a checkpoint ('iteration', 'error'); one colour per label, one line per curve."""
    cmap = plt.get_cmap("tab10")
    for n, (label, group) in enumerate(curves.items()):
        colour = next((cmap(k) for k, t in enumerate(SETUP_TITLES.values()) if t in label), cmap(n))
        for k, curve in enumerate(group):
            ax.plot(
                np.asarray(curve["iteration"]),
                np.asarray(curve["error"]),
                color=colour,
                lw=1.2,
                alpha=0.85,
                label=label if k == 0 else None,
            )
    ax.set_yscale(scale)
    ax.set_xlabel("learning iteration T")
    ax.set_ylabel("error E (mean over samples)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    return ax


MODEL_TITLES = {
    "snnpb": "sNNPB (second order)",
    "nnpb": "NNPB (first order)",
    "rnnpb": "RNNPB (first order, recurrent)",
}


def plot_model_tables(
    block,
    results_by_model: dict,
    chance: dict | None = None,
    setup: str = "hue-linear",
    margin: float = CHANCE_MARGIN,
    titles: dict | None = None,
):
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


def plot_group_intervals(ax, rows: list[dict], chance: float | None = None, title: str = "", fontsize: float = 8):
    """Mean success of a group of cells per model (bars), each network (dots, with its 95% Wilson
    interval over scenes) and the 95% t-interval of the mean over networks (black bar).
    rows: [{"label": str, "summary": intervals.GroupSummary}]."""
    for x, row in enumerate(rows):
        s = row["summary"]
        ax.bar(x, 100 * s.mean, color="0.8", width=0.6)
        if np.isfinite(s.seed_lo):
            ax.errorbar(
                x,
                100 * s.mean,
                yerr=[[100 * (s.mean - s.seed_lo)], [100 * (s.seed_hi - s.mean)]],
                color="k",
                capsize=6,
                lw=2,
            )
        offsets = np.linspace(-0.15, 0.15, len(s.per_network)) if len(s.per_network) > 1 else [0.0]
        for dx, v, lo, hi in zip(offsets, s.per_network, s.scene_lo, s.scene_hi):
            ax.errorbar(
                x + dx,
                100 * v,
                yerr=[[100 * (v - lo)], [100 * (hi - v)]],
                fmt="o",
                color="tab:blue",
                ms=4,
                capsize=2,
                lw=1,
            )
    if chance is not None:
        ax.axhline(100 * chance, color="0.4", ls=":", lw=1.2, label=f"robot that never moves ({100 * chance:.0f}%)")
        ax.legend(fontsize=fontsize, loc="upper right")
    ax.set_xticks(range(len(rows)), [r["label"] for r in rows], fontsize=fontsize)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success (%)")
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return ax


class MarkdownTable:
    """A table the notebook shows as a table (HTML in Jupyter, Colab and the book; Markdown as its
    plain text), not as padded `print` output. Make one with `markdown_table`; `str()` gives the
    Markdown text."""

    def __init__(self, text: str, header=(), rows=(), align: str = ""):
        self.text, self.header, self.rows, self.align = text, list(header), [list(r) for r in rows], align

    def _repr_markdown_(self) -> str:
        return self.text

    def _repr_html_(self) -> str:
        import html
        import re

        def cell(tag, value, a):
            text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", html.escape(str(value)))
            text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
            side = {"l": "left", "r": "right", "c": "center"}[a]
            return f'<{tag} style="text-align: {side}">{text}</{tag}>'

        head = "".join(cell("th", h, a) for h, a in zip(self.header, self.align))
        body = "".join(
            "<tr>" + "".join(cell("td", v, a) for v, a in zip(row, self.align)) + "</tr>" for row in self.rows
        )
        return f'<table class="snnpb-table"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'

    def __repr__(self) -> str:
        return self.text

    __str__ = __repr__


def markdown_table(header, rows, align: str | None = None) -> MarkdownTable:
    """A table from a header (column titles) and rows (cells, already formatted as the claim
    needs: the table shows exactly these strings; **bold** and `code` are kept). align: one letter per
    column, "l", "r" or "c" (default: the first column left, the others right). Shown as HTML
    where the notebook can (Jupyter, Colab, the book), as Markdown text elsewhere."""
    header = [str(h) for h in header]
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header):
        raise ValueError(f"align has {len(align)} letters for {len(header)} columns")
    rule = {"l": ":---", "r": "---:", "c": ":---:"}
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(rule[a] for a in align) + "|"]
    cells = []
    for row in rows:
        row = [str(c) for c in row]
        if len(row) != len(header):
            raise ValueError(f"a row has {len(row)} cells for {len(header)} columns: {row}")
        cells.append(row)
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
    return MarkdownTable("\n".join(lines), header, cells, align)
