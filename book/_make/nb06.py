import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import setup_cells, figure_cell, finish
cells = [
("md", r"""
# 6. Block 4: 21 interactions, and the other 15 for free

**What you will learn**
- how a network trained on 21 of the 36 interactions does on the 15 it never saw (Fig. 8 of {cite:t}`sugita2011`);
- which 21: the paper's Fig. 2 is lost, and the kit uses a reconstruction that fits what the text says;
- what the final bearing of the robot says about the orientto scenes that fail;
- what Algorithm 1's learning curve looks like on the largest block.

## The experiment

Block 4 trains all six moveto interactions and 15 orientto ones. The paper's Fig. 2, which listed them, has not survived; its text only fixes that orientto-cyan-30 and orientto-cyan+18 were untrained and that orientto-blue (at offset 0) was never taught. The kit's reconstruction trains every offset with three colours and every colour with two or three offsets:

| colour  | trained orientto offsets |
|---------|--------------------------|
| blue    | −30, +18                 |
| cyan    | −18, 0, +30              |
| green   | −30, 0, +18              |
| yellow  | −30, −18, +30            |
| orange  | −18, +18                 |
| magenta | 0, +30                   |

Each untrained orientto cell therefore has its colour trained at other offsets and its offset trained with other colours: a test of combining the two. The paper shows Block 4 for the two hue setups only; it has no RGB + linear table. Figures as in the chapters before: ours, paper, chance, difference (pale cells: not more than 5 points above the still robot), then the three networks one by one.
"""),
*setup_cells("4"),
("md", r"""
## Hue + linear
"""),
figure_cell("hue-linear"),
("code", r"""
from snnpb.interactions import ALL_INTERACTIONS

def block4_numbers(setup):
    m = mean[setup]
    worst = ALL_INTERACTIONS[np.where(trained, np.inf, m).argmin()].label
    print(f"{setup}: trained {100 * m[trained].min():.0f}-{100 * m[trained].max():.0f}%, untrained {100 * m[~trained].min():.0f}-"
          f"{100 * m[~trained].max():.0f}% (mean {100 * m[~trained].mean():.0f}%), weakest untrained cell {worst}")
    return m

m = block4_numbers("hue-linear")
assert m[trained].min() > 0.85
assert m[~trained].min() > 0.73  # SPEC 12: every untrained cell above 73%
"""),
("md", r"""
Every cell works. The 15 untrained cells are at 81-95%, 90% on average, above the paper's 73-89% for the same cells (Fig. 8(a)) and as high as the trained ones (88-100%). All three networks agree (range panel). The weakest untrained cell, orientto-magenta-30 at 81%, sits in the corner of the table whose colour is trained only at 0 and +30.
"""),
("md", r"""
## RGB + linear (no table in the paper)
"""),
figure_cell("rgb-linear"),
("code", r"""
m_rgb = block4_numbers("rgb-linear")
assert m_rgb[trained].min() > 0.85 and m_rgb[~trained].min() > 0.73
"""),
("md", r"""
The RGB code does as well: untrained cells at 77-95%, 90% on average. Its weakest cell, orientto-green+30 at 77%, comes from one network (seed 2) at 45%; the other two reach it in 92-93% of the scenes. The paper shows no RGB table for Block 4.
"""),
("md", r"""
## Hue + Gaussian
"""),
figure_cell("hue-gaussian"),
("code", r"""
m_g = block4_numbers("hue-gaussian")
assert m_g[trained].min() > 0.8 and m_g[~trained].min() > 0.73
"""),
("md", r"""
With the Gaussian motor code (trained with $\alpha = 0.5$) the picture is the same: untrained cells at 82-95%, 89% on average (paper, Fig. 8(b): 81-96%). In Blocks 2 and 3 the Gaussian code blocked transfer between the interaction types. Here, with every moveto and most of the orientto skills taught, there is nothing left that would have to come from another type, and the code no longer matters. The weakest untrained cell, orientto-magenta-18 at 82%, is again in the magenta column.
"""),
("md", r"""
## Where orientto goes wrong: the final bearing

A success percentage hides *how* the robot fails. For every orientto cell the result files also store the median, over the 280 test scenes, of the final bearing error $|\theta - \varphi|$ at the end of the episode; the test's tolerance is 6°. Below: that median for each cell (median over the three networks; bold where it exceeds 6°), and each cell's error against its success rate.
"""),
("code", r"""
errors = {}
fig, axes = plt.subplots(2, 3, figsize=(13, 8), layout="constrained", gridspec_kw={"height_ratios": [1, 0.9]})
for n, (setup, title) in enumerate(plots.SETUP_TITLES.items()):
    per_seed = reproduction.load_cell_metric("median_abs_bearing_error_deg", BLOCK, setup, folder)
    errors[setup] = np.median(np.stack([per_seed[k] for k in sorted(per_seed)]), axis=0)
    plots.plot_bearing_error_table(axes[0, n], errors[setup], trained, f"{title}: median final |error| [°]")
    plots.plot_error_against_success(axes[1, n], errors[setup], mean[setup], trained)
    axes[1, n].set_title(f"{title}: orientto cells")
    print(f"{setup:12s}: median bearing error of the untrained orientto cells {np.median(errors[setup][1:][~trained[1:]]):.1f}°, "
          f"largest {np.max(errors[setup][1:][~trained[1:]]):.1f}°")
"""),
("md", r"""
Every orientto cell of every setup ends, in the median scene, within 4° of the asked bearing, well inside the tolerance. The remaining failures (5-23% of the scenes per untrained cell) are therefore individual scenes, not a steady bias of the whole cell; the prototype's trouble with a cell that settled 6° off (SPEC 5) has not come back with the full 30,000 iterations. Errors tend to grow with the size of the offset, from about 1° in the 0° row to 1-3° in the ±30° rows. Magenta at −30° and −18°, where magenta has no trained offset nearby, has the largest medians (3-4°). The cells with the largest errors are also among those with the lowest success rates.
"""),
("code", r"""
for setup in plots.SETUP_TITLES:
    assert np.nanmax(errors[setup][1:]) < 6.0  # every orientto cell's median inside the tolerance
    untrained_orientto = ~trained[1:]
    worst = np.argsort(errors[setup][1:][untrained_orientto])[-3:]  # the three cells with the largest error
    assert mean[setup][1:][untrained_orientto][worst].mean() < mean[setup][1:][untrained_orientto].mean()
"""),
("md", r"""
## The learning curves

Each checkpoint stores the error $E$ of Algorithm 1 every 10 iterations. All nine Block 4 networks:
"""),
("code", r"""
from pathlib import Path
from snnpb.checkpoint import load_checkpoint
from snnpb.reproduction import network_name

curves, final = {}, {}
for setup, title in plots.SETUP_TITLES.items():
    for seed in sorted(results.get((BLOCK, setup), {})):
        _, _, meta, curve = load_checkpoint(Path(folder) / f"{network_name(BLOCK, setup, seed)}.pt", setup=setup)
        curves.setdefault(title, []).append(curve)
        final.setdefault(setup, []).append(float(curve["error"][-1] / curve["error"][0]))
fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
plots.plot_learning_curves(ax, curves)
ax.set_title("Block 4: Algorithm 1, 30,000 iterations, three seeds per setup")
print({setup: [f"{r:.3f}" for r in ratios] for setup, ratios in final.items()}, "(final error / initial error)")
"""),
("md", r"""
Algorithm 1 removes most of the error in the first 2,000 iterations, by a factor of 50 or more; the last 28,000 take off only another 8-14%. The RGB networks show short spikes late in training, where the momentum rule overshoots, and recover within a few iterations. The Gaussian networks end at a higher $E$, but $E$ is not comparable across setups: their output layer has 10 nodes (a population code for each wheel) instead of the 2 wheel speeds.
"""),
("code", r"""
for setup, ratios in final.items():
    assert max(ratios) < 0.02  # E falls by more than a factor of 50 in every network
"""),
("md", r"""
## What holds and what does not

| finding (SPEC 12) | hue + linear | RGB + linear (no paper table) | hue + Gaussian |
|---|---|---|---|
| every untrained cell above 73% (paper: hue + linear 73-89%, hue + Gaussian 81-96%) | holds: 81-95% | holds: 77-95% | holds: 82-95% |

This is the block in which the reproduction comes closest to the paper, and it even does a little better than Fig. 8(a). Two caveats. First, the 21 trained interactions are the kit's reconstruction of the lost Fig. 2, not necessarily the paper's set; any design that covers every colour and every offset with a few trained cells might do as well. Second, the variant that withholds every orientto-blue is a harder test of interpolating between colours; it is not part of this reproduction.

## Summary

- Trained on 21 interactions that cover every colour and every offset, the network imitates the other 15 at 77-95% in every setup; the paper's Fig. 8 reports 73-96%.
- The orientto failures that remain are scattered scenes: the median final bearing error of every cell is below 4°.
- With enough of the grid trained, the motor code stops mattering: the Gaussian networks, which blocked transfer between types in Blocks 2 and 3, do as well as the linear ones here.

Next: all setups of all blocks side by side.
"""),
]
finish(str(BOOK / "06_block4_compositionality.ipynb"), cells)
