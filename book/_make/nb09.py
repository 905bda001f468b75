import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 9. The concept space: from similarity to composition

**What you will learn**
- how the recognised concept vectors of Block 1 and Block 4 sit in PB space (the paper's Figs. 12 and 13);
- three numbers that say how *compositional* a set of concept vectors is, and how they separate the two blocks;
- where this kit's Block 4 network agrees with the paper's picture (a type axis, an offset continuum, one cluster per colour) and where it does not (the colour clusters do not lie in hue order).

{cite:t}`sugita2011` looked at the 36 concept vectors that recognition finds for a trained network. After Block 1 (here: a single trained interaction, orientto-cyan+0) similar behaviours got similar vectors, but nothing more systematic. After Block 4 (21 trained interactions) the vectors had organised into separate directions for the three *roles* of an interaction: its type, its target colour and its offset, so that a new combination is just the sum of known parts. Here we redo their principal-component pictures for the kit's networks and, since pictures of six-dimensional clouds are easy to over-read, measure the same thing with a regression.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import analysis, plots
from snnpb.interactions import ALL_LABELS, COLOURS, HUES_DEG

ORIENTTO = [lab for lab in ALL_LABELS if lab.startswith("orientto")]
nets = {(b, s): analysis.load_network(analysis.pretrained_path(b, "hue-linear", s)) for b in (1, 4) for s in (0, 1, 2)}
b1, b4 = nets[1, 0], nets[4, 0]
print("networks:", ", ".join(n.name for n in nets.values()))
print("concept vector of orientto-cyan+0 in Block 4, seed 0:", b4.concepts["orientto-cyan+0"].round(2))
"""),
("md", r"""
## Fig. 12: Block 1

The paper projected the 30 orientto vectors of Block 1 onto their first two principal components (which held 77% of the variance) and found a horseshoe of offsets, with no separate colour or offset structure. Below, the same projection for our Block 1 network (seed 0); marker colour is the target colour, marker shape the offset.
"""),
("code", r"""
p1 = analysis.pca(b1.concept_matrix(ORIENTTO), ORIENTTO)
fig, ax = plt.subplots(figsize=(6, 5))
plots.plot_concept_pca(ax, p1.scores, ORIENTTO, annotate=True, title="Block 1, the 30 orientto concept vectors")
plots.concept_pca_legend(ax, with_moveto=False)
print("explained variance ratio:", p1.explained_variance_ratio.round(3))
print(f"first two components: {p1.cumulative(2):.2f} (paper 0.77)")
norm = {b: np.linalg.norm(nets[b, 0].concept_matrix(), axis=1).mean() for b in (1, 4)}
print(f"mean length of the 36 concept vectors: Block 1 {norm[1]:.1f}, Block 4 {norm[4]:.1f}")
assert p1.cumulative(2) > 0.77 and norm[1] > 5 * norm[4]
"""),
("md", r"""
As in the paper, two components carry most of the variance, and there is no regular sub-arrangement: the colours do not form clusters of their own, and the five offsets of one colour are strewn in a different pattern for each colour (the measures below put numbers on this). The paper's horseshoe of offsets is not visible in ours either. Note the scale: Block 1's vectors lie about eight times further from the origin than Block 4's (printed above). Probably the one trained interaction leaves most directions of PB space unconstrained, so recognition can wander far along them.

## Fig. 13: Block 4

For Block 4 the paper used all 36 vectors and the first four components (78% of the variance), drawn after an affine transformation, and saw: moveto and orientto apart along one axis, a continuum of offsets along another, and six colour clusters arranged on a ring like the hue circle. For our Block 4 network, the first step is to ask which component carries which role: the $R^2$ of each component's scores explained by the type alone, the offset alone, the hue alone ($\cos\psi, \sin\psi$) and the colour as a category.
"""),
("code", r"""
p4 = analysis.pca(b4.concept_matrix(), ALL_LABELS)
print("explained variance ratio:", p4.explained_variance_ratio.round(3))
print(f"first four components: {p4.cumulative(4):.2f} (paper 0.78)")
x, names = analysis.design_matrix(ALL_LABELS)
cat, cat_names = analysis.categorical_design(ALL_LABELS)
colour_cols = [0] + [k for k, n in enumerate(cat_names) if n not in ("1", "moveto") and not n.startswith("offset")]
role_r2 = np.array([[analysis.linear_r2(x[:, [0] + [names.index(c) for c in cols]], p4.scores[:, k])[0]
                     for cols in (["moveto"], ["offset"], ["cos hue", "sin hue"])]
                    + [analysis.linear_r2(cat[:, colour_cols], p4.scores[:, k])[0]] for k in range(6)])
print("R^2 of each component's scores by   type  offset  hue(cos,sin)  colour(category)")
for k, row in enumerate(role_r2):
    print(f"  PC{k + 1} ({p4.explained_variance_ratio[k]:.2f})                 " + "   ".join(f"{v:5.2f}" for v in row))
pc_type, pc_offset = int(role_r2[:, 0].argmax()), int(role_r2[:, 1].argmax())
assert role_r2[0, 3] > 0.9 and role_r2[1, 3] > 0.9 and pc_offset == 4 and role_r2[pc_offset, 1] > 0.8
"""),
("code", r"""
fig, axes = plt.subplots(1, 2, figsize=(12, 5))
plots.plot_concept_pca(axes[0], p4.scores, ALL_LABELS, dims=(0, 1), title="Block 4: PC1-PC2, the colours")
plots.plot_concept_pca(axes[1], p4.scores, ALL_LABELS, dims=(pc_offset, pc_type), title=f"Block 4: PC{pc_offset + 1}-PC{pc_type + 1}, offset and type")
plots.concept_pca_legend(axes[1])
centre = analysis.colour_centroids(dict(zip(ALL_LABELS, p4.scores)), ALL_LABELS)[:, :2]  # (6 colours, PC1-PC2)
ring = [COLOURS[k] for k in np.argsort(np.arctan2(centre[:, 1], centre[:, 0]))]
hue_ring = sorted(COLOURS, key=HUES_DEG.get)
pairs = lambda order: {frozenset((order[k], order[(k + 1) % 6])) for k in range(6)}  # noqa: E731
print("colours around PC1-PC2:", " - ".join(ring), "| around the hue circle:", " - ".join(hue_ring))
print("neighbours in both:", sorted("/".join(sorted(p)) for p in pairs(ring) & pairs(hue_ring)))
assert pairs(ring) & pairs(hue_ring) == {frozenset(("cyan", "green")), frozenset(("magenta", "orange"))}
"""),
("md", r"""
Our Block 4 network has the three roles, but in a different order of importance than the paper's. The first two components (about 60% of the variance) are almost entirely *colour*: six tight clusters, one per target, each holding its moveto and its five orientto vectors. The type (moveto against orientto) is spread over the third and fourth components, and the offset is a clean linear continuum of its own, the fifth component (10% of the variance). So the paper's "top four components" would miss our offset axis; all six are needed. In the right panel the offset runs from $-30$ to $+30$ left to right for every colour, and the six moveto vectors sit apart at the bottom; the vertical axis also still separates some colours, since type and colour share the third component.

One thing the paper saw is not here: the colour clusters are not arranged in hue order. Going round the left panel, only two of the six pairs of neighbours (green/cyan and magenta/orange) are also neighbours on the hue circle (printed above). The colours are separated, not placed on a colour wheel.

## How compositional? Three measures

The pictures depend on the projection. Three numbers that do not, each computed on the 30 orientto vectors (the same set for both blocks):

- **$R^2$, hue geometry** (leave-one-out): how well the linear model $\mathbf u \approx \mathbf t + \varphi\,\mathbf d + \cos\psi\,\mathbf h_c + \sin\psi\,\mathbf h_s$ predicts each vector from the others. 1 means a perfect offset line times a perfect hue ellipse.
- **$R^2$, additive roles** (leave-one-out): the same with one free vector per colour instead of the ellipse, $\mathbf u \approx \mathbf t + \mathbf o_\varphi + \mathbf c_\text{colour}$. 1 means every interaction is the sum of an offset part and a colour part, whatever the geometry of the colours.
- **parallelism**: the mean cosine between the steps $\mathbf u(c, \varphi') - \mathbf u(c, \varphi)$ of different colours $c$ at the same offset step. 1: going from $-18$ to $0$ moves every colour the same way.

(The tests in `tests/test_analysis.py` check that an exactly compositional set scores 1 on all three and a random set about 0.)
"""),
("code", r"""
rows = {}
for (b, s), n in nets.items():
    c = analysis.compositionality(n.concepts, ORIENTTO)
    rows[b, s] = (c.r2_loo, c.r2_categorical_loo, c.parallelism, analysis.hue_order_correlation(n.concepts, ORIENTTO))
print("block seed   R2 hue (LOO)   R2 roles (LOO)   parallelism   hue order")
for (b, s), r in rows.items():
    print(f"  {b}    {s}        " + "          ".join(f"{v:5.2f}" for v in r))
t = np.array([rows[k] for k in rows]).reshape(2, 3, 4)  # block, seed, measure
for m, name in enumerate(("R2 hue", "R2 roles", "parallelism")):
    print(f"{name:12s}: Block 1 {t[0, :, m].mean():.2f} (max {t[0, :, m].max():.2f}), Block 4 {t[1, :, m].mean():.2f} (min {t[1, :, m].min():.2f})")
    assert t[1, :, m].min() > t[0, :, m].max()  # every Block 4 seed above every Block 1 seed
assert t[1, :, 1].min() > 0.85 and t[0, :, 1].max() < 0.5
"""),
("code", r"""
fig, ax = plt.subplots(figsize=(7, 3.5))
labels = ["R2 hue (LOO)", "R2 roles (LOO)", "parallelism", "hue order"]
for k, (b, col) in enumerate(((1, "tab:grey"), (4, "tab:blue"))):
    for s in range(3):
        ax.scatter(np.arange(4) + (k - 0.5) * 0.3, t[k, s], color=col, label=f"Block {b}" if s == 0 else None, zorder=3)
ax.set_xticks(range(4), labels)
ax.axhline(0, color="0.7", lw=0.5)
ax.set_ylabel("score (three seeds each)")
_ = ax.legend()
"""),
("md", r"""
On all three measures every Block 4 network scores above every Block 1 network. The clearest separation is the additive-roles $R^2$: about 0.9 for Block 4, below 0.5 for Block 1. Given the other interactions, Block 4's concept vector for a held-out interaction is predicted almost exactly as "its colour's vector plus its offset's vector". That is the paper's claim of compositionality, and it holds for our networks. The hue-geometry $R^2$ is much lower for both blocks (about 0.6 for Block 4). That is the ring again: the colours are separate but do not lie on an ellipse in hue order. The last column, the correlation between the distances of the colour centroids and the colours' distances on the hue circle, is weak and varies from seed to seed in both blocks.

## Summary

- Block 1's concept vectors are arranged by similarity of behaviour; two components carry most of the variance, as in the paper.
- Block 4's are compositional: type, colour and offset occupy separate components, and a held-out vector is predicted as colour part + offset part ($R^2 \approx 0.9$ against below 0.5 for Block 1, on every seed).
- Unlike the paper, our offset axis is the fifth principal component rather than one of the first four, and the six colour clusters are not ordered like the hue circle.
"""),
]
build(str(BOOK / "09_concept_space.ipynb"), cells)
execute(str(BOOK / "09_concept_space.ipynb"))
