"""Figures of the recognition budget (chapter 15): each block's findings as curves over N.

The numbers come from `snnpb.recognition_budget` (the shipped networks re-evaluated with
recognition stopped after N iterations); this module only draws them.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..paper import paper_table
from ..recognition_budget import BUDGETS, CONVERGED, CRITERIA, finding_metrics


def budget_values(tables: dict, setup: str = "hue-linear", budgets=BUDGETS) -> dict:
    """{criterion name: (len(budgets),) mean over seeds at each N} (NaN where a budget has not run)."""
    out = {}
    for c in CRITERIA:
        values = []
        for n in budgets:
            seeds = tables.get((c.block, setup, n))
            values.append(
                finding_metrics(np.mean(list(seeds.values()), axis=0), c.block)[c.metric] if seeds else np.nan
            )
        out[c.name] = np.array(values)
    return out


def plot_budget_curves(tables: dict, setup: str = "hue-linear", budgets=BUDGETS):
    """A 2 x 2 grid, one panel per block: each criterion's value [percent] over N (log axis), filled
    where the criterion is met and hollow where not; its threshold dotted and the paper's value
    dashed, in the criterion's colour."""
    values = budget_values(tables, setup, budgets)
    fig, axes = plt.subplots(2, 2, figsize=(6.6, 5.4), sharex=True, sharey=True, layout="constrained")
    for ax, block in zip(axes.flat, "1234"):
        criteria = [c for c in CRITERIA if c.block == block]
        paper = finding_metrics(paper_table(block, setup), block)
        for k, c in enumerate(criteria):
            colour = f"C{k}"
            v = values[c.name]
            met = np.array([c.met(x) if np.isfinite(x) else False for x in v])
            ax.plot(
                budgets, v, "-", color=colour, label=c.short.split(" ", 1)[1]
            )  # "B1 trained cell" -> "trained cell"
            ax.plot(np.array(budgets)[met], v[met], "o", color=colour, ms=5)
            ax.plot(np.array(budgets)[~met], v[~met], "o", mfc="white", color=colour, ms=5)
            ax.axhline(paper[c.metric], color=colour, ls="--", lw=1)
            ax.axhline(c.at_least if c.at_least is not None else c.at_most, color=colour, ls=":", lw=1.2)
        ax.set_xscale("log")
        ax.set_title(f"Block {block}", fontsize=10)
        ax.set_ylim(-3, 103)
        ax.legend(fontsize=8, loc="lower right" if block in "34" else "center right", frameon=False)
        ax.tick_params(labelsize=9)
    for ax in axes[1]:
        ax.set_xlabel("recognition iterations N", fontsize=9)
        ax.set_xticks(budgets, [("conv." if n == CONVERGED else str(n)) for n in budgets])
        ax.minorticks_off()
    for ax in axes[:, 0]:
        ax.set_ylabel("success [%]", fontsize=9)
    fig.suptitle(
        "Findings over the recognition budget\n(filled: criterion met; dotted: its threshold; dashed: the paper)",
        fontsize=10,
    )
    return fig
