import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from blocknb import setup_cells, figure_cell, finish
cells = [
("md", r"""
# 3. Block 1: what a single interaction teaches

**What you will learn**
- how to read the success tables of this and the next chapters: our mean over three networks, the paper's table, a robot that never moves, and the spread between the networks;
- how far a network trained on the single interaction orientto-cyan+0 gets on the 35 interactions it never saw, in each of the three setups (Fig. 5 of {cite:t}`sugita2011`);
- which of the paper's observations for Block 1 the reproduction confirms, and which it does not.

## The experiment

Block 1 teaches one interaction: orientto-cyan+0, turn on the spot until the cyan object is straight ahead. Every other cell of the table is a test of transfer. For each of the 36 interactions the frozen network is shown 12 teacher examples, a concept vector is fitted to them (recognition, chapter 2), and the robot is then driven with that vector in 280 fresh scenes. A success in an untrained cell therefore says: some concept vector makes the trained network carry out that interaction, and 12 examples are enough to find it.

The tables come from the result files in `snnpb/pretrained/`, written by `python -m snnpb reproduce`: for each setup (hue or RGB retina code, linear or Gaussian motor code) three networks, seeds 0, 1 and 2, each trained by Algorithm 1 for the paper's 30,000 iterations. This chapter only reads them; set `RETRAIN = True` to train and evaluate the block again.
"""),
*setup_cells("1"),
("md", r"""
## How to read the figures

Each setup gets two figures. The first has four panels: top left, our table, the mean over the three networks; top right, the paper's table for the same setup; bottom left, the chance floor: a robot that never moves, on the same test scenes (mean over the three seeds' scenes); bottom right, ours minus the paper's, in percentage points. Framed cells were trained.

A cell of our table is drawn pale when its mean is not more than 5 points above chance. The still robot passes no moveto scene, since every target starts at least 50 cm away, but it passes an orientto scene whenever the target happens to start within 6° of the asked bearing: 5-13% of the scenes, depending on the offset.

The second figure shows the three networks one by one and, last, the range between the best and the worst of them in each cell.

A line under the figures counts the cells where our mean differs from the paper's by more than the noise: the 95% interval of each difference combines the spread between our three networks with the paper's own sampling noise (taken as 280 scenes, like ours). With three networks that interval is wide, so only large differences count; `snnpb.intervals` has the details, and chapter 13 uses the same intervals.

## Hue + linear
"""),
figure_cell("hue-linear"),
("md", r"""
The trained cell reaches 90% (the paper: 89%), and moveto stays low, 7% at most (the paper has 0 throughout; the still robot, too, never passes moveto). The large difference is the breadth of the transfer. The whole cyan column, every offset, is at 69-90%, where the paper's falls to 45-56% at ±18° and to 4-17% at ±30°. The other colours get 7-47% (mean over the networks), most of it well above chance, against 2-53% in the paper, most of them below 25%. And the three networks disagree about *which* of those cells work: orientto-orange+0, for instance, is at 5% in one network and at 75% in another (range panel).

The cell below prints these numbers for each setup and checks them.
"""),
("code", r"""
def block1_numbers(setup):
    m = mean[setup]
    others = np.delete(m[1:], 1, axis=1)  # orientto cells of the five untrained colours
    print(f"{setup}: orientto-cyan+0 {100 * m[3, 1]:.0f}%, moveto row at most {100 * m[0].max():.0f}%, "
          f"other offsets of cyan {100 * np.delete(m[1:, 1], 2).min():.0f}-{100 * np.delete(m[1:, 1], 2).max():.0f}%, "
          f"other colours' orientto {100 * others.mean():.0f}% on average")
    return m, others

m, others = block1_numbers("hue-linear")
assert m[3, 1] > 0.85 and m[0].max() < 0.1
assert np.delete(m[1:, 1], 2).min() > 0.6 and others.mean() > 2 * floor[1:].mean()
"""),
("md", r"""
## RGB + linear
"""),
figure_cell("rgb-linear"),
("md", r"""
With the RGB retina code the trained cell reaches 92% (paper: 99%). The cyan column again transfers, 81-92% except at -30° (54%), and again far more than in the paper (5-49%). Transfer to the other colours is weaker than with the hue code, 28% or less per colour on average, with 12 of the 35 untrained cells not clearly above chance; the paper, too, finds the RGB code's transfer across colours somewhat weaker. moveto remains low (15% at most, against the paper's 0).
"""),
("code", r"""
m_rgb, others_rgb = block1_numbers("rgb-linear")
assert m_rgb[3, 1] > 0.85 and m_rgb[0].max() < 0.2
assert np.delete(m_rgb[1:, 1], 2).min() > 0.5 and others_rgb.mean() < others.mean()
"""),
("md", r"""
## Hue + Gaussian
"""),
figure_cell("hue-gaussian"),
("md", r"""
The Gaussian motor code changes the picture. The trained cell is as good as before, 94% (paper: 91%; these networks were trained with the smaller step size $\alpha = 0.5$, since $\alpha = 2$ diverges with this code, see `snnpb.learning.PAPER_ALPHA`). But the skill now spreads only along its own row, to the neighbouring colours blue (46%) and green (48%), just as in the paper (36% and 60%). The other offsets of cyan fail completely: 0-1%, *below* the still robot, because a robot that turns to a wrong bearing also turns the target out of the band where standing still would have counted. The paper keeps a little more there (21-23% at ±18°). Most of the table is pale. The moveto row hides two exceptions: seed 1 passes moveto-green in 33% of the scenes, seed 2 moveto-blue in 28% and moveto-yellow in 38% (recognised vectors that happen to drive forward); seed 0 passes no moveto scene at all.
"""),
("code", r"""
m_g, others_g = block1_numbers("hue-gaussian")
assert m_g[3, 1] > 0.85 and m_g[0].max() < 0.2
assert m_g[3, [0, 2]].min() > 0.35  # orient+0 of the two neighbouring colours
assert np.delete(m_g[1:, 1], 2).max() < 0.05  # no transfer to the other offsets of cyan
assert others_g.mean() < others_rgb.mean() < others.mean()
"""),
("md", r"""
## Transfer against distance

The paper describes the transfer as fading with the distance from the trained interaction, in colour and in offset. The figure follows the two lines of the table through the trained cell: left, the row orient+0, by hue distance from cyan (blue and green lie 60° away on the colour circle, yellow and magenta 120°, orange 150°; cells at the same distance averaged); right, the cyan column, by offset distance from 0°. Distance 0 is the trained cell itself. Ours solid, the paper's dashed, the still robot dotted.
"""),
("code", r"""
profiles = {}
for setup, title in plots.SETUP_TITLES.items():
    profiles[f"{title}: ours"] = plots.transfer_profile(mean[setup])
    profiles[f"{title}: paper"] = plots.transfer_profile(paper_table(BLOCK, setup))
fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True, layout="constrained")
plots.plot_transfer_profiles(axes, profiles, plots.transfer_profile(floor))
for label, (by_hue, by_offset) in profiles.items():
    print(f"{label:22s} along orient+0 {[round(100 * v) for v in by_hue.values()]}, along cyan {[round(100 * v) for v in by_offset.values()]}")
"""),
("md", r"""
Along the trained row, all three setups lose about half of the success at the nearest colours (60° away), as in the paper. Further away they part. With the Gaussian code success drops to nothing, closely following the paper. With the linear codes it does not keep falling: yellow, magenta and orange stay at 43-45% with the hue code (paper: 2-7%), and orange at 47% with RGB.

Along the cyan column the linear codes show almost no decay at all (hue: 78% at ±18° and 84% at ±30°, against the paper's 50% and 11%), while the Gaussian code transfers nothing to other offsets.

So the paper's picture of transfer that fades with distance holds in the colour direction near the trained cell, and fully for the Gaussian code. For the offsets with a linear motor code it does not hold: there, changing the offset is nearly free. A likely reason is the motor code itself. With linear outputs, the offset mainly shifts the bearing at which the wheel commands cross zero, and a shift like that is a change of the bias weights $\mathrm{sC}_{i0}$, which the concept vector sets linearly (Eq. 9). With a Gaussian population code, the same shift means moving a bump of activity across the output nodes, which no linear change of the concept vector provides. Why the paper's linear networks made less use of this shortcut is not known. One candidate is recognition: the kit's recognition converges to the best concept vector the frozen network allows (chapter 2), and the paper does not say how far its own recognition was run.
"""),
("code", r"""
lines = {setup: plots.transfer_profile(mean[setup]) for setup in plots.SETUP_TITLES}
for setup, (by_hue, by_offset) in lines.items():
    assert by_hue[60] < by_hue[0] - 0.4  # every setup loses much of the skill at the nearest colours
hue_g, offset_g = lines["hue-gaussian"]
assert hue_g[120] < 0.05 and hue_g[150] < 0.05 and max(offset_g[18], offset_g[30]) < 0.05
hue_l, offset_l = lines["hue-linear"]
assert min(offset_l[18], offset_l[30]) > 0.7  # no decay along the offsets: unlike the paper
assert min(hue_l[120], hue_l[150]) > hue_l[60]  # nor beyond 60° in hue
"""),
("md", r"""
## What holds and what does not

The observations of SPEC 12 for Block 1, setup by setup:

| finding | hue + linear | RGB + linear | hue + Gaussian |
|---|---|---|---|
| orient+0-cyan high (paper 89 / 99 / 91%) | holds, 90% | holds, 92% | holds, 94% |
| transfer fades with hue distance | only to 60°: 34%, then 43-45% at 120-150° | only to 120° (10%); orange 47% | holds, as in the paper |
| transfer fades with offset distance | **does not hold**: 78-84% at every offset of cyan | **does not hold**: 70-82% | transfer to other offsets is absent altogether |
| moveto row near 0 | holds, ≤ 7% | holds, ≤ 15% | mostly: ≤ 18% on average, single networks up to 38% |

Our networks transfer more broadly than the paper's with the linear motor codes, in both directions of the table, and the three networks disagree strongly about the cells away from cyan. A prototype of this kit already showed the same for Blocks 1 and 2 (SPEC 8). The Gaussian networks match Fig. 5(c) closely. The qualitative contrast the paper draws between the codes, that the Gaussian code limits offset transfer, is there, and more sharply than in the paper.

## Summary

- One trained interaction, orientto-cyan+0, is imitated at 90-94% in every setup; the untrained moveto row stays low, since turning towards an object contains no driving up to it.
- With a linear motor code the skill carries to every offset of cyan and, patchily, to other colours, much further than in Fig. 5. With the Gaussian code it reaches only the neighbouring colours at the same offset.
- Read each cell against chance: a robot that never moves scores 5-13% on orientto, and a wrong policy can score less than that.
- {doc}`Chapter 15 <15_what_it_takes>` varies the kit's free choices one at a time: recognition stopped after 30 iterations brings back the paper's decay along the offsets on these same networks.

Next: the opposite experiment, a single moveto interaction.
"""),
]
finish(str(BOOK / "03_block1_one_interaction.ipynb"), cells)
