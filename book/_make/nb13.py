import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(BOOK.parent))
import numpy as np
from blocknb import finish
from snnpb import intervals
from snnpb.baselines import BASELINE_ITERATIONS, BASELINE_RECOGNITION_ITERATIONS, MODELS
from snnpb.interactions import trained_mask
from snnpb.reproduction import PRETRAINED, RESTARTS, group_summary, load_results, seed_tables

# Numbers the prose quotes, read from the shipped files when the notebook is made (the cells
# below recompute and assert them).
R = {m: load_results(model=m) for m in MODELS}
RS = {m: load_results(PRETRAINED / RESTARTS, model=m) for m in ("nnpb", "rnnpb")}
M3 = np.zeros((6, 6), bool); M3[0, 1:] = True
M4 = ~trained_mask("4"); M4[0] = False


def pct(s):
    return "–" if s is None else f"{100 * s.mean:.0f}%"


def nets(s):
    return "–" if s is None else ", ".join(f"{100 * v:.0f}" for v in s.per_network)


S = {(m, b): group_summary(R[m], b, mask) for m in MODELS for b, mask in (("3", M3), ("4", M4))}
SR = {(m, b): group_summary(RS[m], b, mask) for m in RS for b, mask in (("3", M3), ("4", M4))}
missing = [f"{m} Block {b}" for (m, b), s in S.items() if s is None or len(s.per_network) < 3]


def load_checkpoint_meta(path):
    from snnpb.checkpoint import load_checkpoint

    return load_checkpoint(path)[2]


def curve_at(m, it=3000):
    """(error at iteration `it`, final error, last iteration) of the Block 4 seed-0 network of a model."""
    from snnpb.checkpoint import load_checkpoint
    from snnpb.reproduction import network_name

    path = PRETRAINED / f"{network_name('4', 'hue-linear', 0, m)}.pt"
    if not path.exists():
        return None
    c = load_checkpoint(path)[3]
    i, e = np.asarray(c["iteration"]), np.asarray(c["error"])
    return float(e[i == it][0]), float(e[-1]), int(i[-1])


CURVES = {m: curve_at(m) for m in MODELS}
_rnn = [load_checkpoint_meta(PRETRAINED / f"block4-rnnpb-hue-linear-seed{k}.pt") for k in range(3)]
_b4 = sorted(load_results(seeds=None)[("4", "hue-linear")])
SEED_NOTE = ("" if len(_b4) >= 10 else f"This page was made with seeds {_b4[0]}-{_b4[-1]}; the rest of the ten were still training. "
             "The command above is resumable and finishes them. ")
RNN_SECONDS = float(np.mean([m_["seconds"] for m_ in _rnn]))
RNN_MS = float(np.mean([m_["ms_per_iteration"] for m_ in _rnn]))


def curve_text():
    have = {m: v for m, v in CURVES.items() if v is not None}
    if "rnnpb" not in have:
        return "The Block 4 RNNPB is not shipped yet; the figure shows the others."
    at = ", ".join(f"{m} {v[0]:.4f}" for m, v in have.items())
    fin = ", ".join(f"{m} {v[1]:.4f} (iteration {v[2]:,})" for m, v in have.items())
    return (f"At iteration 3,000 the errors are {at}. At the end of training they are {fin}. The RNNPB stops "
            f"at {BASELINE_ITERATIONS['rnnpb']:,} of the paper's 30,000 iterations, so its numbers here are a lower bound on what "
            "the recurrent family can do.")


def moveto_text():
    t = {m: seed_tables(R[m], "4", "hue-linear") for m in MODELS}
    mv = {m: 100 * v[:, 0].mean() for m, v in t.items() if v is not None}
    weak = [m for m, v in mv.items() if v < 60]
    if not weak:
        return ""
    return (f"But look at the moveto rows: these six interactions are *trained* in Block 4, and the sNNPB passes {mv['snnpb']:.0f}% of their scenes, "
            + " and ".join(f"the {m.upper()} only {mv[m]:.0f}%" for m in weak)
            + ". A network that learned moveto and then fails it in the test points at the step between, recognition, which is the next section's subject.")


