"""Figures and tables of the ablation (chapter 13): the sNNPB against the first-order baselines on a
group of cells, with the noise of the scenes and of the networks.

The numbers come from the shipped result files (`reproduction.load_results`, one (6, 6) table per
network) and `snnpb.intervals`; this module only arranges and draws them.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import intervals
from ..baselines import MODELS
from ..interactions import trained_mask
from ..reproduction import group_summary, seed_tables
from .figures_tables import MODEL_TITLES, markdown_table, plot_group_intervals


def untrained_moveto_block3() -> np.ndarray:
    """(6, 6) bool: Block 3's test of recombination, moveto with the five colours other than blue."""
    mask = ~trained_mask("3")
    mask[1:] = False  # the moveto row only
    return mask


def untrained_orientto_block4() -> np.ndarray:
    """(6, 6) bool: Block 4's 15 untrained cells, all orientto (every moveto is trained there)."""
    return ~trained_mask("4")


GROUPS = (
    ("3", untrained_moveto_block3, "moveto"),  # (block, mask, its untrained cells) of chapter 13
    ("4", untrained_orientto_block4, "orientto"),
)


def group_rows(results: dict, block: str, mask, models=MODELS) -> list[dict]:
    """[{"label", "summary" (intervals.GroupSummary), "model"}] of each model with networks."""
    rows = []
    for m in models:
        s = group_summary(results[m], block, mask)
        if s is not None:
            rows.append({"label": MODEL_TITLES[m].replace(" (", "\n("), "summary": s, "model": m})
    return rows


def plot_group(rows: list[dict], chance: float, title: str):
    """Bars: each model's mean over its networks with the 95% t-interval; dots: every network with
    its 95% Wilson interval over scenes."""
    fig, ax = plt.subplots(figsize=(6.8, 3.8), layout="constrained")
    plot_group_intervals(ax, rows, chance=chance, title=title, fontsize=9)
    return fig


def per_network(summary) -> str:
    """Each network's success on the group [%], in seed order."""
    return ", ".join(f"{100 * v:.0f}" for v in summary.per_network)


def group_table(rows: list[dict]):
    """Mean with its seed interval, and every network, per model."""
    return markdown_table(
        ["network", "mean % (95% interval over seeds)", "networks (%)"],
        [
            [
                r["label"].replace("\n", " "),
                intervals.format_interval(r["summary"].mean, r["summary"].seed_lo, r["summary"].seed_hi),
                per_network(r["summary"]),
            ]
            for r in rows
        ],
    )


def differences(results: dict, block: str, mask, baselines=("nnpb", "rnnpb")) -> list[dict]:
    """sNNPB minus each baseline on the group's mean: [{"model", "d", "lo", "hi", "beyond", "n",
    "method"}] (Welch over the networks' group means with two or more on each side, else Newcombe
    on the pooled scenes: then only the scene noise)."""
    a = seed_tables(results["snnpb"], block, "hue-linear")
    out = []
    for m in baselines:
        b = seed_tables(results[m], block, "hue-linear")
        if a is None or b is None:
            continue
        d, lo, hi, beyond = intervals.compare_groups(a, b, mask)
        method = "Welch over networks" if len(a) >= 2 and len(b) >= 2 else "Newcombe, scenes pooled: scene noise only"
        out.append({"model": m, "d": d, "lo": lo, "hi": hi, "beyond": beyond, "n": (len(a), len(b)), "method": method})
    return out


def difference_table(rows: list[dict]):
    """The differences of `differences` as a table, in points."""
    return markdown_table(
        ["difference", "points (95% interval)", "beyond the noise", "method"],
        [
            [
                f"sNNPB - {r['model']}",
                intervals.format_interval(r["d"], r["lo"], r["hi"]),
                "yes" if r["beyond"] else "no",
                f"{r['method']}, {r['n'][0]} vs {r['n'][1]} networks",
            ]
            for r in rows
        ],
        align="lrcl",
    )


def summary_table(results: dict, restarts: dict):
    """Each kind's mean over its networks on each group of `GROUPS` [%], their number in brackets:
    recognised from zero (results) and, for the baselines, with restarts (restarts)."""

    def mean(per_model, m, block, mask):
        t = seed_tables(per_model[m], block, "hue-linear")
        return f"{100 * intervals.group_means(t, mask).mean():.0f}% ({len(t)})"

    rows = []
    for block, make_mask, cells in GROUPS:
        mask = make_mask()
        group = f"Block {block}: {mask.sum()} {cells}"
        rows.append([group, "from zero"] + [mean(results, m, block, mask) for m in MODELS])
        rows.append(["", "with restarts", "exact"] + [mean(restarts, m, block, mask) for m in MODELS if m != "snnpb"])
    return markdown_table(["untrained cells", "recognition", "sNNPB", "NNPB", "RNNPB"], rows, align="llrrr")
