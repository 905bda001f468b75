"""How local the transfer of Blocks 1 and 2 is, over seeds and two test seeds, and why a Block 1
network drives up to objects under a held-back concept vector (chapters 3, 4 and 15).

The figures come from `analysis.locality` (the shipped networks at their two test seeds) and
`analysis.moveto_leak` (one network's moveto scenes under several concept vectors).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..analysis.locality import LOCALITY_CRITERIA, figures, ordering_holds, shipped_tables, summarise
from ..paper import paper_table
from .figures_tables import SETUP_TITLES, markdown_table

SETUPS = tuple(SETUP_TITLES)


def _pct(x: float) -> str:
    return _digits(100 * x, 0)


def _digits(x: float, places: int) -> str:
    """x rounded to `places` decimals, never shown as a negative zero."""
    s = f"{x:.{places}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def locality_table(block: str, setups=SETUPS, folder=None, budget_folder=None):
    """One row per setup and locality figure of Block `block`: our mean over networks and both
    test seeds, the 95% interval over seeds, the lowest and highest network, the mean at each test
    seed, and the paper's figure (where the paper shows that setup)."""
    rows = []
    for setup in setups:
        seeds, tables = shipped_tables(block, setup, folder, budget_folder)
        if not seeds:
            continue
        paper = paper_table(block, setup)
        paper_figures = figures(block, paper) if paper is not None else {}
        for name, f in summarise(block, tables).items():
            rows.append(
                [
                    SETUP_TITLES[setup],
                    str(len(seeds)),
                    name,
                    _pct(f.mean),
                    f"{_pct(max(f.seed_lo, 0.0))}-{_pct(min(f.seed_hi, 1.0))}",
                    f"{_pct(f.seed_min)}-{_pct(f.seed_max)}",
                    " / ".join(_pct(m) for m in f.test_seed_means),
                    _pct(paper_figures[name]) if name in paper_figures else "–",
                ]
            )
    header = [
        "setup",
        "networks",
        "figure",
        "ours, %",
        "95% interval over seeds",
        "lowest-highest network",
        "test seed K / K+100",
        "paper, %",
    ]
    return markdown_table(header, rows, "llll" + "r" * 4)


def ordering_table(blocks=("1", "2"), setups=SETUPS, folder=None, budget_folder=None):
    """The paper's ordering in each block and setup: the higher figure minus the lower one (mean
    over networks of each network's difference averaged over its two test seeds, with its 95%
    interval over seeds), the margin it must clear, and whether it does."""
    rows = []
    for block in blocks:
        high, low, margin = LOCALITY_CRITERIA[block]
        for setup in setups:
            seeds, tables = shipped_tables(block, setup, folder, budget_folder)
            if not seeds:
                continue
            o = ordering_holds(block, tables)
            paper = paper_table(block, setup)
            paper_diff = _pct(figures(block, paper)[high] - figures(block, paper)[low]) if paper is not None else "–"
            rows.append(
                [
                    block,
                    SETUP_TITLES[setup],
                    f"{high} − {low}",
                    str(len(seeds)),
                    _pct(o["difference"]),
                    f"{_pct(o['lo'])} to {_pct(o['hi'])}",
                    _pct(margin),
                    "yes" if o["holds"] else "no",
                    paper_diff,
                ]
            )
    header = [
        "block",
        "setup",
        "ordering",
        "networks",
        "difference, points",
        "95% interval",
        "margin",
        "holds",
        "paper",
    ]
    return markdown_table(header, rows, "lll" + "r" * 5 + "r")


def locality_values(block: str, setup: str, folder=None, budget_folder=None) -> dict[str, np.ndarray]:
    """{figure name: (networks,) each network's figure, mean over its two test seeds}."""
    _, tables = shipped_tables(block, setup, folder, budget_folder)
    per = [[figures(block, t) for t in net] for net in tables]
    return {name: np.array([np.mean([p[name] for p in net]) for net in per]) for name in (per[0][0] if per else {})}


