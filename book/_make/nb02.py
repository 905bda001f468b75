import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 2. The sNNPB: a network whose output weights are chosen by a concept

**What you will learn**
- the two sub-networks of the sNNPB of {cite:t}`sugita2011`, with the layer sizes this kit uses;
- one forward pass, equation by equation, checked against the package;
- what *second order* means: the concept vector $\mathbf u$ does not enter the sensory pathway, it *sets the weights* from VR to the motors;
- Algorithm 1, the paper's learning rule, run live on Block 1, and recognition: finding a concept vector for examples the network has never been trained on.
"""),
("code", r"""
import numpy as np
import torch
import matplotlib.pyplot as plt

from snnpb import plots
from snnpb.data import generate_dataset
from snnpb.experiment import evaluate_network, training_arrays
from snnpb.interactions import block, parse_label, trained_mask
from snnpb.learning import TrainConfig, train
from snnpb.model import SNNPB, ModelConfig, motor_output, second_order_weights, sem_net, with_bias
from snnpb.recognition import RecognitionConfig, recognise, recognition_dataset
from snnpb.vision import see
from snnpb.world import single_scene

torch.set_printoptions(precision=3, sci_mode=False)
torch.set_grad_enabled(False)  # this chapter only evaluates the network; training has its own engine
config = ModelConfig("hue-linear")
print(config)
"""),
("md", r"""
## Two sub-networks

The **sem-net** (sensory-to-motor network) maps the retina code VI through a hidden layer H to a layer VR of "processed vision", both with tanh units (Eq. 7). The **pb-net** maps the parametric-bias vector PB, the *concept vector* $\mathbf u$ of an interaction, linearly to a layer sC (Eq. 9). sC has one node per connection from VR (and its bias unit) to each motor node, and those node values *are* the weights of the last layer (Eq. 8):

$$\mathrm{MO}_i(t) = \sum_{j=0}^{N_\mathrm{VR}} \mathrm{sC}_{ij}(\mathbf u)\,\mathrm{VR}_j(t), \qquad \mathrm{VR}_0 = 1 .$$

The paper's Fig. 3 gives the structure; the text does not give the sizes of H and PB, so the kit takes H = 20 and PB = 6 (see `snnpb.model.ModelConfig`).
"""),
("code", r"""
fig, ax = plt.subplots(figsize=(6.5, 5.5))
plots.draw_architecture(ax, config)
n_weights = {name: int(np.prod(shape)) for name, shape in config.weight_shapes.items()}
print("weights W:", n_weights, "total", sum(n_weights.values()))
"""),
("md", r"""
## One forward pass, by hand

Take one scene, compute its retina code, and push it through the equations with plain tensor operations. Every layer gets a bias unit, the constant 1 in front (`with_bias`). A network fresh from initialisation (weights uniform in $[-0.1, 0.1]$) and an arbitrary concept vector will do.
"""),
("code", r"""
net = SNNPB(config, seed=0)
W = net.weights()
scene = single_scene((70.0, 20.0), "cyan", dummy_xy=(60.0, -45.0), dummy_colour="magenta")
vi = torch.as_tensor(see(np.zeros((1, 3)), scene).encode("hue"), dtype=torch.float32)  # (1, 27)
u = torch.tensor([[0.5, -0.3, 0.2, 0.0, 0.1, -0.4]])  # (1, 6) a concept vector

h = torch.tanh(with_bias(vi) @ W["w_h_vi"].T)  # Eq. (7): (1, 20)
vr = torch.tanh(with_bias(h) @ W["w_vr_h"].T)  # Eq. (7): (1, 12)
sc = (with_bias(u) @ W["w_sc_pb"].T).reshape(1, 2, 13)  # Eq. (9): (1, 2, 13)
mo = torch.einsum("nij,nj->ni", sc, with_bias(vr))  # Eq. (8): (1, 2) = (vL, vR)

for name, x in [("VI", vi), ("H", h), ("VR", vr), ("sC", sc), ("MO", mo)]:
    print(f"{name:3s} shape {tuple(x.shape)}")
print("MO by hand:  ", mo)
print("MO by snnpb: ", net(vi, u))
assert torch.allclose(mo, net(vi, u))
"""),
("md", r"""
## Second order, made visible

The same VR activity gives different motor commands under different concept vectors, because $\mathbf u$ changes the weights sC, not the input. Below: the sC matrices of two concept vectors, and the wheel speeds they produce for the same retina.
"""),
("code", r"""
u_a = torch.tensor([0.5, -0.3, 0.2, 0.0, 0.1, -0.4])
u_b = -u_a
sc_a, sc_b = net.second_order_weights(u_a), net.second_order_weights(u_b)
fig, axes = plt.subplots(1, 2, figsize=(11, 2.6))
plots.plot_second_order_weights(axes, {"a": sc_a, "b": sc_b}, ["sC(u_a)", "sC(u_b = -u_a)"])
print("same VR, concept a -> (vL, vR) =", net(vi, u_a))
print("same VR, concept b -> (vL, vR) =", net(vi, u_b))
assert not torch.allclose(sc_a, sc_b)
assert torch.equal(net.sem_net(vi), vr), "u never touches the sem-net"
"""),
("md", r"""
## Algorithm 1 on Block 1

