"""The paper's findings (book/choices.md, What the reproduction must show), scored from a success table.

`finding_metrics` reads the numbers every finding is about from a (6, 6) table of one block; the
what-it-takes grid reports a few per block (`GRID_METRICS`), the recognition budget holds seven of
them against thresholds (`CRITERIA`), and `against_paper` counts the cells beyond the noise of the
paper's table (SUMMARY.md, the budget's tie-break, the book).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .interactions import COLOURS, ROW_NAMES, trained_mask
from .paper import paper_table
from .results import GRID, load_variant, seed_tables

CYAN, ROW = COLOURS.index("cyan"), {name: r for r, name in enumerate(ROW_NAMES)}
CONVERGED = 10_000  # recognition.RecognitionConfig().iterations: the shipped, converged recognition
FINDING_BLOCKS = ("1", "2", "3", "4")  # the blocks the paper's findings are about


def finding_metrics(table, block_name) -> dict:
    """The numbers [percent] the findings of one block are about, from a (6, 6) success table.

    Every block: the trained and the untrained cells' means. Block 1 (trained: orient+0-cyan): cyan
    at +-18 deg and at +-30 deg (the paper's decay: +-30 well below +-18), the moveto row. Block 2
    (moveto-cyan): moveto with the five other colours, orient+0-cyan. Block 3: the five untrained
    moveto colours, mean and worst; the untrained orientto rows. Block 4: the untrained cells'
    worst."""
    b = str(block_name)
    if b not in FINDING_BLOCKS:
        raise ValueError(
            f"no findings defined for block {block_name!r}; the grid covers blocks {', '.join(FINDING_BLOCKS)}"
        )
    t = 100 * np.asarray(table, dtype=float)
    trained = trained_mask(b)
    out = {"trained": float(t[trained].mean()), "untrained": float(t[~trained].mean())}
    if b == "1":
        out["cyan +-18"] = float(t[[ROW["orient-18"], ROW["orient+18"]], CYAN].mean())
        out["cyan +-30"] = float(t[[ROW["orient-30"], ROW["orient+30"]], CYAN].mean())
        out["moveto"] = float(t[ROW["moveto"]].mean())
    if b == "2":
        out["moveto others"] = float(np.delete(t[ROW["moveto"]], CYAN).mean())
        out["orient+0 cyan"] = float(t[ROW["orient+0"], CYAN])
    if b == "3":
        untrained = t[ROW["moveto"]][~trained[ROW["moveto"]]]
        out["moveto untrained"] = out["moveto untrained mean"] = float(untrained.mean())
        out["moveto untrained worst"] = float(untrained.min())
        out["orientto untrained mean"] = float(np.mean(t[[ROW[r] for r in ROW_NAMES[1:] if r != "orient+0"], :]))
    if b == "4":
        out["untrained mean"], out["trained mean"] = out["untrained"], out["trained"]
        out["untrained worst"] = float(t[~trained].min())
    return out


GRID_METRICS = {  # what the what-it-takes grid reports per block
    "1": ("cyan +-18", "cyan +-30", "trained"),
    "2": ("moveto others", "orient+0 cyan", "trained"),
    "3": ("moveto untrained mean", "moveto untrained worst", "orientto untrained mean"),
    "4": ("untrained mean", "untrained worst", "trained mean"),
}


def grid_findings(table, block_name) -> dict:
    """The grid's numbers of one block (`GRID_METRICS`) from a (6, 6) success table."""
    metrics = finding_metrics(table, block_name)
    return {key: metrics[key] for key in GRID_METRICS[str(block_name)]}


def variant_findings(variant_name: str, block_name, folder=GRID, test_offset: int = 0) -> dict | None:
    """{metric: (mean over seeds, min over seeds, max over seeds)}; None if nothing has run.
    With a diverged seed the metric is NaN and `diverged` counts the seeds. test_offset: the
    networks' evaluations at test seed K + test_offset (`results.variant_files`)."""
    per_seed = load_variant(variant_name, block_name, folder, test_offset)
    if not per_seed:
        return None
    ok = [grid_findings(t, block_name) for t in per_seed.values() if t is not None]
    out = {"seeds": len(per_seed), "diverged": sum(t is None for t in per_seed.values())}
    for key in grid_findings(np.zeros((6, 6)), block_name):
        values = np.array([f[key] for f in ok]) if ok else np.array([np.nan])
        out[key] = (float(values.mean()), float(values.min()), float(values.max()))
    return out


def variant_mean(variant_name: str, block_name, folder=GRID):
    """(6, 6) mean success over the seeds of one variant and block that did not diverge; None if none."""
    tables = [t for t in load_variant(variant_name, block_name, folder).values() if t is not None]
    return np.mean(tables, axis=0) if tables else None


GRID_COLUMNS = (  # (block, metric, header) of the book's grid table
    ("1", "cyan +-18", "B1 cyan +-18"),
    ("1", "cyan +-30", "B1 cyan +-30"),
    ("2", "moveto others", "B2 moveto others"),
    ("3", "moveto untrained mean", "B3 moveto mean"),
    ("3", "moveto untrained worst", "B3 moveto worst"),
)


def paper_findings(block_name, setup: str = "hue-linear") -> dict:
    """grid_findings of the paper's table."""
    return grid_findings(paper_table(str(block_name), setup), block_name)


@dataclass(frozen=True)
class Criterion:
    """One finding of the paper as a threshold on a (6, 6) mean success table [percent]."""

    name: str  # what it says, in words
    block: str  # the block whose table it reads
    metric: str  # key of `finding_metrics`
    at_least: float | None = None  # the metric must be >= this ...
    at_most: float | None = None  # ... or <= this
    short: str = ""  # a short label for tables and legends

    def met(self, value: float) -> bool:
        if self.at_least is not None:
            return value >= self.at_least
        return value <= self.at_most


CRITERIA = (  # declared before the recognition budget's sweep ran; hue-linear, mean of three seeds
    Criterion("Block 1 learns its one interaction", "1", "trained", at_least=80, short="B1 trained cell"),
    Criterion("Block 1 barely transfers to cyan at +-30 deg", "1", "cyan +-30", at_most=35, short="B1 cyan ±30°"),
    Criterion("Block 1 does not move to objects", "1", "moveto", at_most=5, short="B1 moveto row"),
    Criterion("Block 2 learns moveto-cyan", "2", "trained", at_least=80, short="B2 trained cell"),
    Criterion(
        "Block 2 transfers little to the other colours", "2", "moveto others", at_most=40, short="B2 other colours"
    ),
    Criterion(
        "Block 3 recombines: untrained moveto", "3", "moveto untrained", at_least=75, short="B3 untrained moveto"
    ),
    Criterion("Block 4 composes: untrained cells", "4", "untrained", at_least=80, short="B4 untrained"),
)


def against_paper(results: dict, block, setup: str) -> dict | None:
    """How many cells of our (block, setup) differ from the paper's table beyond the noise
    (95%: our seed-to-seed spread plus the paper's scene noise, intervals.compare_to_reference).
    {'seeds', 'higher', 'lower', 'within'}; None where the paper or we have no table."""
    from .intervals import compare_to_reference

    tables, paper = seed_tables(results, block, setup), paper_table(str(block), setup)
    if tables is None or paper is None:
        return None
    vs = compare_to_reference(tables, paper)
    higher, lower = int((vs.significant & (vs.difference > 0)).sum()), int((vs.significant & (vs.difference < 0)).sum())
    return {"seeds": len(tables), "higher": higher, "lower": lower, "within": 36 - higher - lower}


def group_summary(results: dict, block, mask, setup: str = "hue-linear"):
    """intervals.summarise_group of a group of cells (mask, (6, 6) bool) over the networks of one
    (block, setup); None if there are none yet."""
    from .intervals import summarise_group

    tables = seed_tables(results, block, setup)
    return None if tables is None else summarise_group(tables, mask)


# --- the recognition budget's declared score (snnpb.recognition_budget): every N held against CRITERIA ---


def criteria_table(tables: dict, budgets=None, setup: str = "hue-linear") -> list[dict]:
    """Per N of {(block, setup, N): {seed: (6, 6)}} (budgets: those to score, None: every N there is):
    every criterion's value (mean over seeds of the block's table) and whether it is met."""
    rows = []
    budgets = sorted({n for _, _, n in tables}) if budgets is None else budgets
    for n in budgets:
        row = {"iterations": n, "values": {}, "met": {}}
        for c in CRITERIA:
            seeds = tables.get((c.block, setup, n))
            if not seeds:
                continue
            value = finding_metrics(np.mean(list(seeds.values()), axis=0), c.block)[c.metric]
            row["values"][c.name], row["met"][c.name] = value, c.met(value)
        rows.append(row)
    return rows


def within_paper_noise(
    tables: dict, n: int, setups=("hue-linear", "rgb-linear", "hue-gaussian"), blocks=("1", "2", "3", "4")
) -> int | None:
    """The tie-break: cells within the noise of the paper's tables at budget N, over every block and
    setup that has results (reproduction.against_paper); None if none has."""
    total, any_ = 0, False
    for setup in setups:
        for b in blocks:
            seeds = tables.get((b, setup, n))
            if seeds:
                vs = against_paper({(b, setup): seeds}, b, setup)
                if vs is not None:
                    total, any_ = total + vs["within"], True
    return total if any_ else None


def score(tables: dict, budgets=None) -> list[dict]:
    """The declared score of every N: (criteria met, cells within the paper's noise, N)."""
    rows = criteria_table(tables, budgets)
    for row in rows:
        row["criteria_met"] = sum(row["met"].values())
        row["criteria_known"] = len(row["met"])
        row["within_paper_noise"] = within_paper_noise(tables, row["iterations"])
    return rows


def choose(tables: dict, budgets=None) -> dict:
    """The N with the best declared score: most criteria met, then most cells within the paper's
    noise, then the larger N. Complete only when every criterion is known for every N."""
    rows = [r for r in score(tables, budgets) if r["criteria_known"] == len(CRITERIA)]
    if not rows:
        raise ValueError("no budget has results for all seven criteria yet: run `python -m snnpb recognition-budget`")
    best = max(rows, key=lambda r: (r["criteria_met"], r["within_paper_noise"] or 0, r["iterations"]))
    failed = [name for name, ok in best["met"].items() if not ok]
    why = (
        f"{best['criteria_met']} of {len(CRITERIA)} findings met at N = {best['iterations']} "
        "(hue-linear, mean of three seeds, fresh evaluation seed), "
        f"{best['within_paper_noise']} cells within the paper's noise over all blocks and setups"
        + (f"; not met: {'; '.join(failed)}" if failed else "; every finding met")
    )
    return {"iterations": best["iterations"], "why": why, "score": best}


def criteria_rows(tables: dict, setup: str = "hue-linear", short: bool = False) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the criteria table: one row per finding (its threshold, the paper's value,
    ours at each N [percent], a check mark where met), then the count met and the tie-break per N.
    short: a table that fits a page column (short labels, the threshold in the label, the values
    that meet their criterion in bold)."""
    scored = score(tables)
    budgets = [("conv." if r["iterations"] == CONVERGED else str(r["iterations"])) for r in scored]
    header = (["finding, needs / N:", "paper"] if short else ["finding", "needs", "paper"]) + budgets
    rows = []
    for c in CRITERIA:
        need = f"≥ {c.at_least:.0f}" if c.at_least is not None else f"≤ {c.at_most:.0f}"
        paper = f"{finding_metrics(paper_table(c.block, setup), c.block)[c.metric]:.0f}"
        if short:  # met: in bold
            ours = [
                (f"**{r['values'][c.name]:.0f}**" if r["met"][c.name] else f"{r['values'][c.name]:.0f}")
                if c.name in r["values"]
                else "-"
                for r in scored
            ]
        else:
            ours = [
                f"{r['values'][c.name]:.0f} ({'yes' if r['met'][c.name] else 'no'})" if c.name in r["values"] else "-"
                for r in scored
            ]
        rows.append(([f"{c.short} {need.replace(' ', '')}", paper] if short else [c.name, need, paper]) + ours)
    met = [f"**{r['criteria_met']}**" for r in scored]
    noise = ["-" if r["within_paper_noise"] is None else str(r["within_paper_noise"]) for r in scored]
    rows.append((["**findings met** (7)", ""] if short else ["**findings met**", "7", ""]) + met)
    rows.append((["within paper's noise", ""] if short else ["cells within the paper's noise", "", ""]) + noise)
    return header, rows


def criteria_markdown(tables: dict, setup: str = "hue-linear") -> str:
    """criteria_rows as a Markdown table (SUMMARY.md)."""
    header, rows = criteria_rows(tables, setup)
    lines = ["| " + " | ".join(header) + " |", "|---|---|" + "---:|" * (len(header) - 2)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)
