"""First-order baselines for the ablation the paper claims but does not show (issue 7).

Sugita, Tani & Butz (2011) argue (section "Discussion") that a first-order network with
parametric biases, and Tani's recurrent RNNPB (Tani 2003; Tani, Ito & Sugita 2004), could not
learn the compositional structure the sNNPB learns. They give no numbers. This module builds two
such networks so the claim can be tested on the same data, learning rule, recognition and
imitation test as the sNNPB:

    nnpb    [1, VI(t), PB] --tanh--> H --tanh--> VR --linear--> MO(t)
            PB is an extra *input* of the sem-net (PB -> H). The readout w_MO<-VR is an ordinary
            weight matrix, the same for every concept: it does not depend on PB (first order).
    rnnpb   [1, VI(t), PB, C(t)] --tanh--> H(t) --tanh--> VR --linear--> MO(t),  C(t) = H(t-1)
            an Elman network (context layer C = copy of the previous hidden state, zero at t = 0)
            with PB as extra input: the RNNPB family, trained by backpropagation through time.

Sizes are the sNNPB's where they apply (H 20, VR 12, PB 6; VI and MO from the setup), initial
weights uniform in [-0.1, 0.1], every u_i starts at zero. What is ours, not Tani's: the RNNPB
here predicts only the motor command MO(t) from the retina (Tani's RNNPB also predicts the next
sensory state), its context is the Elman copy of H, and both are trained with the paper's
Algorithm 1 (Eq. 13-16, full batch, error averaged over samples) instead of their original
schedules. Gradients come from torch autograd; recognition fits u with W frozen by the same
momentum rule (Eq. 13-14), since the error is not quadratic in u here (it is for the sNNPB,
`recognition.py`).
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from .learning import BlockedGradients, PaperMomentum, TrainConfig, TrainResult, algorithm1_iterations, error_scale, single_threaded_libraries
from .model import SETUPS, SetupSizes, check_setup, decode_motor, encode_motor, register_weights, with_bias

BASELINE_MODELS = ("nnpb", "rnnpb")
MODELS = ("snnpb",) + BASELINE_MODELS  # every model `--model` accepts
BASELINE_WEIGHT_NAMES = ("w_h_in", "w_vr_h", "w_mo_vr")

# Iterations of Algorithm 1 for the shipped baselines, chosen by measured cost (issue 7 budget:
# 12 networks < ~60 core-minutes, one RNNPB <= ~6 min on one core). One NNPB iteration on the
# blocked engine costs ~3 ms on Block 3 and ~10 ms on Block 4 (one core; up to ~45 ms when the
# shared machine is busy), so the NNPB gets the paper's 30,000. One RNNPB iteration, a full BPTT
# pass over every sequence (Block 4: 2,520 sequences of up to 126 steps), was first measured at
# 100-150 ms while the machine was busy, and a first set of networks got 3,000 iterations; they
# then took only ~28 ms per iteration, so the shipped RNNPBs were retrained with 12,000, what the
# budget allows (~90 s per Block 3 and ~6 min per Block 4 network, each checkpoint's "seconds").
# book/13 sets the learning curve beside the sNNPB's at the same iteration.
BASELINE_ITERATIONS = {"nnpb": 30_000, "rnnpb": 12_000}
# The learning coefficient alpha (Eq. 14, 16) of the baselines: the sNNPB's alpha = 2 (error
# averaged over samples) trains both smoothly on Block 4 (seed 0, first 1,500 / 300 iterations
# measured); eta stays 0.1.
BASELINE_ALPHA = {"nnpb": 2.0, "rnnpb": 2.0}
# Recognition iterations (Eq. 13-14 on u, W frozen, from u = 0); each JSON result records how
# much any E_c still fell over the last 10% of them ("recognition_converged_gap").
BASELINE_RECOGNITION_ITERATIONS = {"nnpb": 3_000, "rnnpb": 1_500}


def check_model(model: str) -> str:
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; valid models: {', '.join(MODELS)}")
    return model


@dataclass(frozen=True)
class BaselineConfig(SetupSizes):
    """Layer sizes of a first-order baseline; the sNNPB's sizes where they apply (SPEC 7)."""

    model: str = "nnpb"  # 'nnpb' (first order, feed-forward) or 'rnnpb' (Elman, BPTT)
    setup: str = "hue-linear"  # visual and motor code, as for the sNNPB (SPEC 7)
    n_vi: int | None = None  # VI nodes; None: from the setup (27 hue, 36 RGB)
    n_h: int = 20  # H nodes, tanh (as the sNNPB); the RNNPB's context layer has as many
    n_vr: int = 12  # VR nodes, tanh (as the sNNPB)
    n_pb: int = 6  # PB nodes = length of a concept vector u_i (as the sNNPB)
    n_mo: int | None = None  # MO nodes; None: from the setup (2 linear, 10 Gaussian)
    init_range: float = 0.1  # initial weights uniform in [-init_range, init_range] (paper)

    def __post_init__(self):
        if self.model not in BASELINE_MODELS:
            raise ValueError(f"unknown baseline model {self.model!r}; valid: {', '.join(BASELINE_MODELS)}")
        self._resolve_setup_sizes()

    @property
    def recurrent(self) -> bool:
        return self.model == "rnnpb"

    @property
    def n_in(self) -> int:
        """Inputs of H besides the bias: VI, PB and (RNNPB) the context layer."""
        return self.n_vi + self.n_pb + (self.n_h if self.recurrent else 0)

    @property
    def weight_shapes(self) -> dict[str, tuple[int, int]]:
        """Column 0 of each matrix is the bias unit; w_h_in's columns are [1, VI, PB, (C)]."""
        return {
            "w_h_in": (self.n_h, 1 + self.n_in),  # w_{H <- [VI, PB, C]}
            "w_vr_h": (self.n_vr, 1 + self.n_h),  # w_{VR <- H}
            "w_mo_vr": (self.n_mo, 1 + self.n_vr),  # w_{MO <- VR}: fixed readout, no PB
        }

    def to_dict(self) -> dict:
        return asdict(self)