Training adjusts the shared weights $W$ and one concept vector $\mathbf u_i$ per trained interaction together, by steepest descent on the squared error between the network's output and the teacher's wheel speeds, summed over every step of every sequence (Eq. 10-12). Each iteration uses the whole data set once and applies the paper's momentum rule (Eq. 13-16):

$$\Delta X \leftarrow (1-\eta)\,\Delta X + \eta\,\delta X, \qquad X \leftarrow X + \alpha\,\Delta X, \qquad \delta X = -\partial E/\partial X .$$

The kit divides $E$ by the number of samples (this only rescales $\alpha$) and uses $\alpha = 2$, $\eta = 0.1$ for $W$ and for every $\mathbf u_i$, with the paper's 30,000 iterations. Block 1 trains a single interaction, orientto-cyan+0: 120 sequences, about two thousand samples, so the full run takes a few seconds here.
"""),
("code", r"""
data = generate_dataset(block(1), seed=0, jobs=2)
vi_all, target, concept = training_arrays(data, "hue-linear")
print(f"Block 1: {len(data.sequence_length)} sequences, {len(data)} samples, VI {tuple(vi_all.shape)}, targets {tuple(target.shape)}")
result = train(vi_all, target, concept, config, TrainConfig(seed=0, progress=False), labels=[i.label for i in block(1)])
print(f"optimiser: {result.metadata['optimiser']}, alpha_w {result.metadata['optimiser_settings']['alpha_w']}, eta_w {result.metadata['optimiser_settings']['eta_w']}")
print(f"error E: {result.curve_error[0]:.4f} at T = 0 -> {result.final_error:.5f} at T = {result.curve_iterations[-1]}")
fig, ax = plt.subplots(figsize=(6, 3.2))
plots.plot_learning_curve(ax, result.curve_iterations, result.curve_error)
ax.set_title("Block 1, hue + linear, seed 0")
assert result.final_error < 0.1 * result.curve_error[0]
"""),
("md", r"""
## Recognition and imitation

To imitate an interaction, the trained network first *recognises* it: shown 12 fresh teacher examples, it looks for the concept vector that reproduces them best, starting from $\mathbf u = 0$ and keeping $W$ frozen. With $W$ frozen the motor output is an affine function of $\mathbf u$, so the averaged error is a quadratic bowl; the kit runs the paper's momentum rule on it and also computes the bottom of the bowl exactly, which shows when the iterations have converged.
"""),
("code", r"""
examples = recognition_dataset(seed=0, jobs=2)
rec = recognise(result.model, examples, RecognitionConfig())
trained_u = result.concept_vectors[0]
recognised_u = rec.concept_vectors[parse_label("orientto-cyan+0").index]
print(f"{len(examples)} example steps for 36 interactions; mean error {rec.curve[0]:.4f} at u = 0 -> {rec.curve[-1]:.5f}")
print(f"largest gap to the exact optimum: {float((rec.error - rec.optimum_error).max()):.2e}")
print("trained    u(orientto-cyan+0):", np.round(trained_u.numpy(), 3))
print("recognised u(orientto-cyan+0):", np.round(recognised_u.numpy(), 3))
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(np.arange(len(rec.curve)) * RecognitionConfig().curve_every, rec.curve)
ax.axhline(float(rec.optimum_error.mean()), color="crimson", ls="--", label="exact optimum")
ax.set_yscale("log"); ax.set_xlabel("recognition iteration"); ax.set_ylabel("mean error over the 36"); ax.legend()
assert float((rec.error - rec.optimum_error).max()) < 1e-4
"""),
("md", r"""
With the recognised vectors the network drives the robot in 280 fresh scenes per interaction. Chapter 3 looks at this table in detail. The pattern is the one the paper reports for Block 1: the trained cell is high, neighbouring offsets and colours inherit part of the skill, and moveto stays far below it. One difference already shows: the paper's moveto row is zero everywhere, while here a recognised concept vector can add some forward drive, and a few moveto scenes toward the trained colour pass.
"""),
("code", r"""
evaluation = evaluate_network(result.model, "1", scenes=280, seed=0, jobs=2)
fig, ax = plt.subplots(figsize=(5, 4.5))
plots.plot_success_table(ax, evaluation.table.success, trained_mask(1), "Block 1, hue + linear, seed 0 (%)")
s = evaluation.table.success
print(f"orientto-cyan+0 {100 * s[3, 1]:.0f}%, moveto row at most {100 * s[0].max():.0f}%")
assert s[3, 1] > 0.8 and s[0].max() < 0.5 * s[3, 1]
"""),
("md", r"""
## Summary

- The sNNPB is a small feed-forward network whose last layer of weights is computed from a concept vector: the sem-net sees, the pb-net decides what seeing should do.
- Algorithm 1 trains weights and concept vectors together on all the data at once; Block 1's single interaction is learned in seconds.
- Recognition turns a handful of examples into a concept vector without changing any weight; the imitation test then runs that vector in closed loop.
"""),
]
build(str(BOOK / "02_the_snnpb.ipynb"), cells)
execute(str(BOOK / "02_the_snnpb.ipynb"))
