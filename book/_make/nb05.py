import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import setup_cells, figure_cell, finish
cells = [
("md", r"""
# 5. Block 3: recombining a type and a colour

**What you will learn**
- what a network trained on moveto-blue and on orientto+0 for all six colours does with moveto of the five other colours, which it never saw (Fig. 7 of {cite:t}`sugita2011`);
- why that is a test of recombination: the *type* moveto was taught with one colour only, the *colours* were taught with the other type only;
- how strongly the result depends on the motor code.

## The experiment

Block 3 trains seven interactions: moveto-blue and orientto-τ+0 for every colour τ. To drive up to a green object, the network has to join what moveto-blue taught it (approaching and stopping) with what orientto-green+0 taught it (which object is the one to turn to). The paper reads the outcome as a learned, sub-symbolic version of a composition rule: interaction = type ⊕ target. The other offsets (±18°, ±30°) are untrained too; they test offset transfer as in chapter 3, now from six colours at once.

The paper shows Block 3 for the two hue setups only; it has no RGB + linear table, so our RGB tables stand alone. Figures as in chapters 3 and 4: ours, paper, chance, difference (pale cells: not more than 5 points above the still robot), then the three networks one by one.
"""),
*setup_cells("3"),
("md", r"""
## Hue + linear
"""),
figure_cell("hue-linear"),
("md", r"""
The seven trained cells are at 89-99%. The five untrained moveto cells, the test of recombination, are at 66-99% on average (paper: 81-91%). One network (seed 1) drives up to every colour in 96-100% of the scenes. The other two each have weak colours, and not the same ones: seed 0 reaches moveto-green in 2% of the scenes and moveto-cyan in 53%, seed 2 moveto-orange in 49% and moveto-yellow in 66%, with their other colours at 96-99%. The untrained orientto offsets come out close to the paper's, 65% at ±18° and 51% at ±30° on average against 68% and 54%.
"""),
("code", r"""
def block3_numbers(setup):
    m = mean[setup]
    print(f"{setup}: moveto-blue {100 * m[0, 0]:.0f}%, orientto+0 {100 * m[3].min():.0f}-{100 * m[3].max():.0f}%, "
          f"untrained moveto {[round(100 * v) for v in m[0, 1:]]}, "
          f"orientto at ±18° {100 * m[[2, 4]].mean():.0f}% and at ±30° {100 * m[[1, 5]].mean():.0f}% on average")
    return m

m = block3_numbers("hue-linear")
assert m[0, 0] > 0.9 and m[3].min() > 0.85  # the trained cells
assert m[0, 1:].min() > 0.6 and m[0, 1:].mean() > 0.8  # moveto recombined with every colour
assert abs(m[[2, 4]].mean() - paper_table(BLOCK, "hue-linear")[[2, 4]].mean()) < 0.1
"""),
("md", r"""
## RGB + linear (no table in the paper)
"""),
figure_cell("rgb-linear"),
("md", r"""
With the RGB code the moveto row is lower and less even, 63-99%. Two of the networks have colours that fail completely (seed 0: cyan 0%, orange 11%; seed 1: yellow 7%), while seed 2 gets all six (89-99%). The mean row therefore stands for mostly near-perfect cells plus a few complete failures. There is no paper table to compare with.
"""),
("code", r"""
m_rgb = block3_numbers("rgb-linear")
tables_rgb = reproduction.seed_tables(results, BLOCK, "rgb-linear")
assert m_rgb[0, 1:].min() > 0.6
assert all((t[0, 1:] < 0.15).sum() <= 2 and (t[0, 1:] > 0.85).sum() >= 3 for t in tables_rgb)  # mostly all or nothing
"""),
("md", r"""
## Hue + Gaussian
"""),
figure_cell("hue-gaussian"),
("md", r"""
With the Gaussian motor code the trained cells are as good (93-98%), but moveto does not recombine with the other colours: 54% for cyan and 34% for magenta, the two colours 60° from blue on the hue circle, and 17-20% for green, yellow and orange. That is close to the paper's 11-53%. No single network does better: the best untrained moveto cell of any of the three is at 66%.
"""),
("code", r"""
m_g = block3_numbers("hue-gaussian")
tables_g = reproduction.seed_tables(results, BLOCK, "hue-gaussian")
assert m_g[0, 0] > 0.85 and m_g[3].min() > 0.85
assert m_g[0, 1:].max() < 0.6 and m_g[0, 1:].mean() < 0.5 * m[0, 1:].mean()  # far lower than hue + linear
assert tables_g[:, 0, 1:].max() < 0.7
"""),
("md", r"""
## The moveto row, setup by setup

The row that carries the finding: moveto for each colour, only blue trained. Bars are our means, dots the three networks, black ticks the paper (hue setups only), grey ticks the still robot, which never passes moveto.
"""),
("code", r"""
fig, ax = plt.subplots(figsize=(11, 4), layout="constrained")
plots.plot_cells_by_setup(ax, BLOCK, [(0, c) for c in range(6)], results, chance)
ax.set_title("Block 3: moveto per colour (only moveto-blue trained)")
for setup in plots.SETUP_TITLES:
    tables = reproduction.seed_tables(results, BLOCK, setup)
    print(f"{setup:12s}: untrained moveto, mean {100 * tables[:, 0, 1:].mean():.0f}%, "
          f"per network {[round(100 * t[0, 1:].mean()) for t in tables]}")
"""),
("md", r"""
The linear motor codes recombine: a network that has driven up to blue objects only, and turned towards every colour, drives up to every colour. The Gaussian code does not, in our networks as in the paper's. Its partial successes broadly follow the hue circle: the nearer a colour is to blue, the better moveto works. That is what a moveto-blue skill widened by colour similarity would give, not a recombination of type and target.
"""),
("code", r"""
untrained_moveto = {setup: reproduction.seed_tables(results, BLOCK, setup)[:, 0, 1:].mean() for setup in plots.SETUP_TITLES}
assert untrained_moveto["hue-linear"] > 0.8 and untrained_moveto["rgb-linear"] > 0.7 and untrained_moveto["hue-gaussian"] < 0.4
near, far = m_g[0, [1, 5]].mean(), m_g[0, [2, 3, 4]].mean()  # 60° from blue (cyan, magenta) vs 120-180°
assert near > far + 0.15
"""),
("md", r"""
## What holds and what does not

| finding (SPEC 12) | hue + linear | RGB + linear (no paper table) | hue + Gaussian |
|---|---|---|---|
| all six moveto high though only blue trained (paper 81-95%) | holds: 66-99%, mean 83% | mostly: 63-99%, mean 77% | – |
| far lower with the Gaussian code (paper 11-53% untrained) | – | – | holds: 17-54% |

Two differences from Fig. 7 need saying. First, the mean row hides how individual networks behave. Within a network most colours recombine almost perfectly and one or two do much worse, and which ones differs from network to network. With three networks per setup, one such failure pulls a mean cell down by up to about 30 points; the paper's numbers may be one network or a mean (the text does not say). Second, with the hue code our moveto-green is the weakest cell (66%, from 96-99% in two networks and 2% in the third), where the paper's weakest is orange. With three networks that is not a difference one can read much into; a prototype of the kit already found Block 3's recombination swinging widely between runs (SPEC 8).

## Summary

- Trained on moveto with one colour and on orientto+0 with all six, a network with a linear motor code drives up to colours it has never approached: type and target are recombined.
- A network gets most colours right and may get one or two wrong; the mean over three networks is at 66-99% (hue) and 63-99% (RGB).
- With the Gaussian motor code the recombination fails, as in the paper; what remains is moveto-blue leaking to nearby hues.
- {doc}`Chapter 15 <15_what_it_takes>` shows what recombination needs (the area retina, the clear-path corridor) and what makes it hold on every network (10 PB nodes, or objects allowed nearer the robot).

Next: Block 4, with 21 trained interactions.
"""),
]
finish(str(BOOK / "05_block3_recombination.ipynb"), cells)
