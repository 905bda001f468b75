import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import finish
cells = [
("md", r"""
# 7. Three encodings, four blocks

**What you will learn**
- how the choice of retina code (hue or RGB) and of motor code (linear or Gaussian) changes what each block transfers, all in one place;
- one number per block and setup that summarises the transfer, beside the paper's;
- which differences between the encodings the reproduction confirms.

## The setups

The network sees each of the nine retina sectors either as (coverage, cos H, sin H), a code in which neighbouring hues are neighbours, or as (coverage, R, G, B). It drives either with two linear output nodes, the wheel speeds themselves, or with a Gaussian population code over each wheel's speed, in which a speed is a bump of activity across several nodes (chapter 2). {cite:t}`sugita2011` report Blocks 1 and 2 under all three setups and Blocks 3 and 4 under the two hue setups only; they show no RGB + linear table for Blocks 3 and 4.

Chapters 3-6 go through the blocks one at a time. Here each block is one figure: our mean tables (three networks each) in the top row, the paper's below; framed cells were trained, pale cells are not more than 5 points above a robot that never moves.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import plots
from snnpb.reproduction import PRETRAINED, load_chance, load_results
"""),
("code", r"""
RETRAIN = False  # True: train and evaluate all 36 networks anew (over an hour on 2 cores), in a temporary folder
folder = PRETRAINED
if RETRAIN:
    import tempfile
    from snnpb.reproduction import reproduce
    folder = tempfile.mkdtemp(prefix="snnpb-reproduction-")
    reproduce(folder=folder, progress=False)
results, chance = load_results(folder), load_chance(folder)
for block in "1234":
    print(f"Block {block}: " + ", ".join(f"{setup} {len(results.get((block, setup), {}))}" for setup in plots.SETUP_TITLES) + " networks")
print("chance tables for seeds", sorted(chance))
"""),
("md", r"""
## Block 1: one orientto interaction
"""),
("code", r"""
fig = plots.plot_setup_overview("1", results, chance)
"""),
("md", r"""
All three setups learn the trained cell equally well (90-94%); they differ in what else they get. Both linear codes carry the skill to every offset of cyan, and the hue code also carries it, patchily, to the other colours. The RGB code carries less of it to other colours. The Gaussian code keeps it to orient+0 of the two neighbouring colours. The paper's Fig. 5 has the same ordering with smaller numbers: RGB a little weaker across colours, Gaussian weaker across offsets (chapter 3).

## Block 2: one moveto interaction
"""),
("code", r"""
fig = plots.plot_setup_overview("2", results, chance)
"""),
("md", r"""
Both linear codes split moveto-cyan into a turning part and a driving part: orientto-cyan+0 is imitated at about 80% without training, as in the paper. The Gaussian code does not split it (1%). Under every code, moveto itself spreads to other colours, in our networks much more than in the paper's. With RGB it spreads first to blue and green, which share a channel with cyan (chapter 4).

## Block 3: moveto-blue and every orientto+0
"""),
("code", r"""
fig = plots.plot_setup_overview("3", results, chance)
"""),
("md", r"""
Under both linear codes moveto recombines with the colours taught by orientto+0 (mean 83% and 77% over the five untrained colours). Under the Gaussian code it does not (28%), and what is left follows the hue circle around blue (chapter 5). The paper has no RGB table here; our RGB networks behave like the hue networks, with more complete failures of single colours in single networks.

## Block 4: 21 of 36
"""),
("code", r"""
fig = plots.plot_setup_overview("4", results, chance)
"""),
("md", r"""
With 21 of the 36 cells trained, the three setups are indistinguishable: every untrained cell is at 77-95%, and the Gaussian code does as well as the linear ones (chapter 6). In the paper, the Gaussian networks even do a little better here than the linear ones.

## One number per block and setup

The mean success over the untrained cells of a table, beside the paper's, and the share of untrained cells whose mean is more than 5 points above chance:
"""),
("code", r"""
rows = plots.block_summary(results, chance)
print("block  setup          seeds  trained  untrained (lowest)  above chance  paper untrained")
for r in rows:
    paper = "   –" if r["paper_untrained"] is None else f"{100 * r['paper_untrained']:4.0f}"
    print(f"  {r['block']}    {r['setup']:13s}  {r['seeds']}      {100 * r['trained']:4.0f}     {100 * r['untrained']:4.0f} ({100 * r['untrained_min']:3.0f})"
          f"          {100 * r['above_chance']:4.0f}%        {paper}")
fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
ax.set_title("untrained cells: ours (bars, mean of three networks) and the paper (black ticks)")
_ = plots.plot_block_summary(ax, rows)
"""),
("md", r"""
Three patterns run through the table.

- **The more of the grid is trained, the more transfers**, in every setup: the untrained cells go from 7-33% on average in Block 1 to about 90% in Block 4.
- **In Blocks 1-3, hue + linear transfers most, RGB + linear less, hue + Gaussian least** (which of these differences are larger than the noise: below). The paper has the same order where it shows all three (Block 1; in Block 2 its RGB networks are slightly ahead of its hue networks). The Gaussian code's deficit is largest exactly where a skill must cross from one interaction type to the other (Blocks 2 and 3), which is the paper's point about it. In Block 4 the deficit disappears.
- **With few trained cells our linear networks transfer more than the paper's**, 1.5 to 3.5 times as much on average (Blocks 1 and 2). From Block 3 on the numbers agree: Block 3 hue + linear 63% against 65%, Block 4 hue + Gaussian 89% against 90%. Our Block 4 hue + linear, at 90%, is above the paper's 80%.

The share of untrained cells above chance makes the same point from below. With the Gaussian code only a quarter to a third of the cells of Blocks 1 and 2 beat a robot that never moves; from Block 3 on, every cell of every setup does.
"""),
("code", r"""
u = {(r["block"], r["setup"]): r["untrained"] for r in rows}
for block in "123":
    assert u[block, "hue-linear"] > u[block, "rgb-linear"] > u[block, "hue-gaussian"]
for setup in plots.SETUP_TITLES:
    assert u["1", setup] < u["3", setup] < u["4", setup] and u["4", setup] > 0.85
paper = {(r["block"], r["setup"]): r["paper_untrained"] for r in rows}
assert all(u[b, s] > paper[b, s] + 0.05 for b in "12" for s in ("hue-linear", "rgb-linear"))  # broader than the paper
assert abs(u["3", "hue-linear"] - paper["3", "hue-linear"]) < 0.05 and abs(u["4", "hue-gaussian"] - paper["4", "hue-gaussian"]) < 0.05
assert all(r["above_chance"] == 1.0 for r in rows if r["block"] in "34")
"""),
("md", r"""
## Which differences between setups are larger than the noise

Three networks per setup are few. For each block, the cell below compares the mean over the untrained cells between two setups, network by network: the difference with its 95% interval (Welch, over the three networks of each setup, so it contains both the seed-to-seed spread and each network's scene noise; `snnpb.intervals.compare_groups`).
"""),
("code", r"""
from snnpb import intervals
from snnpb.interactions import trained_mask
from snnpb.reproduction import seed_tables

pairs = [("hue-linear", "rgb-linear"), ("hue-linear", "hue-gaussian"), ("rgb-linear", "hue-gaussian")]
beyond = {}
for block in "1234":
    for a, b in pairs:
        d, lo, hi, sig = intervals.compare_groups(seed_tables(results, block, a), seed_tables(results, block, b), ~trained_mask(block))
        beyond[block, a, b] = sig
        print(f"Block {block}: {a} - {b}: {intervals.format_interval(d, lo, hi)} points, {'beyond the noise' if sig else 'within the noise'}")
"""),
("md", r"""
The ordering is firm where the networks agree with each other: the Gaussian code transfers less than either linear code in Blocks 1 and 2, and less than RGB in Block 3, beyond the noise. Hue ahead of RGB is beyond the noise only in Block 2. In Block 3 the hue networks swing so much between seeds (one of them fails a colour almost completely, chapter 5) that neither of their differences is established, and in Block 4 the three setups are the same within ±6 points.
"""),
("code", r"""
assert all(beyond[b, "hue-linear", "hue-gaussian"] and beyond[b, "rgb-linear", "hue-gaussian"] for b in "12")
assert beyond["3", "rgb-linear", "hue-gaussian"] and beyond["2", "hue-linear", "rgb-linear"]
assert not beyond["1", "hue-linear", "rgb-linear"] and not any(beyond["3", "hue-linear", b] for b in ("rgb-linear", "hue-gaussian"))
assert not any(beyond["4", a, b] for a, b in pairs)
"""),
("md", r"""
## Summary

- Retina code and motor code both matter when little is trained. The hue code, whose neighbouring colours are neighbouring inputs, transfers more than RGB. The linear motor code, which keeps turning and driving separable, transfers much more than the Gaussian one.
- When much is trained (Block 4), the codes stop mattering: every setup imitates the untrained interactions at about 90%.
- The reproduction agrees with {cite:t}`sugita2011` on every qualitative finding, with one exception, in Block 1: with a linear motor code the transfer does not fade along the offsets, nor, beyond the nearest colours, around the hue circle (chapter 3). It disagrees in size where little is trained: our linear networks transfer far more broadly than the paper's in Blocks 1 and 2, and three networks of one setup often disagree with each other by tens of points in a cell.
"""),
]
finish(str(BOOK / "07_encodings.ipynb"), cells)