def init_baseline_weights(config: BaselineConfig, seed: int = 0, dtype=torch.float32) -> dict[str, torch.Tensor]:
    """W^0 uniform in [-init_range, init_range], drawn in float64 from a seeded generator."""
    gen = torch.Generator().manual_seed(int(seed))
    r = config.init_range
    return {name: ((torch.rand(shape, generator=gen, dtype=torch.float64) * 2.0 - 1.0) * r).to(dtype)
            for name, shape in config.weight_shapes.items()}


# ---------------------------------------------------------------------------------------------
# Sequences: time-major, longest first (for BPTT)
# ---------------------------------------------------------------------------------------------


@dataclass
class Prepared:
    """A dataset laid out once for many error evaluations. Sequences are sorted longest first
    and the samples put in time-major order (every sequence's step 0, then every step 1, ...),
    so at step t the sequences still running are the first alive[t] rows of that step.

    x (S, 1+N_VI): [1, VI] of every row; target (S, N_MO); row_concept (S,) concept index of
    every row; seq_concept (Q,) of every sorted sequence; alive (T,) sequences running at t;
    order (S,): the caller's sample index of every row."""

    x: torch.Tensor  # (S, 1 + N_VI)
    target: torch.Tensor  # (S, N_MO)
    row_concept: torch.Tensor  # (S,) int64
    seq_concept: torch.Tensor  # (Q,) int64
    alive: list  # (T,) ints, non-increasing
    order: np.ndarray  # (S,) int64

    @classmethod
    def build(cls, vi, target, concept_index, lengths, dtype=torch.float32) -> "Prepared":
        lengths = np.asarray(lengths, np.int64)
        concept_index = np.asarray(concept_index, np.int64)
        if lengths.sum() != len(concept_index) or (lengths < 1).any():
            raise ValueError(f"sequence lengths sum to {lengths.sum()} but there are {len(concept_index)} samples")
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        by_len = np.argsort(-lengths, kind="stable")  # longest first
        sl, ss = lengths[by_len], starts[by_len]
        alive = [int((sl > t).sum()) for t in range(int(sl[0]))]
        order = np.concatenate([ss[:k] + t for t, k in enumerate(alive)])  # (S,)
        x = with_bias(torch.as_tensor(np.asarray(vi)[order], dtype=dtype))
        return cls(x=x, target=torch.as_tensor(np.asarray(target)[order], dtype=dtype),
                   row_concept=torch.as_tensor(concept_index[order]), seq_concept=torch.as_tensor(concept_index[ss]),
                   alive=alive, order=order)


# ---------------------------------------------------------------------------------------------
# The networks
# ---------------------------------------------------------------------------------------------


