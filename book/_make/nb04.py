import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import setup_cells, figure_cell, finish
cells = [
("md", r"""
# 4. Block 2: from moveto to orientto, and not back

**What you will learn**
- what a network trained only on moveto-cyan can do with the other 35 interactions (Fig. 6 of {cite:t}`sugita2011`);
- why driving up to an object contains turning towards it, but not the other way round, and how that shows up as an asymmetry between Blocks 1 and 2;
- how the motor code (linear or Gaussian) decides whether the skill transfers at all.

## The experiment

Block 2 teaches the single interaction moveto-cyan: drive up to the cyan object and stop in front of it. A moveto episode begins by turning the robot towards the target, the same pivoting that orientto+0 consists of, and then adds forward driving. If the network keeps those two parts apart, a concept vector that switches the forward part off should turn moveto-cyan into orientto-cyan+0. Chapter 3 tested the opposite direction: orientto-cyan+0 alone gave almost no moveto.

As in chapter 3, the tables are read from `snnpb/pretrained/` (three networks per setup, seeds 0-2), and each setup gets the four-panel comparison (ours, paper, chance, difference; pale cells are not more than 5 points above the still robot) and the three networks one by one.
"""),
*setup_cells("2"),
("md", r"""
## Hue + linear
"""),
figure_cell("hue-linear"),
("md", r"""
The trained cell reaches 99% (paper: 87%), and orientto-cyan+0, never taught, 80%: exactly the paper's 80%. The moveto skill has become a turning skill once the forward drive is taken away. Beyond that cell our networks again transfer much more than the paper's. The other offsets of cyan reach 32-76% (paper: 2-30%), and moveto to the other colours 40-83% (paper: 3-38%; orange, the colour furthest from cyan on the hue circle, is at 83%). The three networks differ by up to 89 points in a cell.
"""),
("code", r"""
def block2_numbers(setup):
    m = mean[setup]
    near = m[1:, 1]  # the orientto cells of cyan, offsets -30 .. +30
    print(f"{setup}: moveto-cyan {100 * m[0, 1]:.0f}%, orientto-cyan+0 {100 * m[3, 1]:.0f}%, "
          f"orientto-cyan at the other offsets {[round(100 * v) for v in np.delete(near, 2)]}, "
          f"moveto of the other colours {100 * np.delete(m[0], 1).min():.0f}-{100 * np.delete(m[0], 1).max():.0f}%")
    return m

m = block2_numbers("hue-linear")
assert m[0, 1] > 0.9 and m[3, 1] > 0.7  # trained, and the transfer to orientto-cyan+0
assert np.delete(m[0], 1).min() > 0.3  # moveto carries to every colour: much more than in the paper
"""),
("md", r"""
## RGB + linear
"""),
figure_cell("rgb-linear"),
("md", r"""
The RGB networks show the same main effect, orientto-cyan+0 at 81% from moveto-cyan alone (paper: 85%). Their moveto transfer to other colours follows the RGB neighbourhood better: blue and green, which share a channel with cyan (0, 1, 1), reach 62-65%, yellow 37%, orange and magenta 13-24%.
"""),
("code", r"""
m_rgb = block2_numbers("rgb-linear")
assert m_rgb[0, 1] > 0.9 and m_rgb[3, 1] > 0.7
assert min(m_rgb[0, 0], m_rgb[0, 2]) > max(m_rgb[0, 3:])  # moveto: the colours sharing a channel with cyan first
"""),
("md", r"""
## Hue + Gaussian
"""),
figure_cell("hue-gaussian"),
("md", r"""
With the Gaussian motor code (trained with $\alpha = 0.5$, as in chapter 3) moveto-cyan is learned just as well, 99%, but orientto-cyan+0 is at 1%, below the still robot's 7%, as in the paper (3%). The skill no longer splits into turning and driving. What does carry over is moveto itself, to the neighbouring colours blue (59%) and green (73%; paper: 29% and 31%). A few orientto cells are reached by single networks (orientto-cyan+18: 99% in one, 0% and 8% in the other two), which is what the large ranges in the last panel show.
"""),
("code", r"""
m_g = block2_numbers("hue-gaussian")
assert m_g[0, 1] > 0.9 and m_g[3, 1] < floor[3, 1]  # learned, but no transfer to orientto-cyan+0
assert min(m_g[0, 0], m_g[0, 2]) > 0.5  # moveto still carries to the neighbouring colours
"""),
("md", r"""
## The asymmetry

Put the two single-interaction blocks side by side. Left: Block 2 was trained on moveto-cyan; how well does it do orientto-cyan+0? Right: Block 1 was trained on orientto-cyan+0; how well does it do moveto-cyan? Bars are our means, dots the three networks, black ticks the paper, grey ticks the still robot.
"""),
("code", r"""
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True, layout="constrained")
plots.plot_cells_by_setup(axes[0], "2", [(0, 1), (3, 1)], results, chance)
axes[0].set_title("Block 2: trained moveto-cyan")
plots.plot_cells_by_setup(axes[1], "1", [(3, 1), (0, 1)], results, chance)
axes[1].set_title("Block 1: trained orientto-cyan+0")
for setup in plots.SETUP_TITLES:
    forward = reproduction.mean_table(results, "2", setup)[3, 1]  # moveto-cyan -> orientto-cyan+0
    backward = reproduction.mean_table(results, "1", setup)[0, 1]  # orientto-cyan+0 -> moveto-cyan
    print(f"{setup:12s}: moveto -> orientto {100 * forward:.0f}%, orientto -> moveto {100 * backward:.0f}%")
"""),
("md", r"""
With either linear code the transfer runs one way. A network taught moveto-cyan does orientto-cyan+0 in about 80% of the scenes; a network taught orientto-cyan+0 does moveto-cyan in at most 7%. That is the asymmetry the paper points out. Driving up to an object requires turning towards it, so a concept vector can switch off the part that drives and keep the part that turns. Turning on the spot contains no driving that could be switched on. With the Gaussian code neither direction works.
"""),
("code", r"""
for setup in ("hue-linear", "rgb-linear"):
    assert reproduction.mean_table(results, "2", setup)[3, 1] > 0.7 > 0.1 > reproduction.mean_table(results, "1", setup)[0, 1]
assert reproduction.mean_table(results, "2", "hue-gaussian")[3, 1] < 0.1 and reproduction.mean_table(results, "1", "hue-gaussian")[0, 1] < 0.1
"""),
("md", r"""
## What holds and what does not

| finding (SPEC 12) | hue + linear | RGB + linear | hue + Gaussian |
|---|---|---|---|
| moveto-cyan high (paper 87 / 89 / 90%) | holds, 99% | holds, 98% | holds, 99% |
| transfer to orient+0-cyan (paper 80 / 85 / 3%) | holds, 80% | holds, 81% | absent, 1%, as in the paper |
| much weaker with the Gaussian code | – | – | holds |
| moveto → orientto but not back (asymmetry) | holds: 80% against 7% | holds: 81% against 1% | neither direction |

Where we differ from Fig. 6 is, again, breadth. Our linear networks also carry moveto to the other colours (40-83% with hue, 13-65% with RGB) and orientto to the other offsets of cyan, far beyond the paper's numbers. The Gaussian networks carry moveto to the two neighbouring colours. As in chapter 3, the three networks of a setup disagree strongly about these extra cells, which suggests they depend on details of a network that the training data do not pin down.

## Summary

- A single moveto interaction teaches the network to turn: with a linear motor code, orientto-cyan+0 is imitated at about 80% without ever being shown.
- The reverse transfer, from orientto to moveto, does not happen. This is the paper's asymmetry: the richer skill contains the poorer one.
- The Gaussian motor code learns moveto-cyan just as well but does not split it into turning and driving, so no orientto transfer appears.
- {doc}`Chapter 15 <15_what_it_takes>` looks for what narrows moveto's transfer to other colours to the paper's level: an angular-only retina or a smaller hidden layer does, and both break Block 3.

Next: Block 3, where a type and a colour taught separately must be combined.
"""),
]
finish(str(BOOK / "04_block2_asymmetry.ipynb"), cells)
