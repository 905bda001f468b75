import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 8. Behaviour maps: what the trained network does with one object

**What you will learn**
- how to read a trained sNNPB as a *map* from where an object is (distance, direction) and what colour it has to a wheel speed;
- where the Block 4 network of this kit reproduces the teacher's equations, where it extrapolates, and where it does not;
- that one concept vector turns a network into an object-*selective* controller: it approaches one hue and turns away from the opposite ones (the paper's Fig. 10);
- that the offset of orientto shifts a common mapping, also for offsets never trained (Fig. 11).

{cite:t}`sugita2011` analyse their Block 4 network (hue code, linear motor code) in the section "Generalized Behavioral Patterns". This chapter repeats each of their three analyses on the kit's shipped Block 4 network (`snnpb/pretrained/block4-hue-linear-seed0`), with the concept vectors that recognition found for all 36 interactions. The functions live in `snnpb.analysis.behaviour`; each puts a single object in front of the robot (the retina of `see_polar` with one object) and asks the network for its wheel speeds.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import analysis, plots
from snnpb.interactions import BLOCKS

net = analysis.load_network(analysis.pretrained_path(4, "hue-linear", 0))
trained = sorted(i.label for i in BLOCKS["4"])
print(f"network {net.name}: Block {net.block}, trained on {len(trained)} of 36 interactions")
print("directions [deg]:", analysis.DIRECTIONS_DEG[[0, 1, -1]], "...;", len(analysis.HUES_40_DEG), "hues, 9 deg apart")
"""),
("md", r"""
## Fig. 9: direction and distance to wheel speed

The teacher's right-wheel speed for moveto grows with distance (the forward term $0.0045\,r + 0.158$) and tilts with the target's bearing (the turning term $0.25\,\theta$); inside 36 cm both change to the slow "settle" branch, which is zero straight ahead at 35 cm. For orientto the right wheel is simply $0.5\,(\theta - \varphi)$ and ignores distance. Below: the network (solid) against the teacher (dashed) with one cyan object, for moveto-cyan and orientto-cyan+0. The objects of the arena lie between 50 cm and about 90 cm from the robot; 120 cm is outside what the network ever saw.
"""),
("code", r"""
directions = np.linspace(-54, 54, 37)
move = analysis.behaviour_map(net, "moveto-cyan", directions, [35, 50, 70, 90, 120])
orient = analysis.behaviour_map(net, "orientto-cyan+0", directions, [50, 70, 90, 120])
fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
plots.plot_behaviour_map(axes[0], move, extrapolation=(directions, analysis.moveto_extrapolation(directions)))
plots.plot_behaviour_map(axes[1], orient)
inner = np.abs(directions) <= 30
err_move = np.abs(move.error[inner, :, 1]).mean(axis=0)
err_orient = np.abs(orient.error[np.abs(directions) <= 40, :, 1]).mean(axis=0)
print("moveto-cyan, mean |vR error| for |theta| <= 30 deg, by distance:", dict(zip(move.distances.astype(int).tolist(), err_move.round(3).tolist())))
print("orientto-cyan+0, mean |vR error| for |theta| <= 40 deg:      ", dict(zip(orient.distances.astype(int).tolist(), err_orient.round(3).tolist())))
assert err_orient.max() < 0.05  # orientto: close to Eq. (5) at every distance
assert err_move[1:3].max() < 0.05  # moveto: close to Eq. (1)-(4) at 50 and 70 cm
"""),
("md", r"""
Inside the arena's range of distances the network redraws both maps closely: orientto-cyan+0 is within a few hundredths of a cm/step of Eq. (5) at every distance, moveto-cyan within a few hundredths at 50-70 cm and a little less well at 90 cm. At 120 cm, beyond any training object, the network's forward speed stays below the teacher's growing line: it does not extrapolate the distance term linearly.

**The extrapolation line.** The paper points out that at 35 cm its robot had only been trained with the target within about 15 degrees of straight ahead; outside that range the network's speed followed the far-branch equations with $r = 35$ (the dotted line), not the settle branch. Our network follows that extrapolation line even *inside* the 15 degrees: it never learned the stop at 35 cm and keeps driving forward at about a quarter of a cm/step there. That is a difference to the paper: the paper's network approximated the settle branch within the trained range.
"""),
("code", r"""
ex = analysis.moveto_extrapolation(directions)
near = move.network[:, 0, 1]  # r = 35 cm
outside, inside = np.abs(directions) > 15, np.abs(directions) <= 15
for name, m in (("|theta| > 15 deg", outside), ("|theta| <= 15 deg", inside)):
    print(f"r = 35 cm, {name}: mean |network - extrapolation| {np.abs(near[m] - ex[m]).mean():.2f}, "
          f"mean |network - teacher| {np.abs(near[m] - move.teacher[m, 0, 1]).mean():.2f}")
print(f"straight ahead at 35 cm: network vR {near[len(directions) // 2]:.2f}, teacher 0.00, extrapolation {ex[len(directions) // 2]:.2f}")
assert np.abs(near[outside] - ex[outside]).mean() < 0.5 * np.abs(near[outside] - move.teacher[outside, 0, 1]).mean()  # as in the paper
assert np.abs(near[inside] - ex[inside]).mean() < np.abs(near[inside] - move.teacher[inside, 0, 1]).mean()  # unlike the paper
"""),
("md", r"""
## Fig. 10: hue and direction to wheel speed

Now the object's colour varies too: 40 hues, 19 directions, always 90 cm away, under three concept vectors, orientto-cyan+0, orientto-green+0 and orientto-blue+0. The paper saw that at the target's hue the right wheel turns the robot toward the object, and that the pattern fades and then reverses as the object's hue moves away from the target's: the robot turns *away* from objects of the opposite colour, which no teacher ever showed it. orientto-blue+0 was never trained in Block 4 (blue is trained only with offsets $-30$ and $+18$), in the paper as here.

A compact number for each hue is the slope of vR against direction: positive means "turn toward", negative "turn away".
"""),
("code", r"""
fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
hues = analysis.HUES_40_DEG
for ax, (colour, hue) in zip(axes, (("cyan", 180), ("green", 120), ("blue", 240))):
    label = f"orientto-{colour}+0"
    speeds = analysis.hue_direction_map(net, label)  # (40 hues, 19 directions, (vL, vR))
    im = plots.plot_hue_direction_map(ax, speeds, hues, analysis.DIRECTIONS_DEG,
                                      f"{label}{'' if label in trained else ' (untrained)'}", target_hue=hue)
    slope = analysis.turning_slopes(speeds)  # (40,) d vR / d theta
    peak = analysis.slope_peak_hue(slope)
    at_target = slope[np.abs(analysis.hue_gap_deg(hues, hue)).argmin()]
    opposite = slope[np.abs(analysis.hue_gap_deg(hues, hue + 180)).argmin()]
    print(f"{label:17s}: toward-slope peaks at hue {peak:3.0f} deg (target {hue}); slope near the target {at_target:+.2f}, "
          f"at the opposite hue {opposite:+.2f} (teacher +0.50)")
    assert abs(analysis.hue_gap_deg(peak, hue)) < 15  # the mapping is centred on the target hue
    assert at_target > 0.3 and -opposite > at_target  # toward the target; away from its opposite, even more steeply
_ = fig.colorbar(im, ax=axes, label="vR [cm/step]", shrink=0.8)
"""),
("md", r"""
The three maps are the same pattern slid along the hue axis to the target's hue, as in the paper: toward-turning is strongest within a few degrees of the target hue, and objects of the complementary hue are actively avoided (negative slope). The untrained orientto-blue+0 looks like the trained two. Two details are worth noting. The toward slope near the target is below the teacher's 0.5; it is a straight-line fit over the whole view, and the network's curves flatten beyond about 40 degrees (see Fig. 11 below). And the turning away from the complementary hue is even steeper than the turning toward the target, although avoidance was never taught: nothing in the training data asks the robot to turn away from anything. The horizontal stripes are the nine retina sectors: the network's output changes most where the object crosses from one sector into the next.

## Fig. 11: the offset shifts one mapping

For orientto-cyan with each of the five offsets, the network's vR against direction (solid) and Eq. (5) (dashed), object at 90 cm. In Block 4 cyan is trained with offsets $-18$, $0$ and $+30$; $-30$ and $+18$ are new combinations, as in the paper. Where each curve crosses zero is the direction the robot settles at.
"""),
("code", r"""
maps = analysis.offset_direction_maps(net, "cyan", directions)
cyan_trained = [i.offset_deg for i in BLOCKS["4"] if i.colour == "cyan" and not i.is_moveto]
fig, ax = plt.subplots(figsize=(6.5, 4.2))
plots.plot_offset_maps(ax, maps, directions, trained=cyan_trained)
ax.set_title("orientto-cyan, object at 90 cm")
rows = {}
for off, (nv, tv) in sorted(maps.items()):
    rows[off] = (analysis.settling_direction(directions, nv[:, 1]), np.sqrt(((nv[:, 1] - tv[:, 1]) ** 2).mean()))
    print(f"offset {off:+3d}{' (trained)' if off in cyan_trained else '          '}: settles at {rows[off][0]:+5.1f} deg, RMS vR error {rows[off][1]:.3f}")
assert all(abs(z - off) < 4 for off, (z, _) in rows.items())
assert max(e for off, (_, e) in rows.items() if off not in cyan_trained) < 1.2 * max(e for off, (_, e) in rows.items() if off in cyan_trained)
"""),
("md", r"""
All five curves are the same curve shifted up or down, and each crosses zero within a few degrees of its offset, the two untrained ones included: the network has combined "cyan" and "$-30$" although it only ever saw $-30$ with blue, green and yellow. The errors are the same for trained and untrained offsets, and they are systematic in the same way for every offset (the curves flatten beyond about 40 degrees), which is what the paper reads as a shared mechanism.

## Summary

- On one-object retinas the Block 4 network reproduces Eq. (1)-(6) closely over the distances and directions of the arena; far beyond the arena it under-drives moveto.
- At 35 cm it follows the paper's "extrapolation" line, outside *and* inside the 15 degrees where the paper's network had learned to stop; ours never learned the stop itself.
- One concept vector makes the network colour-selective: approach near the target hue, avoidance of the opposite hue, for a trained target and for the untrained orientto-blue+0 alike.
- The offset shifts a common direction-speed mapping; the untrained offsets of cyan settle where Eq. (5) says.
"""),
]
build(str(BOOK / "08_behaviour_maps.ipynb"), cells)
execute(str(BOOK / "08_behaviour_maps.ipynb"))