def plot_locality(blocks=("1", "2"), setups=SETUPS, folder=None, budget_folder=None, figsize=(6.8, 3.4)):
    """Each network's locality figures (dots, mean over its two test seeds), our mean (bar) and
    the paper's (black tick), one panel per block."""
    fig, axes = plt.subplots(1, len(blocks), figsize=figsize, squeeze=False, constrained_layout=True)
    colours = {"hue-linear": "tab:blue", "rgb-linear": "tab:orange", "hue-gaussian": "tab:green"}
    for ax, block in zip(axes[0], blocks):
        names = list(LOCALITY_CRITERIA[block][:2]) + (["moveto row"] if block == "1" else [])
        width = 0.8 / len(setups)
        for k, setup in enumerate(setups):
            values = locality_values(block, setup, folder, budget_folder)
            paper = paper_table(block, setup)
            for i, name in enumerate(names):
                x = i + (k - (len(setups) - 1) / 2) * width
                v = 100 * values.get(name, np.array([]))
                if v.size:
                    ax.bar(
                        x,
                        v.mean(),
                        width * 0.9,
                        color=colours[setup],
                        alpha=0.35,
                        label=SETUP_TITLES[setup] if i == 0 else None,
                    )
                    ax.plot(np.full(v.size, x), v, "o", ms=3, color=colours[setup])
                if paper is not None:
                    ax.plot(
                        [x - width * 0.45, x + width * 0.45],
                        [100 * figures(block, paper)[name]] * 2,
                        "k-",
                        lw=2,
                        label="paper" if i == 0 and k == 0 else None,
                    )
        ax.set_xticks(range(len(names)), [n.replace(" ", "\n") for n in names], fontsize=8)
        ax.set_ylim(0, 100)
        ax.set_ylabel("success, %")
        ax.set_title(f"Block {block}: {'orientto-cyan+0' if block == '1' else 'moveto-cyan'}", fontsize=10)
    axes[0][0].legend(fontsize=7, loc="upper right")
    return fig


def moveto_leak_table(outcomes):
    """`analysis.moveto_leak.moveto_outcomes` as a table: success, contact at the end, median
    final distance, and the forward speed with its parts."""
    rows = []
    for o in outcomes:
        d = o.drive
        parts = () if d is None else (d.speed, d.bias_at_zero + d.bias_from_u, d.bias_from_u, d.nodes.sum())
        drive = [_digits(v, 2) for v in parts] if d is not None else ["–"] * 4
        rows.append([o.name, _pct(o.success), _pct(o.touching_at_end), f"{o.median_final_distance:.0f}", *drive])
    header = [
        "policy",
        "success, %",
        "touching at the end, %",
        "median final distance, cm",
        "forward speed",
        "bias column",
        "of it from u",
        "VR nodes",
    ]
    return markdown_table(header, rows)


def plot_moveto_leak(outcomes, contact_cm: float, zone_cm: float, figsize=(6.8, 6.8)):
    """Top: success and contact at the end for each policy. Bottom: the forward speed of each
    network policy, split into the bias column at u = 0, what u adds to it, and each VR node."""
    fig, (ax, bx) = plt.subplots(
        2, 1, figsize=figsize, constrained_layout=True, gridspec_kw={"height_ratios": [1.2, 1]}
    )
    names = [o.name for o in outcomes]
    y = np.arange(len(outcomes))
    ax.barh(y - 0.2, [100 * o.success for o in outcomes], 0.4, label="success (within the zone, not touching)")
    ax.barh(y + 0.2, [100 * o.touching_at_end for o in outcomes], 0.4, label="touching the target at the end")
    for i, o in enumerate(outcomes):
        ax.text(101, i, f"{o.median_final_distance:.0f} cm", va="center", fontsize=8)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlim(0, 118)
    ax.set_xlabel("% of test scenes (right: median final distance)")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    drives = [o for o in outcomes if o.drive is not None]
    parts = np.array(
        [[o.drive.bias_at_zero, o.drive.bias_from_u, *o.drive.nodes] for o in drives]
    )  # (policies, 2 + N_VR)
    labels = ["bias column at u = 0", "bias column: from u"] + [f"VR node {j + 1}" for j in range(parts.shape[1] - 2)]
    big = np.abs(parts).max(0) >= 0.03  # the parts worth a colour; the rest summed
    yb = np.arange(len(drives))
    left_pos, left_neg = np.zeros(len(drives)), np.zeros(len(drives))
    shown = [(labels[j], parts[:, j]) for j in np.flatnonzero(big)] + [("other VR nodes", parts[:, ~big].sum(1))]
    for label, v in shown:
        base = np.where(v >= 0, left_pos, left_neg)
        bx.barh(yb, v, 0.6, left=base, label=label)
        left_pos, left_neg = left_pos + np.maximum(v, 0), left_neg + np.minimum(v, 0)
    bx.plot([o.drive.speed for o in drives], yb, "k|", ms=14, mew=2, label="forward speed (sum)")
    bx.set_yticks(yb, [o.name for o in drives])
    bx.invert_yaxis()
    bx.axvline(0, color="grey", lw=0.8)
    bx.set_xlabel("commanded forward speed, cm/step")
    bx.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=3)
    fig.suptitle(
        f"moveto scored within {zone_cm:.0f} cm of the target's centre, not touching (contact at {contact_cm:.1f} cm)",
        fontsize=9,
    )
    return fig