class FirstOrderPB(nn.Module):
    """NNPB or RNNPB (see the module docstring). Holds W; concept vectors u are passed in.

    net.forward_samples(vi, u)       NNPB: vi (S, N_VI), u (S, N_PB) or (N_PB,) -> MO (S, N_MO)
    net.forward_prepared(data, U)    both: every step of the sequences of a `Prepared`
                                     dataset, U (n_concepts, N_PB) -> MO (S, N_MO)
    """

    kind = "baseline"

    def __init__(self, config: BaselineConfig = BaselineConfig(), seed: int = 0, dtype=torch.float32, weights: dict | None = None):
        super().__init__()
        self.config = config
        weights = init_baseline_weights(config, seed, dtype) if weights is None else weights
        register_weights(self, config.weight_shapes, weights, dtype, f"{config.model} {config.setup!r}")

    @property
    def model(self) -> str:
        return self.config.model

    # pieces ------------------------------------------------------------------------------------
    def _split_in(self, w_h_in):
        c = self.config
        w_vi = w_h_in[:, : 1 + c.n_vi]  # (N_H, 1+N_VI) bias and VI columns
        w_pb = w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb]  # (N_H, N_PB)
        w_ctx = w_h_in[:, 1 + c.n_vi + c.n_pb :]  # (N_H, N_H) context columns (RNNPB), else empty
        return w_vi, w_pb, w_ctx

    def readout(self, h: torch.Tensor, w: dict | None = None) -> torch.Tensor:
        """H (N, N_H) -> MO (N, N_MO): VR = tanh(w_VR<-H [1, H]), MO = w_MO<-VR [1, VR]. No PB."""
        w = w or self._w()
        vr = torch.tanh(with_bias(h) @ w["w_vr_h"].T)  # (N, N_VR)
        return with_bias(vr) @ w["w_mo_vr"].T  # (N, N_MO)

    def _w(self):
        return {k: getattr(self, k) for k in BASELINE_WEIGHT_NAMES}

    def hidden_step(self, vi, u, context=None, w: dict | None = None) -> torch.Tensor:
        """H(t) = tanh(w_H<-in [1, VI(t), u, C(t)]): vi (N, N_VI), u (N, N_PB), context (N, N_H)."""
        w = w or self._w()
        w_vi, w_pb, w_ctx = self._split_in(w["w_h_in"])
        a = with_bias(vi) @ w_vi.T + u @ w_pb.T  # (N, N_H)
        if self.config.recurrent:
            a = a + context @ w_ctx.T
        return torch.tanh(a)

    def forward_samples(self, vi, u, w: dict | None = None) -> torch.Tensor:
        """NNPB only: MO (S, N_MO) of independent samples. u (S, N_PB) or (N_PB,) shared."""
        if self.config.recurrent:
            raise ValueError("the RNNPB needs whole sequences: use forward_sequences")
        vi = self._as_input(vi)
        u = torch.as_tensor(u, dtype=vi.dtype).expand(vi.shape[0], -1)
        return self.readout(self.hidden_step(vi, u, w=w), w)

    def forward_prepared(self, data: "Prepared", u: torch.Tensor, w: dict | None = None) -> torch.Tensor:
        """MO (S, N_MO) of every sample of `data`, rows in its time-major order; u (n_concepts,
        N_PB). The NNPB treats every step alone; the RNNPB unrolls its context through time, so
        the gradient of the result is backpropagation through time."""
        w = w or self._w()
        c = self.config
        w_in = w["w_h_in"]
        drive = data.x @ w_in[:, : 1 + c.n_vi].T  # (S, N_H): bias + VI drive of every step, one product
        pb = u @ w_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb].T  # (n_concepts, N_H): PB drive of each concept
        if not c.recurrent:
            return self.readout(torch.tanh(drive + pb[data.row_concept]), w)
        w_ctx = w_in[:, 1 + c.n_vi + c.n_pb :]  # (N_H, N_H) context columns
        pb_seq = pb[data.seq_concept]  # (Q, N_H), the same at every step of a sequence
        hs, h, a = [], torch.zeros(len(data.seq_concept), c.n_h, dtype=drive.dtype), 0
        for k in data.alive:
            h = torch.tanh(drive[a : a + k] + pb_seq[:k] + h[:k] @ w_ctx.T)  # (k, N_H) H(t), C(t) = H(t-1)
            hs.append(h)
            a += k
        return self.readout(torch.cat(hs), w)

    def wheel_speeds(self, vi, u) -> torch.Tensor:
        """NNPB policy of independent steps: (N, 2) decoded and clipped to [-1, 1]."""
        with torch.no_grad():
            return decode_motor(self.forward_samples(vi, u), self.config.setup).clamp(-1.0, 1.0)

    def make_policy(self, episode_concepts: torch.Tensor) -> "BaselinePolicy":
        return BaselinePolicy(self, episode_concepts)

    def _as_input(self, vi) -> torch.Tensor:
        vi = torch.as_tensor(vi, dtype=self.w_h_in.dtype)
        if vi.dim() != 2 or vi.shape[1] != self.config.n_vi:
            raise ValueError(f"VI must have shape (N, {self.config.n_vi}) for setup {self.config.setup!r}, got {tuple(vi.shape)}")
        return vi

    def weights(self) -> dict[str, torch.Tensor]:
        return {name: p.detach().clone() for name, p in self.named_parameters()}


