"""Figures and tables of the Exploring part (chapters 12-15): the "what it takes" grid (as a
figure and as a table), the success tables of the three kinds of network side by side, the
nearest interaction concepts of a vector, and robot trails in a scene.

Tables for the page are Markdown (`grid_table`, on `figures_tables.markdown_table`): the book
renders them as tables that fit the column, where padded `print` output would run off it.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from ..world import WorldConfig
from .figures_world import label_colour


def grid_table(rows: list[dict], columns=None):
    """The "what it takes" grid (sensitivity.grid_rows) as a Markdown table: per variant and
    column the mean over seeds [%] and, in brackets, the lowest and highest seed; "-" where a
    variant has not run, "diverged" where every seed diverged; the paper's values last."""
    from ..sensitivity import GRID_COLUMNS, paper_findings
    from .figures_tables import markdown_table

    columns = GRID_COLUMNS if columns is None else columns

    def cell(f, metric):
        if f is None:
            return "-"
        if f["diverged"] == f["seeds"]:
            return "diverged"
        mean, lo, hi = f[metric]
        return f"{mean:.0f} ({lo:.0f}-{hi:.0f})"

    body = [[r["variant"]] + [cell(r[f"block{b}"], m) for b, m, _ in columns] for r in rows]
    body.append(["**paper**"] + [f"{paper_findings(b)[m]:.0f}" for b, m, _ in columns])
    header = ["variant"] + [h.replace("+-", "±") for _, _, h in columns]
    return markdown_table(header, body)


def plot_model_grid(
    block, results_by_model: dict, chance: dict | None = None, setup: str = "hue-linear", width: float = 6.8
):
    """The mean success tables of up to three kinds of network for one block, on a 2 x 2 grid at
    the book's column width, with the paper's table (of the sNNPB) in the last panel; pale
    cells: not more than 5 points above the robot that never moves. results_by_model:
    {model: reproduction.load_results(model=...)}. Returns the figure."""
    from ..reproduction import seed_tables
    from .figures_tables import plot_mean_table, plot_paper_table

    short = {"snnpb": "sNNPB", "nnpb": "NNPB", "rnnpb": "RNNPB"}
    fig, axes = plt.subplots(2, 2, figsize=(width, width * 1.02), layout="constrained")
    for ax, (model, results) in zip(axes.flat, results_by_model.items()):
        tables = seed_tables(results, block, setup)
        title = short.get(model, model) + ("" if tables is None else f", {len(tables)} seeds (%)")
        plot_mean_table(ax, block, setup, results, chance, title=title)
    plot_paper_table(axes.flat[len(results_by_model)], block, setup, title="sNNPB, paper (%)")
    for ax in axes.flat[len(results_by_model) + 1 :]:
        ax.set_visible(False)
    return fig


def plot_column_profiles(ax, columns: dict, title: str = "", offsets=None):
    """One column of success tables against the orientto offset: {label: (5,) percent at the
    offsets -30 ... +30}, one line each (e.g. orientto-blue in two blocks and the paper)."""
    from ..interactions import OFFSETS_DEG

    offsets = OFFSETS_DEG if offsets is None else offsets
    for (label, values), marker in zip(columns.items(), "os^vD"):
        ax.plot(offsets, values, marker=marker, lw=1.5, label=label)
    ax.set_xticks(offsets)
    ax.set_xlabel("offset [deg]")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="lower center")
    return ax