def moveto_leak(
    network: str = "block1-hue-linear-seed0",
    label: str = "moveto-green",
    held_back: int = 300,
    folder=None,
    scenes: int = 280,
):
    """`analysis.moveto_leak.moveto_outcomes` for one shipped Block 1 network and moveto interaction
    at the recognition budget's test seed: the concept vector recognition finds after `held_back`
    iterations, the converged one (10,000), u = 0, the trained vector, and the teacher's orientto.
    Returns (outcomes, contact distance in cm, the moveto zone's radius in cm)."""
    from ..analysis.moveto_leak import moveto_outcomes
    from ..checkpoint import load_checkpoint
    from ..paper import MOVETO_RADIUS_CM, OBJECT_DIAMETER_CM, ROBOT_DIAMETER_CM
    from ..recognition_budget import result_path
    from ..reproduction import PRETRAINED
    from ..validate import read_json

    folder = PRETRAINED if folder is None else folder
    net = load_checkpoint(folder / f"{network}.pt")[0]
    early = read_json(result_path(folder / "recognition-budget", network, held_back))
    late = read_json(result_path(folder / "recognition-budget", network, 10_000))
    trained = next(name for name, cell in late["cells"].items() if cell["trained"])
    vectors = {
        f"held back (N = {held_back:,})": early["concept_vectors"][label],
        "converged (N = 10,000)": late["concept_vectors"][label],
        "u = 0": [0.0] * net.config.n_pb,
        f"trained u ({trained})": late["concept_vectors"][trained],
    }
    outcomes = moveto_outcomes(net, label, vectors, scenes=scenes, seed=early["eval_seed"])
    return outcomes, (ROBOT_DIAMETER_CM + OBJECT_DIAMETER_CM) / 2, MOVETO_RADIUS_CM


def moveto_row_by_budget(block: str = "1", setups=SETUPS, seeds=(0, 1, 2), budgets=None, folder=None):
    """The moveto row of Block `block` at each recognition budget N, from the shipped budget files:
    mean success, the fraction of scenes that end touching the target, and the median of the
    cells' median final distances, over the moveto cells of every network."""
    from ..recognition_budget import BUDGETS, result_path
    from ..reproduction import PRETRAINED, network_name
    from ..validate import read_json

    folder = (PRETRAINED if folder is None else folder) / "recognition-budget"
    rows = []
    for setup in setups:
        for n in budgets or BUDGETS:
            cells = [
                c
                for k in seeds
                for label, c in read_json(result_path(folder, network_name(block, setup, k), n))["cells"].items()
                if label.startswith("moveto")
            ]
            rows.append(
                [
                    SETUP_TITLES[setup],
                    f"{n:,}",
                    _pct(np.mean([c["success"] for c in cells])),
                    _pct(np.mean([c["touching_at_end"] for c in cells])),
                    f"{np.median([c['median_final_distance_cm'] for c in cells]):.0f}",
                ]
            )
    header = [
        "setup",
        "recognition iterations N",
        "moveto success, %",
        "ending in contact, %",
        "median final distance, cm",
    ]
    return markdown_table(header, rows, "lrrrr")