class BaselinePolicy:
    """A trained baseline as a closed-loop policy. The RNNPB keeps one context per episode,
    zero at step 0 (as in training, where every sequence starts from the start pose)."""

    def __init__(self, net: FirstOrderPB, episode_concepts: torch.Tensor):
        self.net = net
        self.u = torch.as_tensor(episode_concepts, dtype=net.w_h_in.dtype)  # (E, N_PB)
        self.context = torch.zeros(self.u.shape[0], net.config.n_h, dtype=self.u.dtype)  # (E, N_H)

    def __call__(self, obs) -> np.ndarray:
        cfg = self.net.config
        e = torch.as_tensor(obs.episodes)
        with torch.no_grad():
            vi = self.net._as_input(obs.vision(cfg.visual_code))  # (N, N_VI)
            if obs.step == 0:
                self.context[e] = 0.0
            h = self.net.hidden_step(vi, self.u[e], self.context[e])  # (N, N_H)
            if cfg.recurrent:
                self.context[e] = h
            return decode_motor(self.net.readout(h), cfg.setup).clamp(-1.0, 1.0).numpy()


# ---------------------------------------------------------------------------------------------
# Error and gradients (autograd), Algorithm 1
# ---------------------------------------------------------------------------------------------


def baseline_error(net: FirstOrderPB, w: dict, u: torch.Tensor, data: Prepared, scale: float) -> torch.Tensor:
    """E of Eq. (10)-(12) (times scale): squared motor error summed over every step of every
    sequence; u (n_concepts, N_PB)."""
    return scale * ((net.forward_prepared(data, u, w) - data.target) ** 2).sum()


def baseline_error_and_gradients(net: FirstOrderPB, weights: dict, u, data: Prepared, scale: float):
    """(E, {name: dE/dW}, dE/dU) by autograd (BPTT for the RNNPB). Inputs are not modified."""
    w = {k: torch.as_tensor(v).detach().clone().requires_grad_(True) for k, v in weights.items()}
    uu = torch.as_tensor(u).detach().clone().requires_grad_(True)
    e = baseline_error(net, w, uu, data, scale)
    e.backward()
    return float(e.detach()), {k: v.grad for k, v in w.items()}, uu.grad


class _EngineSizes:
    """The layer sizes BlockedGradients reads, for a net whose 'VI' is [VI, PB]."""

    def __init__(self, config: BaselineConfig):
        self.n_vi, self.n_h, self.n_vr, self.n_mo = config.n_vi + config.n_pb, config.n_h, config.n_vr, config.n_mo


class FirstOrderBlocked(BlockedGradients):
    """The NNPB's E and exact gradients on the sNNPB's fast blocked engine (`learning.py`).

    Blocks hold samples of one concept, so the NNPB's PB input u_c is the same for every column
    of a block: it is written into extra rows of the block's input [1; VI; u_c] before each
    pass, and the readout w_MO<-VR takes the place of sC, the same for every block (first
    order). dE/du_c = w_H<-PB^T (sum over c's samples of dE/d(H pre-activation)), and that sum
    is the bias column of the per-block gradient of w_H<-in (the bias input is 1 on samples,
    0 on padding). Tested against `baseline_error_and_gradients` (autograd)."""

    def __init__(self, vi, mo_target, concept_index, n_concepts: int, config: BaselineConfig,
                 dtype=np.float32, threads: int = 0):
        if config.recurrent:
            raise ValueError("the blocked engine handles the feed-forward NNPB only")
        vi = np.asarray(vi, dtype=dtype)
        vi_pb = np.concatenate([vi, np.zeros((len(vi), config.n_pb), dtype)], axis=1)  # (S, N_VI + N_PB)
        super().__init__(vi_pb, mo_target, concept_index, n_concepts, _EngineSizes(config), dtype, threads)
        self.baseline = config

    def error_and_gradients(self, w_h_in, w_vr_h, w_mo_vr, u, scale: float):
        """E * scale and (dE/dw_h_in, dE/dw_vr_h, dE/dw_mo_vr), dE/dU, numpy arrays."""
        c = self.baseline
        self.x[:, 1 + c.n_vi :, :] = u.astype(self.dtype)[self.concept][:, :, None]  # u_c in every column
        self.x[:, 1 + c.n_vi :, :] *= self.mask  # 0 in padding columns, as the rest of x
        self.sc_blocks[...] = w_mo_vr  # (P, N_MO, 1+N_VR): one readout for every block
        self.sc_t_blocks[...] = w_mo_vr[:, 1:].T
        w_vr_h_t = np.ascontiguousarray(w_vr_h[:, 1:].T)
        args = (w_h_in, w_vr_h, w_vr_h_t)
        with np.errstate(all="ignore"):  # overflow shows up as a non-finite E, checked by the caller
            self._run_workers(args)
            two_s = 2.0 * scale
            g_h_in = two_s * self.g_h_vi.sum(0)  # (N_H, 1+N_VI+N_PB)
            g_vr_h = two_s * self.g_vr_h.sum(0)  # (N_VR, 1+N_H)
            g_mo_vr = two_s * self.g_sc.sum(0)  # (N_MO, 1+N_VR)
            d_pre = np.zeros((self.n_concepts, c.n_h), self.dtype)  # sum of dE/d(H pre-act.) per concept
            d_pre[self._present] = np.add.reduceat(self.g_h_vi[:, :, 0], self._first_block, axis=0)
            g_u = two_s * d_pre @ w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb]  # (n_c, N_PB)
            e = scale * float(sum(w.e.sum() for w in self._workers))
        return e, (g_h_in.astype(self.dtype), g_vr_h.astype(self.dtype), g_mo_vr.astype(self.dtype)), g_u.astype(self.dtype)