def plot_variant_findings(
    ax,
    rows: list[dict],
    block,
    metrics: list[str],
    paper: dict,
    title: str = "",
    labels: dict | None = None,
    xlabel: str = "success [%] (marker: mean over seeds; bar: min-max; dashed: paper)",
    legend_room: float = 0.0,
):
    """The "what it takes" grid for one block: one line per variant (rows of
    sensitivity.grid_rows), for each metric the mean over seeds (marker) and the min-max over
    seeds (bar); the paper's value of each metric as a dashed vertical line. Percent.
    legend_room > 0 leaves that many rows of space under the last variant for the legend (in
    one line), so that it covers no variant."""
    markers, cmap = ("o", "s", "^"), plt.get_cmap("tab10")
    names = [r["variant"] for r in rows]
    for m, metric in enumerate(metrics):
        colour = cmap(m)
        for y, row in enumerate(rows):
            f = row.get(f"block{block}")
            if f is None:
                continue
            if f["diverged"] == f["seeds"]:
                ax.text(50, y, "diverged", ha="center", va="center", fontsize=9, color="0.4")
                continue
            mean, lo, hi = f[metric]
            dy = (m - (len(metrics) - 1) / 2) * 0.22
            ax.plot([lo, hi], [y + dy, y + dy], color=colour, lw=1.5, alpha=0.7)
            ax.plot(
                mean,
                y + dy,
                marker=markers[m % 3],
                color=colour,
                ms=5,
                ls="none",
                label=(labels or {}).get(metric, metric) if y == 0 else None,
            )
        ax.axvline(paper[metric], color=colour, ls="--", lw=1)
    ax.set_yticks(range(len(rows)), names, fontsize=9)
    ax.invert_yaxis()
    if legend_room:
        ax.set_ylim(len(rows) - 0.5 + legend_room, -0.5)
    ax.axhspan(-0.5, 0.5, color="0.92", zorder=0)  # the shipped settings, first row
    ax.set_xlim(-3, 103)
    ax.set_xlabel(xlabel, fontsize=9)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=9, loc="lower right", ncol=len(metrics) if legend_room else 1)
    return ax


def plot_nearest_concepts(ax, labels, distances, title: str = "nearest interaction concepts"):
    """Horizontal bars of the PB-space distance from a vector to the recognised concept vectors
    `labels` (nearest first, drawn on top); bar colour = target colour, hatched = moveto."""
    from ..interactions import as_interaction

    n = len(labels)
    for k, (lab, d) in enumerate(zip(labels, distances)):
        ax.barh(
            n - 1 - k,
            d,
            color=label_colour(lab),
            edgecolor="k",
            lw=0.5,
            hatch="//" if as_interaction(lab).is_moveto else None,
        )
        ax.text(d, n - 1 - k, f" {d:.2f}", va="center", fontsize=8)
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
        ax.plot(
            trail[:, 0], trail[:, 1], color=colour, lw=1.5, ls=ls, label=None if labels is None else labels[n], zorder=6
        )
        ax.plot(*trail[-1, :2], "o", color=colour, ms=3.5, zorder=6)
        if heading_ray > 0 and trail.shape[1] >= 3:
            x, y, h = trail[-1, :3]
            ax.plot(
                [x, x + heading_ray * np.cos(h)],
                [y, y + heading_ray * np.sin(h)],
                color=colour,
                lw=1.5,
                ls=ls,
                zorder=6,
            )
    if start:
        ax.add_patch(Circle((0, 0), WorldConfig().robot_radius, facecolor="none", edgecolor="k", ls="--", zorder=2))
    if labels is not None:
        ax.legend(fontsize=8, loc="lower right")
    return ax


# ---------------------------------------------------------------------------------------------
# The "what it takes" pages (chapter 15): one block's question per page


def variant_names_table(names):
    """Markdown table of the variants a page uses: each name and what it changes from the
    shipped settings (`sensitivity.Variant.description`), so a page names its variants itself."""
    from ..sensitivity import SHIPPED, variant
    from .figures_tables import markdown_table

    rows = [[f"`{n}`", (SHIPPED if n == SHIPPED.name else variant(n)).description] for n in names]
    return markdown_table(["variant", "what it changes"], rows, align="ll")


def variant_finding(name: str, block, metric: str) -> float:
    """The mean over seeds [%] of one finding (`sensitivity.variant_findings`) of one variant."""
    from ..sensitivity import variant_findings

    return variant_findings(name, block)[metric][0]


def variants_run(rows: list[dict], block) -> list[dict]:
    """The grid rows (`sensitivity.grid_rows`) of the variants with at least one seed of `block`
    that did not diverge."""
    key = f"block{block}"
    return [r for r in rows if r[key] and r[key]["diverged"] < r[key]["seeds"]]


def plot_variant_tables(block, names, titles, width: float = 6.8):
    """The mean success tables of three variants of a block and the paper's, on a 2 x 2 grid."""
    from ..interactions import trained_mask
    from ..paper import paper_table
    from ..sensitivity import variant_mean
    from .figures_tables import plot_success_table

    fig, axes = plt.subplots(2, 2, figsize=(width, 6.9), layout="constrained")
    for ax, name, title in zip(axes.flat, names, titles):
        plot_success_table(ax, variant_mean(name, block), trained_mask(block), title)
    plot_success_table(axes[1, 1], paper_table(block, "hue-linear"), trained_mask(block), "paper (%)")
    return fig