def _criterion_cell(score) -> str:
    """'77 (64-90) ✗': the mean over networks [%], its 95% interval and whether it meets the finding."""
    if score is None:
        return "–"
    lo, hi = max(score.lo, 0.0), min(score.hi, 100.0)  # a t-interval of success rates, shown within 0-100
    interval = f" ({_digits(lo, 0)}-{_digits(hi, 0)})" if np.isfinite(score.lo) else ""
    return f"{_digits(score.value, 0)}{interval} {'✓' if score.met else '✗'}"


def _ordering_cell(o) -> str:
    """'0 (-4 to 5) ✗': an ordering's difference [points], its 95% interval and whether it holds."""
    if o is None:
        return "–"
    return f"{_pct(o['difference'])} ({_pct(o['lo'])} to {_pct(o['hi'])}) {'✓' if o['holds'] else '✗'}"


def variant_scores(variants, folder=None) -> dict:
    """{variant: analysis.locality.variant_score} for 'shipped' and the grid's variants."""
    from ..analysis.locality import variant_score

    return {v: variant_score(v, folder) for v in variants}


def variant_score_table(scores: dict, part: str = "locality"):
    """One row per variant (hue + linear; mean over networks and two test seeds, 95% interval over
    networks; ✓ where the mean meets the finding, for an ordering where it clears the margin with
    its interval above 0). part "locality": the two orderings and the findings of Blocks 1 and 2
    about transfer; "learning": the trained cells, Blocks 3 and 4, and how many of all nine hold."""
    from ..findings import CRITERIA

    transfer = [c for c in CRITERIA if c.block in ("1", "2") and c.metric != "trained"]
    learning = [c for c in CRITERIA if c not in transfer]
    rows = []
    for name, s in scores.items():
        orderings = [s["orderings"].get(b) for b in ("1", "2")]
        if part == "locality":
            cells = [*map(_ordering_cell, orderings), *(_criterion_cell(s["criteria"].get(c.name)) for c in transfer)]
        else:
            cells = [_criterion_cell(s["criteria"].get(c.name)) for c in learning]
            met = sum(bool(o and o["holds"]) for o in orderings) + sum(bool(c.met) for c in s["criteria"].values())
            known = sum(o is not None for o in orderings) + len(s["criteria"])
            cells.append(f"{met} of {known}")
        rows.append([name, *cells])
    if part == "locality":
        header = ["variant", "B1 ±18° − ±30°", "B2 near − far", *[c.short for c in transfer]]
    else:
        header = ["variant", *[c.short for c in learning], "all nine: hold"]
    return markdown_table(header, rows, "l" + "r" * (len(header) - 1))


def plot_variant_orderings(scores: dict, figsize=(6.8, 4.0), xlim=(-60.0, 100.0)):
    """The two orderings of locality per variant: the mean difference over networks with its 95%
    interval (green where the ordering holds; an interval beyond `xlim` runs to the edge), the
    declared margin (dashed) and the paper's difference (hue + linear, black line)."""
    fig, axes = plt.subplots(1, 2, figsize=figsize, sharey=True, layout="constrained")
    names = list(scores)
    y = np.arange(len(names))[::-1]
    paper = paper_table("1", "hue-linear"), paper_table("2", "hue-linear")
    for ax, block, table in zip(axes, ("1", "2"), paper):
        high, low, margin = LOCALITY_CRITERIA[block]
        for yi, name in zip(y, names):
            o = scores[name]["orderings"].get(block)
            if o is None:
                continue
            colour = "tab:green" if o["holds"] else "tab:grey"
            ax.errorbar(
                100 * o["difference"],
                yi,
                xerr=[[100 * (o["difference"] - o["lo"])], [100 * (o["hi"] - o["difference"])]],
                fmt="o",
                color=colour,
                capsize=3,
            )
        f = figures(block, table)
        ax.axvline(100 * (f[high] - f[low]), color="black", lw=2, label="paper")
        ax.axvline(100 * margin, color="tab:red", ls="--", lw=1, label="declared margin")
        ax.axvline(0, color="0.6", lw=0.8)
        ax.set_xlim(*xlim)
        ax.set_title(f"Block {block}: {high} − {low}", fontsize=10)
    axes[0].set_yticks(y, names)
    fig.supxlabel("difference, points (95% interval over networks)", fontsize=10)
    fig.legend(*axes[1].get_legend_handles_labels(), fontsize=8, loc="outside upper center", ncol=2)
    return fig
