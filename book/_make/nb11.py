import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 11. Braitenberg codes: what the VR layer sees

**What you will learn**
- what the twelve VR nodes of the trained Block 4 network respond to when one object is shown at a given distance, direction and hue;
- which nodes are *distance codes*, and that they are the nodes moveto recruits for its forward drive (the paper's Figs. 17-18);
- that the other nodes are colour-tuned, direction-sensitive "Braitenberg sensors": a sinusoid of the object's hue whose phase flips between left and right (Fig. 20);
- how those sensors and the sinusoidal weights of chapter 10 add up to the orientto behaviour, split into a common, an offset and a target part (Fig. 19).

{cite:t}`sugita2011` expected the VR layer to hold a neutral description of the scene ("an orange object at 45 degrees"). What they found instead were behaviour-oriented codes, like the sensors of Braitenberg's vehicles: signals that can be wired almost directly to the wheels. We probe our network's VR layer the same way, with one object (`snnpb.analysis.vr_codes`), and check their three findings.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import analysis, plots
from snnpb.analysis.weights import fit_sinusoid

net = analysis.load_network(analysis.pretrained_path(4, "hue-linear", 0))
fits = analysis.fit_sc(net)
roles = analysis.classify_nodes(fits)
coding = analysis.classify_distance_nodes(net.model)
print(coding.thresholds)
print("moveto (forward-drive) nodes from chapter 10:", roles.moveto)
"""),
("md", r"""
## Figs. 17-18: distance codes

In the paper two VR nodes coded the distance to any object, whatever its colour: one whose activity fell gradually as the object came closer, one that switched sign suddenly around 35 cm, where moveto must stop. Both were the nodes through which moveto drove the wheels forward.

Our test: show one object at 30 to 130 cm, straight ahead or 12 degrees to either side, in twelve hues, and ask how much of each node's variation is explained by distance alone (the mean profile over directions and hues). Below, the mean profile (thick) and the twelve hues straight ahead (thin) for the moveto nodes.
"""),
("code", r"""
fig, ax = plt.subplots(figsize=(7, 4.2))
plots.plot_distance_profiles(ax, coding, roles.moveto)
for k in roles.moveto:
    print(f"node {k:2d}: distance share {coding.share[k]:.2f}, swing {coding.swing[k]:.2f}, steepest at {coding.steepest_at[k]:.0f} cm"
          + ("   <- distance code" if k in coding.nodes else ""))
print("distance-coding nodes:", coding.nodes)
for seed in (1, 2):  # the same test on the other two Block 4 networks
    other = analysis.load_network(analysis.pretrained_path(4, "hue-linear", seed))
    d, m = analysis.classify_distance_nodes(other.model).nodes, analysis.classify_nodes(analysis.fit_sc(other)).moveto
    print(f"seed {seed}: distance codes {d}, moveto nodes {m}")
    assert len(d) == 1 and set(d) <= set(m)
k = coding.nodes[0]
assert len(coding.nodes) == 1 and k in roles.moveto
assert coding.mean_profile[-1, k] > coding.mean_profile[0, k] and roles.moveto_forward[k] > 0  # near: lower, slows moveto
assert np.all(np.sign(coding.mean_profile[:, k]) == np.sign(coding.mean_profile[0, k]))  # no sign switch in 30-130 cm
"""),
("md", r"""
Each of our three Block 4 networks has exactly the kind of node the paper describes: one whose activity follows the object's distance, largely whatever its colour and direction, and it is always one of the nodes that give moveto its forward drive. Here it rises with distance (more negative when the object is near), so its positive moveto weight slows the robot as it approaches. Each network has one such node, where the paper found two. And this one does not switch sign near 35 cm the way the paper's stop node did: it keeps its sign over the whole range from 30 to 130 cm. Its steepest change is at the near end of the range, and there is a kink near 56 cm, where the object becomes wider than the central retina sector and starts to fill its neighbours. Our network does not stop at 35 cm anyway (chapter 8), so it has no need for a stop switch.

The paper's Fig. 17 showed where in the view the distance signal is: the difference of a node's activity for an object at two distances, over hue and direction.
"""),
("code", r"""
k = coding.nodes[0]
hh, th = np.meshgrid(analysis.HUES_40_DEG, analysis.DIRECTIONS_DEG, indexing="ij")
act = {r: analysis.vr_activity(net.model, np.full(hh.shape, r), th, hh)[..., k] for r in (60.0, 90.0, 120.0)}
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
for ax, (near, far) in zip(axes, ((60.0, 90.0), (90.0, 120.0))):
    im = ax.imshow((act[near] - act[far]).T, origin="lower", aspect="auto", cmap="RdBu_r", vmin=-0.3, vmax=0.3,
                   extent=[0, analysis.HUES_40_DEG[-1], analysis.DIRECTIONS_DEG[0], analysis.DIRECTIONS_DEG[-1]])
    ax.set(title=f"node {k}: activity at {near:.0f} cm minus at {far:.0f} cm", xlabel="object hue [deg]")
axes[0].set_ylabel("object direction [deg]")
_ = fig.colorbar(im, ax=axes, shrink=0.8)
ahead = np.abs(analysis.DIRECTIONS_DEG) <= 12
share_neg = float(((act[60.0] - act[90.0])[:, ahead] < 0).mean())
print(f"object within 12 deg of ahead: nearer is lower in {100 * share_neg:.0f}% of the hue x direction cells")
assert share_neg > 0.8
"""),
("md", r"""
## Fig. 20: colour-tuned, direction-sensitive sensors

Now the object stays at 90 cm and takes 40 hues and 19 directions. The paper found that, at any fixed direction, each node's activity is close to a sinusoid of the object's hue, and that its phase depends on which side the object is on. For our network, below: every node's activity, and the multiple correlation $R$ of a sinusoid fitted over the 40 hues at each direction.
"""),
("code", r"""
act = analysis.vr_hue_direction(net.model)  # (40 hues, 19 directions, 12 nodes)
fig, axes = plt.subplots(3, 4, figsize=(13, 8), sharex=True, sharey=True)
im = plots.plot_vr_hue_direction(axes.ravel(), act, analysis.HUES_40_DEG, analysis.DIRECTIONS_DEG)
fig.colorbar(im, ax=axes, shrink=0.6, label="VR activity")
for ax in axes[-1]:
    ax.set_xlabel("hue [deg]")
psi = np.radians(analysis.HUES_40_DEG)
fit = np.array([[fit_sinusoid(psi, act[:, d, k]) for d in range(act.shape[1])] for k in range(act.shape[2])])  # (12, 19, 4)
left, right = list(analysis.DIRECTIONS_DEG).index(30.0), list(analysis.DIRECTIONS_DEG).index(-30.0)
flip = np.degrees(np.abs(np.angle(np.exp(1j * (fit[:, left, 1] - fit[:, right, 1])))))
print("median R over directions, per node:", np.median(fit[..., 3], axis=1).round(3))
print("phase difference between an object 30 deg left and 30 deg right [deg]:", flip.round(0))
assert np.median(fit[..., 3], axis=1).min() > 0.98 and flip.min() > 90
"""),
("md", r"""
Every node is a near-perfect sinusoid of the object's hue at any one direction (median $R$ above 0.98), and for every node the phase turns by more than 90 degrees (for most by nearly 180) between an object on the left and one on the right. Each node is therefore a pair of colour-tuned sensors, one looking left and one looking right, with opposite preferences. This is the paper's picture: the VR layer does not say where an object of which colour is. It gives direction-dependent colour signals, which the sinusoidal weights of chapter 10 select by target. The horizontal bands are again the retina's nine sectors. Unlike the paper's, *all twelve* of our nodes look like this, the distance code included: ours carries its distance signal on top of a colour tuning.

## Fig. 19: three reusable components

Eq. (23) splits every weight into a target part $a_j\sin(\psi_\tau - b_j)$, an offset part $A_j\varphi$ and a constant $B_j$. Multiplying each part by the VR activity splits the right-wheel speed of any orientto interaction into three maps over the object's hue and direction: a **common** part shared by all orientto interactions, an **offset** part, and a **target** part that depends on the target's colour (`analysis.orientto_components`; $a$ and $b$ averaged over the five offsets). Their sum should reproduce the network's own output.
"""),
("code", r"""
comp0 = analysis.orientto_components(net, fits, "cyan", 0)
comp30 = analysis.orientto_components(net, fits, "cyan", -30)
maps = [("common", comp0["common"]), ("offset, phi = -30", comp30["offset"])] + \
       [(f"target, {c}", analysis.orientto_components(net, fits, c, 0)["target"]) for c in ("cyan", "green", "blue")]
fig, axes = plt.subplots(1, 5, figsize=(18, 3.6), sharey=True)
for ax, (title, m) in zip(axes, maps):
    im = ax.imshow(m.T, origin="lower", aspect="auto", cmap="RdBu_r", vmin=-0.6, vmax=0.6,
                   extent=[0, analysis.HUES_40_DEG[-1], analysis.DIRECTIONS_DEG[0], analysis.DIRECTIONS_DEG[-1]])
    ax.set(title=title, xlabel="object hue [deg]")
axes[0].set_ylabel("object direction [deg]")
_ = fig.colorbar(im, ax=axes, shrink=0.8, label="vR part [cm/step]")
"""),
("code", r"""
off = comp30["offset"]
for name, comp in (("orientto-cyan+0", comp0), ("orientto-cyan-30", comp30)):
    print(f"{name}: RMS of (sum of the three parts - network) {np.sqrt(((comp['model'] - comp['network']) ** 2).mean()):.3f}, "
          f"network vR std {comp['network'].std():.3f}")
print(f"offset part at phi = -30: mean {off.mean():+.3f}, std over hue and direction {off.std():.3f} (Eq. 5 shifts vR by {0.5 * np.radians(30):.3f})")
assert off.std() < 0.1 * abs(off.mean()) and abs(off.mean() - 0.5 * np.radians(30)) < 0.05
assert np.sqrt(((comp30["model"] - comp30["network"]) ** 2).mean()) < 0.1
common_slope = analysis.turning_slopes(comp0["common"][..., None], wheel=0).mean()
peaks = {c: analysis.slope_peak_hue(analysis.turning_slopes(m[..., None], wheel=0)) for (t, m), c in zip(maps[2:], ("cyan", "green", "blue"))}
print(f"common part: turning slope {common_slope:+.2f} (mean over hues); target parts peak at hues", {c: round(v) for c, v in peaks.items()})
assert -0.15 < common_slope < 0 and all(abs(analysis.hue_gap_deg(v, h)) < 15 for v, h in zip(peaks.values(), (180, 120, 240)))
"""),
("md", r"""
The decomposition works as the paper describes. The offset part is a flat sheet: at $\varphi = -30°$ it adds the same 0.26 cm/step to the right wheel whatever the object's hue and direction, which is exactly the shift Eq. (5) asks for, $0.5 \times 30° = 0.26$ rad. The target parts are one pattern slid along the hue axis with the target colour, with attraction peaking within a few degrees of the target's hue and reversing for the opposite hue. The common part is weak, and averaged over hues it turns the robot slightly *away* from any object (a slope of about $-0.06$, against the target part's $+0.4$). The paper's common part instead pulled slightly *toward* any object. The three parts add up to the network's output to within about 0.05-0.07 cm/step (RMS), against a spread of 0.21 in the output itself, for a trained (cyan+0) and an untrained (cyan-30) interaction alike.

## Summary

- Each Block 4 network has a distance-coding VR node, always one of moveto's forward-drive nodes, as in the paper; ours have one such node instead of two, and none with a sharp switch at 35 cm.
- All twelve VR nodes are colour-tuned, direction-sensitive sensors: a sinusoid of the object's hue whose phase flips between left and right.
- Sinusoidal sensors times sinusoidal weights give the colour selectivity; the offset is a flat, hue-independent shift of the right size; the three parts rebuild the behaviour of untrained interactions too.
"""),
]
build(str(BOOK / "11_braitenberg_codes.ipynb"), cells)
execute(str(BOOK / "11_braitenberg_codes.ipynb"))
