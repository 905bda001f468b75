import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import finish

cells = [
("md", r"""
# 15. What it takes: the free choices, one at a time

**What you will learn**
- which of the kit's own choices, the details the paper leaves open, decide the three findings that our reproduction does not match (chapters 3-5);
- how far each finding moves when one choice changes, and what it costs the other blocks;
- how the harder variant of Block 4, with every orientto-blue withheld, tests interpolation in hue.

## Why this chapter

Chapters 3-7 compared our 36 networks with the paper's Figs. 5-8. Most findings held; three did not, or only on average:

1. **Block 1, transfer along the offsets.** The paper's network, trained only on orientto-cyan+0, transfers less to offsets further from 0° (45-56% at ±18°, 4-17% at ±30°). Ours transfers to every offset at about 80%.
2. **Block 2, moveto across colours.** Trained on moveto-cyan alone, the paper's network moves to other colours only occasionally (3-38%). Ours does so far more often.
3. **Block 3, recombination on every seed.** Every untrained moveto colour succeeds on the mean of three networks, but single networks fail a colour almost completely.

The reproduction rests on choices the text does not make: the placement area's position relative to the robot, the clear-path corridor, how the retina measures an object's share of a sector, the network's sizes, the learning rate, the number of iterations, and how long recognition runs (SPEC 2-9). This chapter changes one choice at a time, trains hue + linear networks of Blocks 1-3 under it (two seeds each, 140 test scenes per interaction), and reads off the three findings. The grid was run with

    python -m snnpb what-it-takes --hard

(95 minutes on 2 cores that were busy with other work too; resumable). Its results are in `results/what-it-takes/`, one JSON file per network with the command that made it; this notebook only reads them. The first row of every table is the shipped reproduction (three seeds, 280 scenes).

Two seeds and 140 scenes make a small grid: a cell is uncertain by about ±8 points (95%, binomial) and the seeds of Block 3 swing by much more. Read the grid for large effects only.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import plots, sensitivity
from snnpb.interactions import trained_mask
from snnpb.paper import paper_table
from snnpb.reproduction import PRETRAINED, load_results, mean_table

rows = sensitivity.grid_rows()
missing = [r["variant"] for r in rows if any(r[f"block{b}"] is None for b in sensitivity.GRID_BLOCKS)]
print("variants:", len(rows) - 1, "besides the shipped settings; not yet run:", missing or "none")
print(sensitivity.grid_text(rows))
"""),
("md", r"""
Each column is one number per network, averaged over the variant's seeds, with the lowest and highest seed in brackets; the last row is the paper's value for the same number. **B1 cyan ±18** and **B1 cyan ±30** are Block 1's success at the two nearer and the two further offsets of the trained colour (the paper's decay: ±30 well below ±18). **B2 moveto others** is Block 2's moveto success with the five untrained colours. **B3 moveto mean** and **B3 moveto worst** are Block 3's five untrained moveto colours, on average and at the worst colour of each network: the paper's claim is that they all work, so the worst colour is the harder test.

The figure shows the same numbers: per variant a marker at the mean over seeds, a bar from the worst to the best seed, and the paper's value as a dashed line of the same colour. The shaded first row is the shipped reproduction.
"""),
("code", r"""
panels = [("1", ["cyan +-18", "cyan +-30"], "Block 1: transfer along the cyan column"),
          ("2", ["moveto others", "orient+0 cyan"], "Block 2: transfer of moveto-cyan"),
          ("3", ["moveto untrained mean", "moveto untrained worst"], "Block 3: untrained moveto colours")]
fig, axes = plt.subplots(1, 3, figsize=(14, 5.2), sharey=True, layout="constrained")
for ax, (block, metrics, title) in zip(axes, panels):
    plots.plot_variant_findings(ax, rows, block, metrics, sensitivity.paper_findings(block), title)
"""),
("md", r"""
## Block 1: the decay along the offsets comes with recognition stopped early

The same shipped networks, recognised differently, give two different Block 1 tables. With the shipped recognition, 10,000 iterations of the momentum rule, which reach the best concept vector the frozen network allows (chapter 2), the cyan column stays high at every offset. Stop recognition after 30 iterations and the paper's pattern appears: the further the offset from the trained 0°, the lower the success, while the trained cell stays as it was. It is not the paper's table in every row, though: the moveto row rises to 10-41%, where the paper and the converged recognition have almost nothing, since a half-fitted concept vector can still drive the robot forward. After 100 iterations most of the decay has gone again.

Why: recognition starts from u = 0 and, with one trained concept, the network's behaviour changes smoothly as u moves away from it. Thirty steps cover only part of the way to the best vector; for a nearby offset that part is enough, for a far one it is not. A decay with distance is then a statement about how far recognition went, not about what the network can do: for every offset of cyan there is a concept vector the trained network carries out, and a converged recognition finds it. The paper does not say how long its recognition ran.

Two other choices also bring a decay, through the network and data rather than recognition: a placement area that lies in front of the robot (the robot at its near edge rather than its centre), and a larger learning coefficient α = 4 (which also diverged on one of the two Block 2 networks). Neither is free, as the Block 3 rows show.
"""),
("code", r"""
def finding(name, block, metric):
    # mean over seeds of one metric of one variant
    return sensitivity.variant_findings(name, block)[metric][0]

def show_tables(block, names, titles):
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 4), layout="constrained")
    for ax, name, title in zip(axes, names, titles):
        plots.plot_success_table(ax, sensitivity.variant_mean(name, block), trained_mask(block), title)
    plots.plot_success_table(axes[-1], paper_table(block, "hue-linear"), trained_mask(block), "paper (%)")

show_tables("1", ["shipped", "recognition-30", "area-ahead"], ["shipped (%)", "recognition stopped at 30 (%)", "area ahead of the robot (%)"])
for name in ("shipped", "recognition-30", "recognition-100", "area-ahead"):
    print(f"{name:16s} cyan +-18: {finding(name, '1', 'cyan +-18'):3.0f}%   cyan +-30: {finding(name, '1', 'cyan +-30'):3.0f}%")
"""),
("code", r"""
shipped_30, early_18, early_30 = finding("shipped", "1", "cyan +-30"), finding("recognition-30", "1", "cyan +-18"), finding("recognition-30", "1", "cyan +-30")
assert early_30 < 0.5 * shipped_30 and early_30 < early_18 - 20  # early-stopped recognition: the decay returns
assert finding("recognition-30", "1", "trained") > 80  # ... and the trained cell keeps its success
assert finding("recognition-100", "1", "cyan +-30") > 60  # 100 iterations: mostly gone again
early_moveto, shipped_moveto = (100 * sensitivity.variant_mean(n, "1")[0] for n in ("recognition-30", "shipped"))
print(f"moveto row: shipped {shipped_moveto.min():.0f}-{shipped_moveto.max():.0f}%, recognition stopped at 30 {early_moveto.min():.0f}-{early_moveto.max():.0f}%")
assert early_moveto.min() >= 10 and shipped_moveto.max() < 10  # ... but early recognition lifts the moveto row
assert finding("area-ahead", "1", "cyan +-30") < 40
flat = [r["variant"] for r in rows if r["block1"] and r["block1"]["diverged"] < r["block1"]["seeds"] and r["block1"]["cyan +-30"][0] > 60]
print("variants that keep cyan +-30 above 60%:", ", ".join(flat))
"""),
("md", r"""
## Block 2: narrow transfer of moveto, at the price of Block 3

Two choices bring moveto-cyan's transfer to other colours down towards the paper's 18%: a retina that measures only the angular share of each sector (SPEC 3's alternative, which ignores how much of the sector's height the object fills and so how close it is), and a smaller hidden layer, 10 nodes. Both make the network less able to tell, from one colour's examples, how to approach an object of any colour, so the single moveto concept stays closer to cyan. Early-stopped recognition and the placement area ahead of the robot bring it down to about 40%.

But the same settings are the ones under which Block 3's recombination collapses: with the angular retina or 10 hidden nodes, the five untrained moveto colours succeed in only a few percent of the scenes (next section). In this grid, a Block 2 as narrow as the paper's and a Block 3 that recombines do not come together.
"""),
("code", r"""
show_tables("2", ["shipped", "retina-angular", "area-ahead"], ["shipped (%)", "angular retina (%)", "area ahead of the robot (%)"])
for name in ("shipped", "retina-angular", "area-ahead", "recognition-30"):
    print(f"{name:16s} moveto, other colours: {finding(name, '2', 'moveto others'):3.0f}%   orient+0-cyan: {finding(name, '2', 'orient+0 cyan'):3.0f}%")
"""),
("code", r"""
narrow = [r["variant"] for r in rows if r["block2"] and r["block2"]["diverged"] < r["block2"]["seeds"] and r["block2"]["moveto others"][0] < 35]
print("variants with moveto-other-colours below 35% in Block 2:", ", ".join(narrow))
assert {"retina-angular", "h-10"} <= set(narrow)
assert finding("shipped", "2", "moveto others") > 2 * finding("retina-angular", "2", "moveto others")
both = [n for n in narrow if sensitivity.variant_findings(n, "3") and finding(n, "3", "moveto untrained worst") > 50]
print("... of them, with every Block 3 moveto colour above 50% on average:", both or "none")
assert not both  # the trade-off: narrow Block 2 transfer costs Block 3
"""),
("md", r"""
## Block 3: what recombination needs

Block 3 is the most sensitive block. Three choices of the world break it: the angular-only retina, dropping the clear-path corridor, and the placement area ahead of the robot. The first two repeat what a prototype of this kit found (SPEC 8): an untrained moveto colour then finds its target and drives into the dummy, or stops short. The network's size matters as well: with 4 PB nodes, or 10 or 40 hidden nodes, single networks fail a colour almost completely.

Three choices make recombination robust on both seeds, every untrained moveto colour above 80%: objects allowed closer to the robot (30 cm instead of 50 cm), a larger concept space (10 PB nodes), and fewer learning iterations (10,000 instead of the paper's 30,000). None of them changes Blocks 1 and 2 much. The shipped settings sit in between: a good mean, with single networks failing a colour (the worst colour per seed is printed below). That stopping training earlier helps suggests that the long run of the paper's rule, which works at the edge of stability (chapter 2), can carry a network on into a solution that has lost a colour; two seeds cannot show more than a hint. The seed-to-seed spread of the shipped networks, from 2% to 96% at the worst colour, is a reminder of how little two seeds decide.
"""),
("code", r"""
for row in rows:
    f = row["block3"]
    if f is None or f["diverged"] == f["seeds"]:
        continue
    per_seed = sensitivity.load_variant(row["variant"], "3")
    worst = [f"{100 * t[0, 1:].min():3.0f}" for t in per_seed.values() if t is not None]
    print(f"{row['variant']:16s} untrained moveto mean {f['moveto untrained mean'][0]:3.0f}%, worst colour per seed: {' '.join(worst)}")
"""),
("code", r"""
for name in ("near-30", "pb-10", "iterations-10k"):
    worst = [t[0, 1:].min() for t in sensitivity.load_variant(name, "3").values()]
    assert len(worst) == 2 and min(worst) > 0.8, name  # every untrained moveto colour above 80%, both seeds
for name in ("retina-angular", "no-corridor", "area-ahead"):
    assert finding(name, "3", "moveto untrained mean") < 25, name  # recombination collapses
"""),
("md", r"""
## The harder Block 4: interpolation in hue

SPEC 5's harder variant of Block 4 withholds every orientto-blue interaction; all other colours are trained at three offsets (and all six moveto interactions, as before). Blue then has to be reached between its neighbours on the colour circle, cyan and magenta, each 60° away. Three networks with the shipped settings (`python -m snnpb what-it-takes --hard`, 280 scenes), beside Block 4 as shipped and the paper's Fig. 8.
"""),
("code", r"""
hard = sensitivity.hard_tables()
hard_mean = np.mean([t for t in hard.values() if t is not None], axis=0)
block4 = mean_table(load_results(PRETRAINED), "4", "hue-linear")
fig, axes = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
plots.plot_success_table(axes[0], hard_mean, trained_mask("4-hard"), f"harder Block 4: mean of {len(hard)} seeds (%)")
plots.plot_success_table(axes[1], block4, trained_mask("4"), "Block 4 as shipped (%)")
plots.plot_success_table(axes[2], paper_table("4", "hue-linear"), trained_mask("4"), "paper, Block 4 (%)")
blue = 100 * hard_mean[1:, 0]
print("harder Block 4, orientto-blue at -30 -18 +0 +18 +30:", " ".join(f"{v:3.0f}" for v in blue))
print("Block 4 as shipped, the same cells:              ", " ".join(f"{v:3.0f}" for v in 100 * block4[1:, 0]))
untrained = ~trained_mask("4-hard")
print(f"harder Block 4, every untrained cell: {100 * hard_mean[untrained].min():.0f}-{100 * hard_mean[untrained].max():.0f}%, "
      f"mean {100 * hard_mean[untrained].mean():.0f}%")
"""),
("code", r"""
assert len(hard) == 3
assert hard_mean[untrained].min() > 0.6  # every untrained cell, blue included, above 60% on the mean
assert blue.mean() < 100 * block4[1:, 0].mean()  # withholding blue costs the blue column something
"""),
("md", r"""
Blue survives being withheld: its orientto cells reach 68-91% on the mean of the three networks, below Block 4's 89-95% for the same cells when two of them are trained, but well above chance, and every other untrained cell stays at 87-97%. Single networks have weaker blue cells (47% and 50% at the lowest). A prototype of this kit, with 6,000 instead of 30,000 learning iterations, had left the blue column at 5-78% (SPEC 5).

## What it takes, in sum

| finding (hue + linear) | shipped | brought closer to the paper by | at the cost of |
|---|---|---|---|
| Block 1: transfer falls with offset distance | does not hold | recognition stopped after 30 iterations (same networks); placement area ahead of the robot; α = 4 | the area ahead and α = 4 break Block 3; early recognition falls short of the best concept vector |
| Block 2: moveto-cyan transfers little to other colours | does not hold (67%, paper 18%) | angular retina, 10 hidden nodes (22-31%) | Block 3's recombination collapses |
| Block 3: every untrained moveto colour works, in every network | on the mean only | objects closer (30 cm); 10 PB nodes; 10,000 learning iterations: every colour above 80% on both seeds | none visible in Blocks 1 and 2 |

The reproduction keeps its shipped settings. No single choice brings all three findings to the paper's, and the choices that narrow Block 2's transfer are exactly the ones that break Block 3's recombination. The settings have to be chosen once, for all blocks: picking a different world or network per block would make each table look like the paper's and explain nothing.

Three leads for a future run of the whole reproduction, each to be applied to all blocks at once: 10 PB nodes, objects allowed nearer the robot, and 10,000 learning iterations all made Block 3 robust here without a visible cost elsewhere. Whether Block 4's result and the dissection of chapters 8-11 survive the change is not known until the 36 networks are trained again. Converged recognition stays: SPEC 9 asks what a trained network *can* do. The paper's Block 1 and 2 tables are best read as what its recognition found, which may be less than that.

## Summary

- The paper's decay of transfer with offset distance (Block 1) appears in our networks when recognition is stopped early; with a converged recognition they transfer to every offset.
- Narrow transfer of moveto across colours (Block 2) and recombination in Block 3 pull in opposite directions in every setting tried: the retina's coverage measure and the hidden layer's size trade one for the other.
- Recombination in Block 3 needs the area retina and the clear-path corridor, and becomes robust across seeds with 10 PB nodes, nearer objects or 10,000 learning iterations.
- Withholding every orientto-blue in Block 4 leaves blue at 68-91%: the network interpolates in hue, if less well than it combines trained parts.
"""),
]
finish(str(BOOK / "15_what_it_takes.ipynb"), cells)