def restart_text():
    pairs = [(m, b) for m in ("nnpb", "rnnpb") for b in ("3", "4") if SR.get((m, b)) is not None and S.get((m, b)) is not None]
    if not pairs:
        return "The restart evaluations are not shipped yet."
    parts = [f"{m.upper()} Block {b}: {pct(S[m, b])} from zero, {pct(SR[m, b])} with restarts (networks {nets(SR[m, b])})" for m, b in pairs]
    better = [SR[m, b].mean - S[m, b].mean for m, b in pairs]
    verdict = ("Restarts raise the first-order nets" if np.mean(better) > 0.05 else
               "Restarts change the first-order nets' results little")
    return "; ".join(parts) + f". {verdict} (mean change {100 * np.mean(better):+.0f} points)."
missing_r = [f"{m} Block {b}" for (m, b), s in SR.items() if s is None or len(s.per_network) < 3]

cells = [
("md", rf"""
# 13. Why second order? The ablation the paper claims

**What you will learn**
- what two first-order networks with parametric biases, trained on exactly the same data with the same learning rule, do on the test of Blocks 3 and 4;
- how to read a success cell with its noise: a 95% interval for the 280 scenes of one network and one for the spread between networks, and which differences are larger than both;
- why recognition, the step that finds a concept vector from examples, is easy for the sNNPB and hard for a first-order net.

## The claim

{{cite:t}}`sugita2011` argue in their discussion that the second-order structure is what makes the concept vectors compositional: an ordinary network with parametric biases, or Tani's recurrent RNNPB, would not learn to recombine a type and a target it never saw together. They show no numbers for it. This chapter runs that comparison. The two baselines live in `snnpb/baselines.py`:

- **NNPB** (first order): the concept vector u is one more *input* of the sem-net, next to the retina, so it only shifts the hidden layer's inputs; the readout VR → MO is one fixed weight matrix for every interaction. In the sNNPB, u instead sets the readout weights themselves (Eq. 9).
- **RNNPB** (first order, recurrent): an Elman network. The hidden layer also sees its own previous state through a context layer; it is trained by backpropagation through time over each whole sequence. Tani's RNNPB also predicts the next sensory input; ours predicts only the wheel speeds, like the sNNPB.

Layer sizes are the sNNPB's (H 20, VR 12, PB 6), the data are the shipped datasets of seeds 0-2, the learning rule is Algorithm 1 (Eq. 13-16, α = 2, η = 0.1), and recognition and imitation are the test of the block chapters. Two things differ and are stated where they matter. First, the iterations: the NNPB gets the paper's 30,000, the RNNPB {BASELINE_ITERATIONS['rnnpb']:,}. Backpropagation through time over every sequence is costly: the shipped Block 4 RNNPBs took {RNN_SECONDS:.0f} s each, about {RNN_MS:.0f} ms per iteration, and {BASELINE_ITERATIONS['rnnpb']:,} iterations is what the budget of about six minutes per network allows. (A first set, trained for 3,000 iterations and no longer shipped, reached 70% instead of 80% on the untrained orientto cells of Block 4, and 27% instead of 22% on the untrained moveto cells of Block 3: more training helped the RNNPB where much is trained.) Keep that in mind when reading the RNNPB's numbers. Second, recognition: for the sNNPB the error is a quadratic in u (chapter 2) and has one minimum. For the baselines it is not, so recognition runs the same momentum rule by backpropagation, {BASELINE_RECOGNITION_ITERATIONS['nnpb']:,} iterations (NNPB) and {BASELINE_RECOGNITION_ITERATIONS['rnnpb']:,} (RNNPB) from u = 0, and it can end in a poor local minimum.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import intervals, plots
from snnpb.baselines import BASELINE_ITERATIONS, BaselineConfig, MODELS
from snnpb.interactions import trained_mask
from snnpb.model import ModelConfig
from snnpb.reproduction import PRETRAINED, RESTARTS, chance_mean, group_summary, load_chance, load_results, seed_tables

results = {m: load_results(model=m) for m in MODELS}  # seeds 0-2, hue + linear
restarts = {m: load_results(PRETRAINED / RESTARTS, model=m) for m in ("nnpb", "rnnpb")}
chance = load_chance()
floor = chance_mean(chance)
for m in MODELS:
    print(f"{m:6s}", {b: sorted(results[m].get((b, "hue-linear"), {})) for b in ("3", "4")},
          "restarts:", {b: sorted(restarts.get(m, {}).get((b, "hue-linear"), {})) for b in ("3", "4")} if m != "snnpb" else "-")
n_weights = {"snnpb": sum(a * b for a, b in ModelConfig().weight_shapes.values()),
             **{m: sum(a * b for a, b in BaselineConfig(m).weight_shapes.values()) for m in ("nnpb", "rnnpb")}}
print("weights (biases included):", n_weights)
"""),
("md", rf"""
The sNNPB has more weights (its pb-net makes 2 × 13 readout weights from 7 inputs); the NNPB has fewer and the RNNPB, with its 20 context inputs, about as many. {"Not every network has landed yet: " + ", ".join(missing) + " are missing or incomplete; the tables below use what is shipped." if missing else "All twelve baseline networks are shipped beside the sNNPB's."}

## Block 3: moveto with colours never approached

Block 3 trains moveto-blue and orientto+0 for every colour; the test asks for moveto with the five other colours. Same heatmaps as chapter 5, one per network type (pale cells: not more than 5 points above the robot that never moves).
"""),
("code", r"""
fig = plots.plot_model_tables("3", results, chance)
"""),
("code", r"""
def group_figure(block, mask, title):
    # per kind of network: the mean over a group of cells, with seed and scene intervals
    rows = [{"label": plots.MODEL_TITLES[m], "summary": s} for m in MODELS
            if (s := group_summary(results[m], block, mask)) is not None]
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    plots.plot_group_intervals(ax, rows, chance=floor[mask].mean(), title=title)
    for r in rows:
        s = r["summary"]
        print(f"{r['label']:32s} mean {intervals.format_interval(s.mean, s.seed_lo, s.seed_hi)} over seeds; "
              f"networks {[round(100 * v) for v in s.per_network]}")
    return rows

untrained_moveto = np.zeros((6, 6), bool)
untrained_moveto[0, 1:] = True  # Block 3's test of recombination: moveto, colours other than blue
rows3 = group_figure("3", untrained_moveto, "Block 3: untrained moveto (5 colours), mean per network")
"""),
("md", rf"""
Bars are the mean over the three networks, with the 95% t-interval over networks (black). Dots are the single networks, each with the 95% Wilson interval of its 5 × 280 scenes. The scene intervals are a few points wide. The seed intervals are far wider, because networks of one kind differ from each other far more than one network differs from itself between two draws of scenes.

The sNNPB recombines in most cells (mean {pct(S['snnpb', '3'])}; networks {nets(S['snnpb', '3'])}). The first-order networks do too, but less reliably: NNPB {pct(S['nnpb', '3'])} (networks {nets(S['nnpb', '3'])}), RNNPB {pct(S['rnnpb', '3'])} (networks {nets(S['rnnpb', '3'])}). So the claim is not that a first-order network *cannot* drive up to a colour it was never taught to approach: some of ours do in most scenes. The next cell asks whether the sNNPB's advantage is larger than the seed-to-seed noise.
"""),
("code", r"""
def compare_to_snnpb(block, mask):
    a = seed_tables(results["snnpb"], block, "hue-linear")
    for m in ("nnpb", "rnnpb"):
        b = seed_tables(results[m], block, "hue-linear")
        if b is None:
            print(f"{m}: no networks yet")
            continue
        d, lo, hi, sig = intervals.compare_groups(a, b, mask)
        method = "Welch over networks" if len(a) >= 2 and len(b) >= 2 else "Newcombe, scenes pooled: scene noise only"
        print(f"sNNPB - {m}: {intervals.format_interval(d, lo, hi)} points, "
              f"{'larger than the noise' if sig else 'within the noise'} ({method}, {len(a)} vs {len(b)} networks)")

compare_to_snnpb("3", untrained_moveto)
"""),
("md", r"""
## Block 4: every untrained orientto cell

Block 4 trains 21 interactions (all six moveto and 15 orientto cells, SPEC 5). The 15 untrained orientto cells test whether offset and colour combine freely.
"""),
("code", r"""
fig = plots.plot_model_tables("4", results, chance)
"""),
("code", r"""
untrained_orient = ~trained_mask("4")
untrained_orient[0] = False  # every moveto is trained in Block 4
rows4 = group_figure("4", untrained_orient, "Block 4: untrained orientto (15 cells), mean per network")
compare_to_snnpb("4", untrained_orient)
"""),
("md", rf"""
In Block 4 the sNNPB reaches {pct(S['snnpb', '4'])} on the 15 untrained orientto cells (networks {nets(S['snnpb', '4'])}); the NNPB {pct(S['nnpb', '4'])} ({nets(S['nnpb', '4'])}) and the RNNPB {pct(S['rnnpb', '4'])} ({nets(S['rnnpb', '4'])}). The NNPB recombines offsets and colours about as well as the sNNPB. {moveto_text()}

"""),
("code", r"""
t4 = {m: seed_tables(results[m], "4", "hue-linear") for m in MODELS}
d, lo, hi, beyond = intervals.compare_groups(t4["snnpb"], t4["nnpb"], untrained_orient)
assert not beyond and intervals.group_means(t4["nnpb"], untrained_orient).mean() > 0.75  # the NNPB recombines too, within the noise of the sNNPB
assert t4["snnpb"][:, 0].mean() > 0.95 and t4["nnpb"][:, 0].mean() < 0.6  # but fails its trained moveto cells
"""),
("md", rf"""
## Is it the network or the recognition?

A low cell can mean two things: the network cannot produce the behaviour for any u, or recognition did not find the u that produces it. For the sNNPB the second cannot happen (the error is a quadratic in u, with a single minimum, computed exactly alongside the iterations). For the baselines it can: in the Block 3 NNPB of seed 0, recognition of the *trained* moveto-blue from zero ends at an error of 0.26, while the trained vector of the same network gives 0.003 on the same examples.

To separate the two, each baseline is also evaluated with recognition started from zero *and* from each of the network's trained concept vectors, keeping the start that ends lowest (`python -m snnpb reproduce --model nnpb rnnpb --recognition-restarts`, files in `snnpb/pretrained/restarts/`). This departs from the paper's recognition, which always starts from zero, and it gives the baselines the benefit of the doubt. {("Not yet shipped: " + ", ".join(missing_r) + ".") if missing_r else ""}
"""),
("code", r"""
import json
import torch
from snnpb.checkpoint import load_checkpoint
from snnpb.recognition import recognition_dataset

nnpb0, u_trained, meta0, _ = load_checkpoint(PRETRAINED / "block3-nnpb-hue-linear-seed0.pt")
recognised_error = json.loads((PRETRAINED / "block3-nnpb-hue-linear-seed0.json").read_text())["recognition_error"]["moveto-blue"]
examples = recognition_dataset(seed=0)  # the 12 examples per interaction that recognition saw
rows = examples.step_interaction() == 0  # moveto-blue is interaction 0
with torch.no_grad():
    mo = nnpb0.forward_samples(examples.vision("hue")[rows], u_trained[meta0["interactions"].index("moveto-blue")])
trained_error = float(((mo - torch.as_tensor(examples.speeds[rows])) ** 2).sum(-1).mean())
print(f"moveto-blue, Block 3 NNPB seed 0: error {recognised_error:.3f} with the recognised vector, {trained_error:.4f} with the trained one")
assert recognised_error > 20 * trained_error
"""),
("code", r"""
for block, mask, name in (("3", untrained_moveto, "untrained moveto"), ("4", untrained_orient, "untrained orientto")):
    for m in ("nnpb", "rnnpb"):
        plain, again = seed_tables(results[m], block, "hue-linear"), seed_tables(restarts[m], block, "hue-linear")
        if plain is None or again is None:
            print(f"Block {block} {m}: restarts not shipped yet")
            continue
        a, b = intervals.summarise_group(plain, mask), intervals.summarise_group(again, mask)
        print(f"Block {block} {name:18s} {m:5s}: from zero {100 * a.mean:3.0f}% {[round(100 * v) for v in a.per_network]}, "
              f"with restarts {100 * b.mean:3.0f}% {[round(100 * v) for v in b.per_network]}")
"""),
("md", rf"""
{restart_text()} Where restarts help, part of the gap in the tables above is recognition, not the network: the first-order net *can* produce the untrained behaviour, but gradient descent from zero does not find the vector that does. That is a real difference between the architectures, only not the one the paper names. In the sNNPB the concept vector enters the output linearly (Eq. 8-9), so recognising a concept is a least-squares problem. A first-order net passes u through a squashing function, and recognition becomes a search.

## Learning curves

The same data and rule, one network of each kind on Block 4 (seed 0). The RNNPB stops at {BASELINE_ITERATIONS['rnnpb']:,} iterations.
"""),
("code", r"""
from snnpb.checkpoint import load_checkpoint
from snnpb.reproduction import network_name

curves, final = {}, {}
for m in MODELS:
    path = PRETRAINED / f"{network_name('4', 'hue-linear', 0, m)}.pt"
    if path.exists():
        curve = load_checkpoint(path)[3]
        curves[plots.MODEL_TITLES[m]] = [curve]
        it, err = np.asarray(curve["iteration"]), np.asarray(curve["error"])
        final[m] = (float(err[it == 3000][0]), float(err[-1]), int(it[-1]))
fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
plots.plot_learning_curves(ax, curves)
for m, (e3, e, n) in final.items():
    print(f"{m:6s}: error {e3:.4f} at iteration 3,000, {e:.4f} at {n:,}")
"""),
("md", curve_text() + r"""

## Error bars against the paper: Block 4 with more seeds

Chapter 6 compares our Block 4 (hue + linear) with Fig. 8 on three networks. Here the same setup has more networks, made by the same command (`python -m snnpb reproduce --blocks 4 --setups hue-linear --seeds 0 1 2 3 4 5 6 7 8 9`). The book's block chapters keep their three-seed tables; this is a result of its own. Each cell's difference from the paper gets a 95% interval that adds our seed-to-seed spread and the binomial noise of the paper's number (one network of 280 scenes assumed, since the paper does not say). Pale cells: the difference is within that noise.
"""),
("code", r"""
from snnpb.paper import paper_table

all_seeds = load_results(seeds=None)[("4", "hue-linear")]
t10 = np.stack([all_seeds[k] for k in sorted(all_seeds)])  # (n_seeds, 6, 6)
vs_paper = intervals.compare_to_reference(t10, paper_table("4", "hue-linear"))
mask4 = trained_mask("4")
fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
plots.plot_success_table(axes[0], t10.mean(0), mask4, f"ours, mean of {len(t10)} seeds (%)")
plots.plot_difference_table(axes[1], vs_paper.difference, mask4, "ours minus paper (points); pale: within the noise")
plots.grey_out(axes[1], ~vs_paper.significant)
m, lo, hi = intervals.t_interval(t10[:, ~mask4].mean(1))
print(f"seeds {sorted(all_seeds)}; untrained cells: mean {intervals.format_interval(m, lo, hi)} over networks")
print(f"cells different from the paper beyond the noise: {int(vs_paper.significant.sum())} of 36, "
      f"{int((vs_paper.significant & (vs_paper.difference > 0)).sum())} of them above it")
"""),
("md", rf"""
{SEED_NOTE}With more networks the interval of the untrained mean narrows to a few points. Where our cells differ from the paper's by more than the noise, ours are almost always the higher ones (the cell above counts them). SPEC 12 asks for every untrained cell above 73%.
"""),
("code", r"""
assert len(t10) >= 3 and lo > 0.8  # the Block 4 claim: untrained cells high, with the seed interval above 80%
assert (vs_paper.significant & (vs_paper.difference < 0)).sum() <= 3  # hardly any cell significantly below the paper
"""),
("md", r"""
## What holds and what does not
"""),
]