class RecurrentEngine:
    """The RNNPB's E and exact BPTT gradients by a hand-written backward pass (numpy).

    Every array is feature-major with the samples as columns in the `Prepared` time-major
    order, so the steps t of all running sequences are one contiguous column range and every
    layer that does not recur (VI -> H drive, H -> VR -> MO, and all weight gradients) is one
    product over all samples; only H(t) = tanh(drive(t) + w_H<-C H(t-1)) and its backward
    d(t-1) += w_H<-C^T d(t) loop over the steps. Tested against autograd
    (`baseline_error_and_gradients`), which the tests check against finite differences."""

    def __init__(self, data: Prepared, n_concepts: int, config: BaselineConfig, dtype=np.float32):
        self.config, self.dtype, self.n_concepts = config, np.dtype(dtype), int(n_concepts)
        x = data.x.numpy().T  # (1+N_VI, S)
        s = x.shape[1]
        self.row_concept = data.row_concept.numpy()  # (S,)
        n_x = 1 + config.n_vi
        # one stacked input z = [1; VI; onehot(concept); C] (N_X + n_c + N_H, S), so that every
        # input-weight gradient (and the per-concept sums for dE/du) is one product d @ z^T
        self.z = np.zeros((n_x + self.n_concepts + config.n_h, s), dtype)
        self.z[:n_x] = x
        self.z[n_x + self.row_concept, np.arange(s)] = 1.0
        self.x = self.z[:n_x]  # (1+N_VI, S) view
        self.ctx = self.z[n_x + self.n_concepts :]  # (N_H, S) view: C(t) = H(t-1) of each column (0 at t = 0)
        self.t = np.ascontiguousarray(data.target.numpy().T, dtype)  # (N_MO, S)
        self.alive = list(data.alive)
        self.start = np.concatenate([[0], np.cumsum(self.alive)[:-1]]).astype(int)  # first column of step t
        self.h = np.zeros((1 + config.n_h, s), dtype)  # [1; H]
        self.h[0] = 1.0
        self.vr = np.ones((1 + config.n_vr, s), dtype)  # [1; VR]
        self.n_samples = s

    def close(self):
        pass

    def error_and_gradients(self, w_h_in, w_vr_h, w_mo_vr, u, scale: float):
        """E * scale and (dE/dw_h_in, dE/dw_vr_h, dE/dw_mo_vr), dE/dU, numpy arrays."""
        c, dt = self.config, self.dtype
        n_vi, n_pb = c.n_vi, c.n_pb
        w_vi, w_pb, w_ctx = w_h_in[:, : 1 + n_vi], w_h_in[:, 1 + n_vi : 1 + n_vi + n_pb], w_h_in[:, 1 + n_vi + n_pb :]
        h, ctx, vr = self.h[1:], self.ctx, self.vr
        drive = w_vi @ self.x  # (N_H, S)
        drive += (w_pb @ u.T.astype(dt))[:, self.row_concept]  # + w_H<-PB u_c
        for t, (a, k) in enumerate(zip(self.start, self.alive)):  # forward through time
            if t:
                p = self.start[t - 1]
                ctx[:, a : a + k] = h[:, p : p + k]
                drive[:, a : a + k] += w_ctx @ ctx[:, a : a + k]
            np.tanh(drive[:, a : a + k], out=h[:, a : a + k])
        np.tanh(w_vr_h @ self.h, out=vr[1:])  # VR (N_VR, S)
        r = w_mo_vr @ vr - self.t  # (N_MO, S) MO - MO_hat
        e = scale * float(np.vdot(r, r))
        two_s = dt.type(2.0 * scale)
        r *= two_s  # dE/dMO
        g_mo_vr = r @ vr.T  # (N_MO, 1+N_VR)
        d_vr = w_mo_vr[:, 1:].T @ r  # (N_VR, S)
        d_vr *= 1.0 - vr[1:] ** 2
        g_vr_h = d_vr @ self.h.T  # (N_VR, 1+N_H)
        d = w_vr_h[:, 1:].T @ d_vr  # (N_H, S) dE/dH from the readout; becomes dE/d(pre-activation)
        carry = np.zeros((c.n_h, len(self.alive) and self.alive[0]), dt)  # dE/dH(t) through the context
        w_ctx_t = np.ascontiguousarray(w_ctx.T)
        for t in range(len(self.alive) - 1, -1, -1):  # backward through time
            a, k = self.start[t], self.alive[t]
            g = d[:, a : a + k]
            g += carry[:, :k]
            g *= 1.0 - h[:, a : a + k] ** 2
            if t:
                carry[:, :k] = w_ctx_t @ g
        g_z = d @ self.z.T  # (N_H, N_X + n_c + N_H): one pass over the samples
        n_x = 1 + n_vi
        d_pb = g_z[:, n_x : n_x + self.n_concepts]  # (N_H, n_c) sum of dE/d(pre-act.) per concept
        g_h_in = np.concatenate([g_z[:, :n_x], d_pb @ u.astype(dt), g_z[:, n_x + self.n_concepts :]], axis=1)  # (N_H, 1+N_VI+N_PB+N_H)
        g_u = d_pb.T @ w_pb  # (n_c, N_PB)
        return e, (g_h_in.astype(dt), g_vr_h.astype(dt), g_mo_vr.astype(dt)), g_u.astype(dt)


