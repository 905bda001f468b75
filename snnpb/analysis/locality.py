"""How local the transfer of a one-interaction network is: the figures the paper reads off Blocks 1
and 2 (Figs. 5-6), per network and test seed, and their spread (book chapters 3-4).

- Block 1 trains orientto-cyan+0. The paper's transfer fades along the cyan column: about half at
  ±18°, a tenth at ±30°; and no moveto at all.
- Block 2 trains moveto-cyan. The paper's transfer fades with hue distance along the moveto row:
  the near colours (blue and green, 60° from cyan) above the far ones (yellow, magenta, orange,
  120-150°).

A table is (6, 6) success fractions in the canonical order (row 0 moveto, rows 1-5 orientto at
-30, -18, 0, +18, +30 degrees; columns the colours).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interactions import COLOURS, HUES_DEG, OFFSETS_DEG
from ..intervals import t_interval

NEAR_HUE_DEG = 60  # hue distance of the near colours from the trained one (blue and green from cyan)


def hue_distance_deg(colour_a: str, colour_b: str) -> float:
    """Distance of two object colours on the hue circle, in degrees (0-180)."""
    d = abs(HUES_DEG[colour_a] - HUES_DEG[colour_b]) % 360
    return float(min(d, 360 - d))


def _column(colour: str) -> int:
    return COLOURS.index(colour)


def _offset_rows(*offsets_deg: int) -> list[int]:
    return [1 + OFFSETS_DEG.index(o) for o in offsets_deg]


def block1_figures(table, colour: str = "cyan") -> dict[str, float]:
    """Locality of a network trained on orientto-`colour`+0, from its table (6, 6):
    the mean success at ±18° and at ±30° of the trained colour, and over the moveto row."""
    t = np.asarray(table, dtype=float)
    c = _column(colour)
    return {
        "offset 18": float(t[_offset_rows(-18, 18), c].mean()),
        "offset 30": float(t[_offset_rows(-30, 30), c].mean()),
        "moveto row": float(t[0].mean()),
    }


def block2_figures(table, colour: str = "cyan") -> dict[str, float]:
    """Locality of a network trained on moveto-`colour`, from its table (6, 6): the mean moveto
    success of the near colours (60° away on the hue circle) and of the far ones (more)."""
    t = np.asarray(table, dtype=float)
    d = np.array([hue_distance_deg(k, colour) for k in COLOURS])
    return {"near colours": float(t[0, d == NEAR_HUE_DEG].mean()), "far colours": float(t[0, d > NEAR_HUE_DEG].mean())}


LOCALITY_CRITERIA = {  # the paper's ordering, a margin in points that the seeds' spread must clear
    "1": ("offset 18", "offset 30", 0.20),  # Block 1: ±18° above ±30° by 20 points
    "2": ("near colours", "far colours", 0.15),  # Block 2: near colours above far ones by 15 points
}


def figures(block: str, table) -> dict[str, float]:
    """The locality figures of Block `block` ('1' or '2') for one table."""
    return {"1": block1_figures, "2": block2_figures}[str(block)](table)


@dataclass
class LocalityFigure:
    """One figure over networks (seeds) and test seeds, as fractions."""

    name: str
    mean: float  # over every network and test seed
    seed_lo: float  # 95% t-interval over seeds of each network's mean over its test seeds
    seed_hi: float
    seed_min: float  # the lowest and highest network (mean over its test seeds)
    seed_max: float
    test_seed_means: tuple[float, ...]  # the mean over networks at each test seed


def summarise(block: str, tables) -> dict[str, LocalityFigure]:
    """tables (networks, test seeds, 6, 6) -> {figure name: LocalityFigure}."""
    t = np.asarray(tables, dtype=float)
    if t.ndim != 4 or t.shape[2:] != (6, 6):
        raise ValueError(f"tables must be (networks, test seeds, 6, 6), got {t.shape}")
    per = [[figures(block, t[i, j]) for j in range(t.shape[1])] for i in range(t.shape[0])]
    out = {}
    for name in per[0][0]:
        v = np.array([[p[name] for p in row] for row in per])  # (networks, test seeds)
        net_means = v.mean(1)
        mean, lo, hi = t_interval(net_means)
        out[name] = LocalityFigure(
            name,
            float(v.mean()),
            float(lo),
            float(hi),
            float(net_means.min()),
            float(net_means.max()),
            tuple(float(x) for x in v.mean(0)),
        )
    return out


def ordering_holds(block: str, tables) -> dict[str, object]:
    """The paper's ordering for this block, from tables (networks, test seeds, 6, 6): the higher
    and lower figure, the margin, the mean difference over networks (each network's difference
    averaged over its test seeds) with its 95% t-interval over seeds, and whether it holds: the
    mean difference at least the margin and its interval above zero."""
    high, low, margin = LOCALITY_CRITERIA[str(block)]
    t = np.asarray(tables, dtype=float)
    diff = np.array([np.mean([figures(block, tt)[high] - figures(block, tt)[low] for tt in net]) for net in t])
    mean, lo, hi = t_interval(diff)
    return {
        "higher": high,
        "lower": low,
        "margin": margin,
        "difference": float(mean),
        "lo": float(lo),
        "hi": float(hi),
        "holds": bool(mean >= margin and lo > 0),
    }


TEST_SEED_SHIFT = 100  # the second test seed of network seed K is K + 100 (the recognition budget's converged run)


def shipped_tables(block: str, setup: str, folder=None, budget_folder=None) -> tuple[list[int], np.ndarray]:
    """The seeds and tables (networks, 2, 6, 6) of a block's shipped networks at their two test seeds:
    the reproduction's evaluation (test seed K for network seed K) and the recognition budget's
    converged one (N = 10,000, test seed K + 100: recognition examples and scenes drawn anew).
    Only networks that have both are taken."""
    from ..recognition_budget import load_budget_tables
    from ..reproduction import PRETRAINED, cells_to_table, read_network_result, result_files

    folder = PRETRAINED if folder is None else folder
    first = {
        seed: path for (b, s, seed), path in result_files(folder, seeds=None).items() if b == str(block) and s == setup
    }
    budget = load_budget_tables(
        budget_folder, setups=(setup,), blocks=(str(block),), seeds=tuple(sorted(first)), budgets=(10_000,)
    ).get((str(block), setup, 10_000), {})
    seeds = sorted(set(first) & set(budget))
    tables = [[cells_to_table(read_network_result(first[k])), budget[k]] for k in seeds]
    return seeds, np.asarray(tables, dtype=float).reshape(len(seeds), 2, 6, 6)


def grid_tables(variant: str, block: str, folder=None) -> tuple[list[int], np.ndarray]:
    """The seeds and tables (networks, 2, 6, 6) of one variant of the what-it-takes grid (hue + linear)
    at its two test seeds, K and K + 100 (`what-it-takes --test-seed-offset 100`); 'shipped': the
    shipped networks (`shipped_tables`). Only networks evaluated at both and not diverged are taken."""
    from ..results import GRID, SHIPPED_TEST_OFFSET, load_variant

    if variant == "shipped":
        return shipped_tables(block, "hue-linear")
    folder = GRID if folder is None else folder
    first = load_variant(variant, block, folder)
    second = load_variant(variant, block, folder, test_offset=SHIPPED_TEST_OFFSET)
    seeds = sorted(k for k in set(first) & set(second) if first[k] is not None and second[k] is not None)
    tables = [[first[k], second[k]] for k in seeds]
    return seeds, np.asarray(tables, dtype=float).reshape(len(seeds), 2, 6, 6)


@dataclass
class CriterionScore:
    """One declared finding (findings.CRITERIA) for one variant, over its networks and test seeds [%]."""

    name: str
    value: float  # mean over networks of each network's mean over its test seeds
    lo: float  # 95% t-interval over networks
    hi: float
    networks: int
    met: bool  # the mean meets the threshold
    firm: bool  # the whole interval does


def variant_score(variant: str, folder=None, blocks=("1", "2", "3", "4")) -> dict:
    """The seven declared findings (findings.CRITERIA) and the two orderings of locality
    (`LOCALITY_CRITERIA`, `ordering_holds`) of one grid variant: {"criteria": {name: CriterionScore},
    "orderings": {block: ordering_holds(...)}}; a block without results is left out."""
    from ..findings import CRITERIA, finding_metrics

    tables = {b: grid_tables(variant, b, folder)[1] for b in blocks}
    tables = {b: t for b, t in tables.items() if len(t)}
    criteria = {}
    for c in CRITERIA:
        if c.block not in tables:
            continue
        per_net = np.array([np.mean([finding_metrics(tt, c.block)[c.metric] for tt in net]) for net in tables[c.block]])
        mean, lo, hi = (float(x) for x in t_interval(per_net))
        side = lo if c.at_least is not None else hi
        firm = bool(np.isfinite(side) and c.met(side))
        criteria[c.name] = CriterionScore(c.name, mean, lo, hi, len(per_net), c.met(mean), firm)
    orderings = {b: ordering_holds(b, tables[b]) for b in LOCALITY_CRITERIA if b in tables and len(tables[b]) > 1}
    return {"criteria": criteria, "orderings": orderings}