def verdict():
    lines = ["| | sNNPB | NNPB | RNNPB |", "|---|---|---|---|"]
    for b, name in (("3", "Block 3, untrained moveto (5 cells)"), ("4", "Block 4, untrained orientto (15 cells)")):
        lines.append(f"| {name}, recognition from zero | {pct(S['snnpb', b])} | {pct(S['nnpb', b])} | {pct(S['rnnpb', b])} |")
        lines.append(f"| {name}, recognition with restarts | (same: exact) | {pct(SR.get(('nnpb', b)))} | {pct(SR.get(('rnnpb', b)))} |")
    return "\n".join(lines)


def verdict_bullets():
    best = max(((v, m, b, k) for (m, b), g_ in S.items() if m != "snnpb" and g_ is not None for k, v in enumerate(g_.per_network)), default=None)
    out = []
    if best is not None and best[0] > 0.5:
        v, m, b, k = best
        out.append(f"- The paper's claim read strictly, that first-order networks *cannot* learn this compositionality, does not hold here. "
                   f"Some first-order networks trained on the same data recombine type and target; the best, the {m.upper()} of seed {k} "
                   f"in Block {b}, passes {100 * v:.0f}% of the untrained cells' scenes with recognition from zero.")
    else:
        out.append("- No first-order network here recombines type and target in most scenes: the paper's claim holds on these networks.")
    sig = []
    for b, mask in (("3", M3), ("4", M4)):
        a_ = seed_tables(R["snnpb"], b, "hue-linear")
        for m in ("nnpb", "rnnpb"):
            t = seed_tables(R[m], b, "hue-linear")
            if a_ is not None and t is not None and len(t) >= 2:
                d, lo, hi, yes = intervals.compare_groups(a_, t, mask)
                sig.append(f"Block {b} {m.upper()} {100 * d:+.0f} points ({'beyond' if yes else 'within'} the seed noise)")
    beyond = [x for x in sig if "beyond" in x]
    out.append("- sNNPB minus baseline, on the group means with recognition from zero: " + "; ".join(sig) + ". "
               + ("Only " + " and ".join(b_.split(" (")[0] for b_ in beyond) + (" exceeds" if len(beyond) == 1 else " exceed") + " the seed noise." if beyond else
                  "None of these exceeds the seed-to-seed noise of three networks per kind.")
               + " What the sNNPB has for certain is an exact recognition (a quadratic in u).")
    out.append("- " + restart_text())
    out.append("- Three networks per kind are few: where a Welch interval includes zero, the difference is not established. "
               "Ten networks per kind, as for the sNNPB's Block 4 above, would settle it.")
    return "\n".join(out)


