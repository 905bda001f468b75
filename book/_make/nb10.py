import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 10. The second-order weights: how a concept vector selects a mapping

**What you will learn**
- what the weights sC that the pb-net computes from a concept vector look like across the six target colours;
- the paper's Eq. (23): each weight is a sinusoid of the target hue, $sC_{ij} = a_{ij}\sin(\psi_\tau - b_{ij}) + c_{ij}$, whose offset $c_{ij}$ moves linearly with the orientto offset, $c_{ij} = A_{ij}\varphi + B_{ij}$;
- how these fits sort the VR nodes into target-, offset- and moveto-relevant ones (Figs. 14-16), and how our Block 4 network compares with the paper's.

The motor output is $\mathrm{MO}_i = \sum_j sC_{ij}\,\mathrm{VR}_j$ (Eq. 8). {cite:t}`sugita2011` argue that an ideal orientto controller has the form $\varphi + \rho\cos(\psi_\tau - \psi_\omega)$ (their Eq. 21-22): the target hue $\psi_\tau$ should enter the weights through $\cos\psi_\tau$ and $\sin\psi_\tau$, that is as a sinusoid over the target hue, and the offset as an additive constant. They fitted every weight over the six colours with the Levenberg-Marquardt method and found exactly that for most nodes. We repeat the fits with `scipy.optimize.curve_fit(method="lm")` on the shipped Block 4 network (hue code, linear motors, seed 0), using the recognised concept vectors of all 36 interactions.

Node numbers: VR node $k$ is column $k+1$ of sC (column 0 is the bias unit, which the paper leaves out). The numbering is arbitrary in every trained network, so "our node 3" has nothing to do with "the paper's node #3".
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import analysis, plots

net = analysis.load_network(analysis.pretrained_path(4, "hue-linear", 0))
fits = analysis.fit_sc(net)  # every (group, wheel, node): a, b, c, R;  c = A phi + B per (wheel, node)
roles = analysis.classify_nodes(fits)
print("groups:", analysis.GROUPS, "| sC per group:", fits.sc.shape[1:], "(colours, wheels, 1 + VR nodes)")
print(roles.thresholds)
"""),
("md", r"""
## Fig. 15: weights over the target hue

Each panel shows one weight to the right wheel, $sC_{R,k}$, for the six target colours (dots) under the five orientto offsets and moveto, with the fitted sinusoids. On the left the node whose fits are best (highest mean $R$ over the offsets), on the right the worst.
"""),
("code", r"""
best, worst = int(roles.target_r.argmax()), int(roles.target_r.argmin())
fig, axes = plt.subplots(1, 2, figsize=(12, 4))
plots.plot_sc_over_hue(axes[0], fits, best)
plots.plot_sc_over_hue(axes[1], fits, worst)
print("mean R of the orientto fits, VR nodes 0-11:", roles.target_r.round(2))
spread = np.ptp(fits.sc[:5, :, 1, worst + 1], axis=1).mean()  # range over the six colours, mean over offsets
print(f"node {best}: amplitude {roles.target_amplitude[best]:.2f};  node {worst}: amplitude {roles.target_amplitude[worst]:.2f}, "
      f"but its weights span {spread:.2f} across the six colours")
assert worst == 6 and roles.target_r[best] > 0.95 and roles.target_r[worst] < 0.3 and spread > 0.3
"""),
("md", r"""
For most nodes the six weights lie on a sinusoid, and the curves of the five offsets are the same sinusoid moved up or down: the target hue enters through $a\sin(\psi - b)$ and the offset through $c$, which is Eq. (23). The node on the right is the exception, and it is not a flat one: its weights jump between colours that are neighbours in hue (orange at 30 degrees and yellow at 60 get opposite extremes), a colour-by-colour code that no sinusoid can follow. This matches the previous chapter, where the colour clusters of the concept space were well separated but not in hue order.

## Fig. 14: amplitude, phase and offset of every node

Shaded: the nodes classified as target-relevant (panels a, b: mean orientto $R \ge 0.85$ and amplitude $\ge 0.05$) and offset-relevant (panel c: see Fig. 16 below); "m" under a node number marks a moveto-specific node (its moveto weights add a forward drive to both wheels; see `RoleThresholds` for the exact rules and why these numbers). The dotted black line in (c) is moveto's offset for the *left* wheel.
"""),
("code", r"""
fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
plots.plot_sc_parameters(axes, fits, roles)
t = roles.target
b_spread = np.degrees(np.sqrt(-2 * np.log(np.abs(np.exp(1j * fits.b[:5, 1, 1:]).mean(axis=0)))))  # circular std over offsets
mirror = np.corrcoef(fits.sc[:5, :, 0].ravel(), fits.sc[:5, :, 1].ravel())[0, 1]
smaller = int((fits.a[5, 1, 1:] < fits.a[:5, 1, 1:].mean(axis=0)).sum())
print(f"target-relevant nodes {t}: phase b varies over the five offsets by {b_spread[t].max():.0f} deg at most")
print(f"orientto: correlation of left- and right-wheel weights {mirror:.3f}")
print(f"moveto amplitude below the orientto mean for {smaller} of 12 nodes")
assert b_spread[t].max() < 10 and mirror < -0.99 and smaller == 12
"""),
("md", r"""
Three observations of the paper hold for our network:

- the phase $b$ of a target-relevant node is the same for all five offsets (within a few degrees), so the offset does not rotate the colour tuning, it only shifts it;
- for orientto the left-wheel weights mirror the right-wheel ones ($sC_L \approx -sC_R$), as turning in place requires;
- moveto uses the same phases with smaller amplitudes (it turns less sharply); for a few nodes its weights add the same push to both wheels (the "forward" column in the table below), which drives the robot forward or, with a negative sign, holds it back.

## Fig. 16: the function offset against the orientto offset

For each node, the five fitted offsets $c$ against $\varphi$, with the line $c = A\varphi + B$. A node is offset-relevant when the line fits ($|r| \ge 0.95$) and moves $c$ by at least 0.05 between $\varphi = -30$ and $+30$ degrees.
"""),
("code", r"""
irrelevant = int(np.argmin(roles.offset_swing))
fig, ax = plt.subplots(figsize=(7, 4.2))
plots.plot_offset_lines(ax, fits, roles.offset + [irrelevant])
print("offset-relevant nodes:", roles.offset, "| least offset-sensitive node:", irrelevant)
for k in roles.offset:
    print(f"  node {k:2d}: A = {fits.A[1, k + 1]:+.4f} per deg, |r| = {fits.r_line[1, k + 1]:.3f}")
signs = np.sign(fits.A[1, np.array(roles.offset) + 1])
print(f"positive slopes: {int((signs > 0).sum())}, negative: {int((signs < 0).sum())} (paper: two and three)")
assert all(fits.r_line[1, k + 1] > 0.95 for k in roles.offset) and len(set(signs)) == 2
"""),
("md", r"""
As in the paper, a handful of nodes carry the offset, with slopes of both signs (the paper: two positive and three negative, $|A| > 0.002$ per degree, correlation above 0.98). Our slopes run from about 0.001 to 0.005 per degree; by the paper's $|A| > 0.002$ three of our five would count. We state the threshold in what a change of $c$ can do to a wheel speed (0.05 cm/step over the whole range of offsets), because the scale of the weights differs from network to network. The lines fit about as well as the paper's.

## The classification, and how it varies between networks

The paper's network had eight target-relevant nodes, five offset-relevant ones and three moveto-relevant ones (two of them distance codes, see the next chapter). Below: ours, for all three Block 4 seeds, with the same thresholds.
"""),
("code", r"""
for row in roles.table():
    print("  node {node:2d}  R(hue) {R (hue):.2f}  a {a:.2f}  |A|x60deg {|A| x 60deg:.3f}  r(c~phi) {r (c~phi):.2f}  forward(moveto) {forward (moveto):+.2f}  {roles}".format(**row))
counts = {}
for seed in (0, 1, 2):
    r = analysis.classify_nodes(analysis.fit_sc(analysis.load_network(analysis.pretrained_path(4, "hue-linear", seed))))
    counts[seed] = r.counts()
    assert len(set(r.moveto) & set(r.target)) > len(r.moveto) / 2  # most moveto nodes are also colour-tuned
    print(f"seed {seed}: target {r.target}, offset {r.offset}, moveto {r.moveto}")
assert all(8 <= c["target"] <= 10 and 3 <= c["offset"] <= 5 and 2 <= c["moveto"] <= 4 for c in counts.values())
"""),
("md", r"""
The division of labour is stable across seeds: eight to ten of the twelve VR nodes are target-relevant, three to five offset-relevant, two to four give moveto its forward drive. That is close to the paper's 8 / 5 / 3. One difference is the overlap. In the paper, offset nodes were mostly also colour-tuned (four of five), as ours are, but the moveto nodes (#1, #3, #8) were not: #1 and #8 fitted no sinusoid at all. In every one of our networks most moveto nodes are *also* target-relevant, so one node can serve all three roles.

## Summary

- The second-order weights are sinusoids of the target hue, with a phase that does not depend on the offset: Eq. (23) holds for most VR nodes of our Block 4 network.
- The orientto offset adds a constant that moves linearly with $\varphi$, in a few nodes only, with slopes of both signs.
- moveto reuses the colour tuning at lower amplitude and adds a forward drive through a few nodes.
- The counts are close to the paper's; the roles overlap more than in the paper, and in this network one node (node 6) codes the target colour by category rather than by hue.
"""),
]
build(str(BOOK / "10_second_order_weights.ipynb"), cells)
execute(str(BOOK / "10_second_order_weights.ipynb"))
