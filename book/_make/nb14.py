import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(BOOK.parent))
import numpy as np
from blocknb import finish
from snnpb.arithmetic import colour_step_agreement, compare_with_recognition, trained_concepts
from snnpb.reproduction import PRETRAINED

# Numbers the prose quotes, read from the shipped files when the notebook is made (the cells
# below recompute and assert them).
C = {(b, c): compare_with_recognition(b, c) for b, c in (("3", "any"), ("4", "any"), ("4", "orientto"), ("4", "moveto"))}
C["4", "moveto-x2"] = compare_with_recognition("4", "moveto", step_scale=2.0)
AG = [colour_step_agreement(trained_concepts(PRETRAINED / f"block4-hue-linear-seed{k}.pt")[1]) for k in range(3)]
cos_mo = np.concatenate([a["moveto/orientto"][0] for a in AG])
rat_mo = np.concatenate([a["moveto/orientto"][1] for a in AG])
rat_oo = np.concatenate([a["orientto/orientto"][1] for a in AG])


def p(x):
    return f"{100 * x:.0f}%"


def nets(s):
    return ", ".join(f"{100 * v:.0f}" for v in s.per_network)


cells = [
("md", rf"""
# 14. Concept arithmetic: building an untrained concept without recognition

**What you will learn**
- how to write the concept vector of an interaction the network never learned as a sum and difference of trained ones, and what the robot does with it;
- that in Block 4 this works when the colour step is taken from another *offset*, and fails when it is taken from *moveto*, and what that says about the concept space;
- how to compose a vector by hand and watch the robot (a widget at the end).

## The idea

Chapter 9 found a type axis, an offset line and a hue ring in the recognised concept vectors. If the space were exactly additive (a vector for the role, plus one for the colour), then two interactions that differ only in their colour would differ by the same vector whatever the role. The vector of an untrained interaction could then be written down directly, as the fourth corner of a parallelogram:

u(moveto-green) ≈ u(moveto-blue) + u(orientto-green+0) − u(orientto-blue+0)

(the colour step blue → green, read off the orientto+0 pair, added to moveto-blue). In Block 4 an untrained orientto cell has several such parallelograms. The colour step can come from another offset where both colours were trained, which amounts to carrying an offset step over from one colour to another, or from the two moveto vectors. `snnpb.arithmetic` lists every parallelogram that the trained set allows, averages them, and runs the imitation test with the result.

Two things make this a clean test. The vectors are the *trained* concept vectors of each checkpoint, learned together with the weights by Algorithm 1, so no example of the untrained interaction is used. And the test scenes are those of the network's normal evaluation (same test seed), so for every cell the synthesised and the recognised vector face exactly the same 280 scenes. The paper does not try this; it is the kit's own test.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import arithmetic, intervals, plots
from snnpb.interactions import block, trained_mask
from snnpb.reproduction import PRETRAINED

net, concepts, meta = arithmetic.trained_concepts(PRETRAINED / "block3-hue-linear-seed0.pt")
print("Block 3 trains:", ", ".join(concepts))
for target in ("moveto-green", "orientto-green+18"):
    u, terms = arithmetic.synthesise(target, concepts)
    print(f"{target}: {[str(t) for t in terms] or 'no parallelogram (no trained offset but 0)'}")
trained4 = [i.label for i in block("4")]
for carriers in ("orientto", "moveto"):
    print(f"Block 4, orientto-cyan-30 via {carriers}:", [str(t) for t in arithmetic.parallelograms("orientto-cyan-30", trained4, carriers)])
"""),
("md", r"""
## Synthesised against recognised

The shipped results (`snnpb/pretrained/arithmetic/`, made by `snnpb.arithmetic.run_arithmetic`) for the three hue + linear networks of Blocks 3 and 4. Each row is a group of untrained cells: mean over the networks with the 95% t-interval over networks, then each network's mean. "Paired" is the mean difference between synthesised and recognised on the same network and scenes.
"""),
("code", r"""
def row(block_name, carriers, title, step_scale=1.0):
    c = arithmetic.compare_with_recognition(block_name, carriers, step_scale=step_scale)
    s, r = c["synthesised"], c["recognised"]
    d, lo, hi = c["paired"]
    print(f"{title:38s} synthesised {intervals.format_interval(s.mean, s.seed_lo, s.seed_hi):13s} {[round(100 * v) for v in s.per_network]}  "
          f"recognised {intervals.format_interval(r.mean, r.seed_lo, r.seed_hi):13s}  chance {100 * c['chance']:.0f}%  "
          f"paired {intervals.format_interval(d, lo, hi)}")
    return c

comparisons = {("3", "any"): row("3", "any", "Block 3, 5 untrained moveto"),
               ("4", "any"): row("4", "any", "Block 4, 15 orientto, every carrier"),
               ("4", "orientto"): row("4", "orientto", "Block 4, 15 orientto, offset steps"),
               ("4", "moveto"): row("4", "moveto", "Block 4, 15 orientto, moveto steps"),
               ("4", "moveto-x2"): row("4", "moveto", "Block 4, 15 orientto, moveto steps x 2", step_scale=2.0)}
"""),
("md", rf"""
- **Block 3.** The parallelogram gives {p(C['3', 'any']['synthesised'].mean)} on the untrained moveto cells (networks {nets(C['3', 'any']['synthesised'])}), against {p(C['3', 'any']['recognised'].mean)} for the recognised vectors; the paired difference is within the seed noise. A robot told "moveto-blue, but with the colour step blue → green that you learned while turning" drives up to green objects.
- **Block 4, offset steps.** Carrying an offset step from one colour to another gives {p(C['4', 'orientto']['synthesised'].mean)} (networks {nets(C['4', 'orientto']['synthesised'])}), close to recognition's {p(C['4', 'orientto']['recognised'].mean)}.
- **Block 4, moveto steps.** Taking the colour step from the two moveto vectors fails: {p(C['4', 'moveto']['synthesised'].mean)}, below the still robot's {p(C['4', 'moveto']['chance'])}. Averaging every parallelogram, moveto ones included, gives {p(C['4', 'any']['synthesised'].mean)}.

The per-cell picture for Block 4 (mean of three networks), offset steps beside recognition:
"""),
("code", r"""
c = comparisons["4", "orientto"]
fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
mask = trained_mask("4")
synth, recog = np.full((6, 6), np.nan), np.full((6, 6), np.nan)
synth[c["mask"]] = c["tables"][:, c["mask"]].mean(0)  # (n_cells,) mean of three networks
recog[c["mask"]] = c["recognised_tables"][:, c["mask"]].mean(0)
plots.plot_success_table(axes[0], synth, None, "synthesised by offset steps (%)")
_ = plots.plot_success_table(axes[1], recog, None, "recognised, same cells (%)")
"""),
("md", rf"""
## Why moveto steps fail

The colour steps can be measured directly. For every pair of colours and every two roles in which both colours are trained, take the cosine between the two colour-step vectors and the ratio of their lengths. In the three Block 4 networks the colour steps of moveto point the same way as those of orientto (mean cosine {cos_mo.mean():.2f}) but are about half as long (median length ratio {np.median(rat_mo):.2f}), while two orientto offsets agree in length too (median ratio {np.median(rat_oo):.2f}). So the hue ring of the moveto concepts is a smaller copy of the orientto ring. A parallelogram through moveto adds only half a colour step, and the synthesised vector lands between two colours. The space is compositional in direction but not in scale.

That reading makes a prediction: doubling the moveto colour step should repair the parallelogram. It does. With step × 2 (the last row of the table above, a factor read off the trained vectors, not fitted to the test) the moveto parallelograms reach {p(C['4', 'moveto-x2']['synthesised'].mean)} (networks {nets(C['4', 'moveto-x2']['synthesised'])}), as good as recognition.
"""),
("code", r"""
agreement = [arithmetic.colour_step_agreement(arithmetic.trained_concepts(PRETRAINED / f"block4-hue-linear-seed{k}.pt")[1]) for k in range(3)]
for kind in ("orientto/orientto", "moveto/orientto"):
    cos = np.concatenate([a[kind][0] for a in agreement])
    ratio = np.concatenate([a[kind][1] for a in agreement])
    print(f"{kind:18s}: {len(cos):2d} pairs, cosine mean {cos.mean():.2f} (min {cos.min():.2f}), length ratio median {np.median(ratio):.2f}")
"""),
("code", r"""
b3, off, mov = comparisons["3", "any"], comparisons["4", "orientto"], comparisons["4", "moveto"]
assert b3["synthesised"].mean > 0.6 and b3["paired"][1] < 0 < b3["paired"][2]  # Block 3 works, within the noise of recognition
assert off["synthesised"].mean > 0.75 and off["synthesised"].mean > off["recognised"].mean - 0.1  # offset steps: near recognition
assert mov["synthesised"].mean < mov["chance"] + 0.05  # moveto steps: no better than the still robot
x2 = comparisons["4", "moveto-x2"]
assert x2["synthesised"].mean > 0.8 and x2["paired"][1] < 0 < x2["paired"][2]  # doubled: as good as recognition
ratio = np.concatenate([a["moveto/orientto"][1] for a in agreement])
cos = np.concatenate([a["moveto/orientto"][0] for a in agreement])
assert cos.mean() > 0.9 and np.median(ratio) < 0.7  # parallel, but shorter
"""),
("md", r"""
## Compose a vector yourself

`arithmetic.composition_figure` drives the Block 4 network (seed 0) with u(base) + w (u(plus) − u(minus)) made from its trained concept vectors (solid line), and, dashed, with the vector of a comparison concept. The static call below builds orientto-green+0 from orientto-cyan+0 plus twice the moveto colour step cyan → green. That interaction *is* trained in Block 4, so the dashed line is the real thing to compare with. Set the weight to 1 in the widget to see where the plain parallelogram leaves the robot.
"""),
("code", r"""
from snnpb.analysis.network import AnalysedNetwork

model4, concepts4, meta4 = arithmetic.trained_concepts(PRETRAINED / "block4-hue-linear-seed0.pt")
net4 = AnalysedNetwork(model=model4, concepts=concepts4, block="4", name="block4-hue-linear-seed0 (trained vectors)")
arithmetic.composition_figure(net4, concepts4, "orientto-cyan+0", "moveto-green", "moveto-cyan", weight=2.0,
                              scene="green left, cyan right", compare="orientto-green+0")
"""),
("md", r"""
**Try it** (needs a running kernel): pick a base concept, the two concepts whose difference you add, and a weight. Base orientto-cyan+0 with + moveto-green − moveto-cyan and weight 1 is the failing moveto parallelogram; move the weight towards 2. Or carry an offset step across colours: base orientto-green+0, + orientto-cyan-18, − orientto-cyan+0 gives the untrained orientto-green-18 (compare it with orientto-green-30 or orientto-green+0).
"""),
("code", r"""
arithmetic.Composer(net4, concepts4, base="orientto-cyan+0", plus="moveto-green", minus="moveto-cyan",
                    compare="orientto-green+0", scene="green left, cyan right")
"""),
("md", r"""
## Summary

- Where the space is additive, no recognition is needed. In Block 3, moveto-blue plus the blue → green step of orientto+0 drives to green. In Block 4, an offset step carried across colours comes close to recognition.
- Colour steps read off moveto point the right way but are half as long, so plain parallelograms through moveto fail, and doubled ones work. The concept space is compositional in direction; its scale differs between the types.
- Every comparison is paired (same network, same scenes) and carries the seed interval of chapter 13.
"""),
]
finish(str(BOOK / "14_concept_arithmetic.ipynb"), cells)
import nbformat
state = nbformat.read(str(BOOK / "14_concept_arithmetic.ipynb"), as_version=4).metadata.get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
assert state.get("state"), "the widget state must be stored in the notebook (the static book shows the controls from it)"