cells += [
("md", verdict() + "\n\nMeans over the networks of each kind; the per-network numbers and intervals are above.\n\n" + verdict_bullets()),
("code", r"""
s3 = {r["label"]: r["summary"] for r in rows3}
sn = s3[plots.MODEL_TITLES["snnpb"]]
assert sn.mean > 0.7 and len(sn.per_network) == 3  # the sNNPB recombines in Block 3
assert all(s.mean > floor[untrained_moveto].mean() + 0.05 for s in s3.values())  # every kind is above the still robot
assert max(v for s in s3.values() for v in s.scene_hi - s.scene_lo) < 0.07  # scene noise of a 5-cell group: a few points
assert max(s.seed_hi - s.seed_lo for s in s3.values()) > 0.3  # the seed spread is far larger
"""),
("md", r"""
## Summary

- Two first-order baselines, trained like the sNNPB, test the paper's untested claim. In Block 4 the feed-forward NNPB recombines offsets and colours about as well as the sNNPB, and in Block 3 single first-order networks drive up to colours never approached. "Cannot" is too strong.
- The clearest difference is recognition. The sNNPB's error is quadratic in the concept vector; a first-order net's is not, and from zero its recognition misses vectors the network can use, even for trained interactions. Started from the trained vectors as well, the first-order nets come much closer to the sNNPB.
- The RNNPB had 12,000 of the paper's 30,000 iterations (the cost of backpropagation through time); its results are a lower bound.
- Every comparison carries two intervals: scene noise (small, a few points) and seed-to-seed spread (large). Only differences beyond the second are findings; with three networks per kind few of them are.

Next: building concept vectors by arithmetic instead of recognition.
"""),
]
finish(str(BOOK / "13_why_second_order.ipynb"), cells)