def baseline_train_config(model: str, setup: str = "hue-linear", **overrides) -> TrainConfig:
    """The paper's rule (Eq. 13-16) with the baseline's alpha and iteration count (recorded above)."""
    alpha = BASELINE_ALPHA[model]
    return TrainConfig(**{"alpha_w": alpha, "alpha_u": alpha, "iterations": BASELINE_ITERATIONS[model], **overrides})


def train_baseline(vi, mo_target, concept_index, sequence_length, config: BaselineConfig,
                   train_config: TrainConfig, n_concepts: int | None = None, labels=None,
                   metadata: dict | None = None) -> TrainResult:
    """Algorithm 1 for a baseline: W and every u_i by the paper's momentum rule, full batch.

    vi (S, N_VI), mo_target (S, N_MO), concept_index (S,): as for `learning.train`, with the
    samples of each sequence consecutive; sequence_length (Q,) the length of each sequence in
    that order. Gradients by autograd (BPTT for the RNNPB), on one thread. Raises
    TrainingDiverged as `learning.train` does.
    """
    cfg = train_config
    if cfg.optimiser != "paper":
        raise ValueError("the baselines are trained with the paper's rule only (optimiser='paper')")
    dtype = torch.float32 if cfg.dtype == "float32" else torch.float64
    vi = torch.as_tensor(vi, dtype=dtype)
    mo_target = torch.as_tensor(mo_target, dtype=dtype)
    concept_index = np.asarray(concept_index, np.int64)
    n_concepts = int(concept_index.max()) + 1 if n_concepts is None else int(n_concepts)
    if vi.dim() != 2 or vi.shape[1] != config.n_vi or tuple(mo_target.shape) != (len(vi), config.n_mo):
        raise ValueError(f"vi must be (S, {config.n_vi}) and mo_target (S, {config.n_mo}), got {tuple(vi.shape)} and {tuple(mo_target.shape)}")
    data = Prepared.build(vi, mo_target, concept_index, sequence_length, dtype)
    net = FirstOrderPB(config, seed=cfg.seed, dtype=dtype)
    scale = error_scale(len(vi), cfg.error_normalisation)
    params = [getattr(net, k).detach().numpy().copy() for k in BASELINE_WEIGHT_NAMES] + [np.zeros((n_concepts, config.n_pb), np.float32 if dtype == torch.float32 else np.float64)]
    opt = PaperMomentum(params, [cfg.alpha_w] * 3 + [cfg.alpha_u], [cfg.eta_w] * 3 + [cfg.eta_u])
    blocked = cfg.engine == "blocked"  # hand-written gradients; engine="autograd": the reference
    if blocked and config.recurrent:
        engine = RecurrentEngine(data, n_concepts, config, params[0].dtype)
    elif blocked:  # the NNPB on the sNNPB's fast blocked engine
        engine = FirstOrderBlocked(vi.numpy(), mo_target.numpy(), concept_index, n_concepts, config, params[0].dtype, cfg.threads)

    def gradients():
        if blocked:
            e, gw, gu = engine.error_and_gradients(*params, scale)
            return e, list(gw) + [gu]
        w = {k: torch.from_numpy(p) for k, p in zip(BASELINE_WEIGHT_NAMES, params[:3])}
        e, gw, gu = baseline_error_and_gradients(net, w, torch.from_numpy(params[3]), data, scale)
        return e, [gw[k].numpy() for k in BASELINE_WEIGHT_NAMES] + [gu.numpy()]

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the RNNPB's BPTT on one core (issue 7 budget)
    t_start = time.perf_counter()
    bar = tqdm(total=cfg.iterations, disable=not cfg.progress, desc=f"Algorithm 1 ({config.model})", leave=False)
    try:
        with single_threaded_libraries() if blocked else contextlib.nullcontext():
            rec_t, rec_e, e0 = algorithm1_iterations(gradients, opt, cfg, bar, what=f"{config.model} training")
    finally:
        bar.close()
        if blocked:
            engine.close()
        torch.set_num_threads(threads)
    elapsed = time.perf_counter() - t_start
    trained = FirstOrderPB(config, dtype=dtype, weights={k: torch.from_numpy(p.copy()) for k, p in zip(BASELINE_WEIGHT_NAMES, params[:3])})
    meta = {
        "model": config.model,
        "setup": config.setup,
        "model_config": config.to_dict(),
        "train_config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "optimiser": "paper momentum rule, Eq. (13)-(16)",
        "optimiser_settings": cfg.optimiser_settings,
        "error_normalisation": cfg.error_normalisation,
        "error_scale": scale,
        "iterations": cfg.iterations,
        "seed": cfg.seed,
        "samples": int(len(vi)),
        "sequences": int(len(data.seq_concept)),
        "longest_sequence": int(len(data.alive)),
        "n_concepts": n_concepts,
        "interactions": list(labels) if labels is not None else [],
        "initial_error": e0,
        "final_error": rec_e[-1],
        "seconds": elapsed,
        "ms_per_iteration": 1000.0 * elapsed / max(1, cfg.iterations + 1),
        "engine": ("numpy BPTT" if config.recurrent else "blocked (first order)") if blocked else "autograd",
        "iterations_choice": _ITERATIONS_NOTE[config.model],
    }
    meta.update(metadata or {})
    return TrainResult(model=trained, concept_vectors=torch.from_numpy(params[3].copy()),
                       curve_iterations=np.asarray(rec_t, np.int64), curve_error=np.asarray(rec_e, np.float64), metadata=meta)


_ITERATIONS_NOTE = {
    "nnpb": "30,000 iterations, as the paper and the sNNPB (the blocked engine: ~3 ms per Block 3 and ~10 ms per "
            "Block 4 iteration on one core)",
    "rnnpb": "12,000 iterations (the paper: 30,000): one BPTT iteration over every sequence costs ~30 ms on a free core, "
             "so a Block 4 network trains in about 6 minutes, the budget of issue 7",
}


# ---------------------------------------------------------------------------------------------
# Recognition: u by the momentum rule, W frozen, through autograd
# ---------------------------------------------------------------------------------------------


def recognise_baseline(net: FirstOrderPB, dataset, config=None, starts=None, start_iterations: int = 300):
    """Fit one concept vector per interaction of `dataset` with W frozen, u from zero (SPEC 9).

    E_c(u_c) = mean over the steps of interaction c's examples of |MO - MO_hat|^2; all u_c are
    updated together by Eq. (13)-(14) on dE_c/du_c. The gradient comes from the training
    engines (blocked NNPB, numpy BPTT for the RNNPB) on one thread: u_c touches only c's samples,
    so dE_c/du_c = (S / S_c) dE/du_c of the error averaged over all S samples. Returns a
    `recognition.Recognition`; there is no closed-form optimum here, so `optimum` holds the
    final u and `optimum_error` the E_c the last 10% of the iterations started from (their gap
    shows how far from flat the curve still was).

    starts (K, N_PB), optional: a DEVIATION from the paper's protocol (u from zero), for the
    book's diagnosis of the baselines, whose error is not convex in u. Every interaction is
    first fitted for `start_iterations` from zero and from each of the K starts (e.g. the
    network's trained concept vectors); the main iterations then continue from the start that
    reached the lowest E_c, for that interaction."""
    from .interactions import ALL_INTERACTIONS
    from .recognition import Recognition, RecognitionConfig

    cfg = net.config
    config = config or RecognitionConfig(iterations=BASELINE_RECOGNITION_ITERATIONS[cfg.model])
    dtype = net.w_h_in.dtype
    ndtype = np.float32 if dtype == torch.float32 else np.float64
    vi = torch.as_tensor(dataset.vision(cfg.visual_code), dtype=dtype)
    target = encode_motor(torch.as_tensor(dataset.speeds, dtype=dtype), cfg.setup).to(dtype)
    steps = np.asarray(dataset.step_interaction(), np.int64)  # (S,) index into ALL_INTERACTIONS
    present = sorted(set(steps.tolist()))
    local = {c: k for k, c in enumerate(present)}
    concept = np.array([local[c] for c in steps], np.int64)
    n_c, s = len(present), len(concept)
    counts = np.bincount(concept, minlength=n_c).astype(ndtype)  # (C,) S_c
    data = Prepared.build(vi, target, concept, dataset.sequence_length, dtype)
    w = {k: v.detach() for k, v in net._w().items()}
    weights = [w[k].numpy().astype(ndtype) for k in BASELINE_WEIGHT_NAMES]
    if cfg.recurrent:
        engine = RecurrentEngine(data, n_c, cfg, ndtype)
    else:
        engine = FirstOrderBlocked(vi.numpy(), target.numpy(), concept, n_c, cfg, ndtype, threads=1)
    counts_t = torch.as_tensor(counts, dtype=dtype)

    def errors(u):  # (C,) E_c, by the torch forward pass
        with torch.no_grad():
            per_sample = ((net.forward_prepared(data, torch.as_tensor(u, dtype=dtype), w) - data.target) ** 2).sum(-1)  # (S,)
            return torch.zeros(n_c, dtype=dtype).index_add(0, data.row_concept, per_sample) / counts_t

    def descend(u, iterations):
        delta = np.zeros_like(u)
        for _ in range(iterations):
            _, _, g_u = engine.error_and_gradients(*weights, u, 1.0 / s)
            delta = (1.0 - config.eta) * delta + config.eta * (-g_u * (s / counts)[:, None])  # Eq. (13)
            u = u + config.alpha * delta  # Eq. (14)
        return u

    u = np.zeros((n_c, cfg.n_pb), ndtype)
    chosen = np.zeros(n_c, np.int64)  # 0: from zero; k: from starts[k - 1]
    if starts is not None:
        with single_threaded_libraries():
            candidates = [np.zeros((n_c, cfg.n_pb), ndtype)] + [np.tile(np.asarray(v, ndtype), (n_c, 1)) for v in np.asarray(starts)]
            ends = [descend(c0, start_iterations) for c0 in candidates]
            errs = np.stack([errors(e).numpy() for e in ends])  # (K+1, C)
            chosen = errs.argmin(0)
            u = np.stack([candidates[k][c] for c, k in enumerate(chosen)])
    delta = np.zeros_like(u)
    curve, mark = [], None
    with single_threaded_libraries():
        for it in range(config.iterations + 1):
            if it % config.curve_every == 0 or it == config.iterations:
                err = float(errors(u).mean())
                if not np.isfinite(err) or (curve and err > 1e6 * max(curve[0], 1e-12)):
                    raise FloatingPointError(f"recognition diverged at iteration {it} (mean error {err:.3g}); lower RecognitionConfig.alpha")
                curve.append(err)
            if it == int(0.9 * config.iterations):
                mark = errors(u)
            if it == config.iterations:
                break
            _, _, g_u = engine.error_and_gradients(*weights, u, 1.0 / s)
            grad = g_u * (s / counts)[:, None]  # dE_c/du_c
            delta = (1.0 - config.eta) * delta + config.eta * (-grad)  # Eq. (13)
            u = u + config.alpha * delta  # Eq. (14)
        final = errors(u)
    engine.close()
    u_t = torch.as_tensor(u, dtype=dtype)
    rec = Recognition(concept_vectors=u_t, optimum=u_t.clone(), error=final,
                      optimum_error=mark if mark is not None else final.clone(), curve=np.array(curve),
                      interactions=[ALL_INTERACTIONS[c] for c in present])
    rec.chosen_start = chosen  # (C,) the start each interaction continued from (0: zero)
    return rec
