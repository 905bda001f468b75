"""Learning: Algorithm 1 of the paper, Eq. (10)-(16) (SPEC 8).

Sugita, Tani & Butz (2011), section "Learning". W = {w_H<-VI, w_VR<-H, w_sC<-PB} and every concept
vector u_i of the trained interactions are fitted together by steepest descent on

    E(W, U) = sum_i sum_j sum_t || MO_hat_ij(t) - MO(t; W, u_i) ||^2          Eq. (10)-(12)

in full batch: one iteration visits every step t of every sequence j of every trained
interaction i. Each iteration applies the momentum rule of Eq. (13)-(16) to the u_i and to W,

    dX <- (1 - eta) * dX + eta * deltaX,     X <- X + alpha * dX,     deltaX = -dE/dX,

with (alpha_u, eta_u) for the u_i and (alpha_w, eta_w) for W. Both gradients are taken at the same
point (W^T, U^T), as in Algorithm 1. E may be divided by a constant (`TrainConfig.error_normalisation`,
"mean" = divided by the number of samples S): this only rescales alpha and is recorded in the
result's metadata.

`train` runs the iterations with a hand-written, blocked backward pass (`BlockedGradients`); the
plain autograd version of the same computation (`autograd_error_and_gradients`) is the reference
it is tested against and the baseline of `benchmarks/bench_train.py`. An optional Adam optimiser
is offered for live classroom runs; it is a deviation from the paper and says so in its metadata.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from tqdm.auto import tqdm

from .model import SNNPB, ModelConfig, initial_concept_vectors, init_weights, second_order_weights, sem_net, with_bias

PAPER_OPTIMISER = "paper momentum rule, Eq. (13)-(16)"
ADAM_OPTIMISER = "adam (deviation from the paper)"
WEIGHT_NAMES = ("w_h_vi", "w_vr_h", "w_sc_pb")


class TrainingDiverged(FloatingPointError):
    """The error became NaN/inf or exploded; the message names the iteration and the value."""


@dataclass(frozen=True)
class TrainConfig:
    """Settings of Algorithm 1. alpha and eta are to be calibrated on real data (SPEC 8).

    With the prototype's alpha = 2, eta = 0.1 ("mean" error) on synthetic Block 4 snapshots
    (benchmarks/learning_curve.py, 42,000 samples) E falls to 3% of the target variance in 30,000
    iterations, but from T ~ 26,700 on it spikes briefly (up to +23%, recovering within ~50
    iterations) every few hundred iterations: the edge of stability. On dense inputs (all 27 VI
    values ~ U(0, 1)) the same rule diverges within a few hundred iterations.
    """

    iterations: int = 30_000  # learning iterations (paper: 30,000 in every experiment)
    optimiser: str = "paper"  # "paper": Eq. (13)-(16); "adam": faster, a deviation (classroom only)
    alpha_w: float = 2.0  # alpha_w, learning coefficient of W, Eq. (16) (SPEC 8 prototype, with "mean")
    eta_w: float = 0.1  # eta_w, "momentum" of W, Eq. (15): weight of the new gradient (prototype)
    alpha_u: float = 2.0  # alpha_u, learning coefficient of every u_i, Eq. (14) (prototype)
    eta_u: float = 0.1  # eta_u, "momentum" of every u_i, Eq. (13) (prototype)
    error_normalisation: str = "mean"  # "mean": E / S (prototype); "sum": Eq. (10)-(12) as written
    adam_lr: float = 3e-3  # Adam step size (SPEC 8 prototype); used only with optimiser="adam"
    adam_betas: tuple[float, float] = (0.9, 0.999)  # Adam moment decay rates (torch defaults)
    adam_eps: float = 1e-8  # Adam denominator guard (torch default)
    seed: int = 0  # seeds W^0 (torch.Generator); U^0 is zero; nothing else is random
    dtype: str = "float32"  # "float32" for speed, "float64" for gradient checks
    engine: str = "blocked"  # "blocked": hand-written backward (fast); "autograd": the plain reference
    record_every: int = 10  # learning curve: E every this many iterations (plus the last)
    progress: bool = True  # tqdm progress bar with the current error
    explode_factor: float = 1e6  # stop when E > explode_factor * E(initial) (or E is NaN/inf)
    threads: int = 0  # worker threads of the blocked engine; 0: min(2, CPU count)
    block_size: int = 0  # samples per block of the blocked engine; 0: chosen in [768, 1664] to pad least
    blocks_per_pass: int = 12  # blocks one numpy call handles (fewer calls vs. scratch kept in cache)

    def __post_init__(self):
        if self.optimiser not in ("paper", "adam"):
            raise ValueError(f"optimiser must be 'paper' or 'adam', got {self.optimiser!r}")
        if self.error_normalisation not in ("mean", "sum"):
            raise ValueError(f"error_normalisation must be 'mean' or 'sum', got {self.error_normalisation!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"dtype must be 'float32' or 'float64', got {self.dtype!r}")
        if self.engine not in ("blocked", "autograd"):
            raise ValueError(f"engine must be 'blocked' or 'autograd', got {self.engine!r}")
        if self.iterations < 0 or self.record_every < 1:
            raise ValueError("iterations must be >= 0 and record_every >= 1")

    @property
    def optimiser_label(self) -> str:
        return PAPER_OPTIMISER if self.optimiser == "paper" else ADAM_OPTIMISER

    @property
    def optimiser_settings(self) -> dict:
        if self.optimiser == "paper":
            return {"alpha_w": self.alpha_w, "eta_w": self.eta_w, "alpha_u": self.alpha_u, "eta_u": self.eta_u}
        return {"lr": self.adam_lr, "betas": list(self.adam_betas), "eps": self.adam_eps}


# The learning coefficient of the shipped reproduction, per setup and the same for every block.
# With the error averaged over samples, alpha = 2 (the SPEC 8 prototype) trains both linear setups
# smoothly; the Gaussian motor code has 10 outputs of up to 1.33 each, its error starts about 35x
# larger, and alpha = 2 diverges within 20 iterations (alpha = 1 already shows jumps of 3-7x in
# Blocks 1-2). alpha = 0.5 trains it without a jump in Blocks 1, 2 and 4. eta stays 0.1.
PAPER_ALPHA = {"hue-linear": 2.0, "rgb-linear": 2.0, "hue-gaussian": 0.5}


def paper_train_config(setup: str, **overrides) -> TrainConfig:
    """TrainConfig of the paper's rule with the calibrated alpha of this setup (PAPER_ALPHA)."""
    alpha = PAPER_ALPHA[setup]
    return TrainConfig(**{"alpha_w": alpha, "alpha_u": alpha, **overrides})


@dataclass
class TrainResult:
    """What `train` returns: the network W, the concept vectors U, the learning curve, metadata."""

    model: SNNPB  # trained W
    concept_vectors: torch.Tensor  # U, (n_concepts, N_PB): row i is u_i of concept index i
    curve_iterations: np.ndarray  # (R,) iteration T of each recorded error
    curve_error: np.ndarray  # (R,) E(W^T, U^T), with the configured normalisation
    metadata: dict = field(default_factory=dict)

    @property
    def final_error(self) -> float:
        return float(self.curve_error[-1])


# ---------------------------------------------------------------------------------------------
# The reference: plain autograd (also the benchmark's baseline)
# ---------------------------------------------------------------------------------------------


def error_scale(n_samples: int, normalisation: str) -> float:
    """The constant E is multiplied by: 1/S for "mean", 1 for "sum" (Eq. 10-12 literally)."""
    return 1.0 / n_samples if normalisation == "mean" else 1.0


def autograd_error(weights: dict, u: torch.Tensor, vi: torch.Tensor, mo_target: torch.Tensor,
                   concept_index: torch.Tensor, n_mo: int, scale: float) -> torch.Tensor:
    """E of Eq. (10)-(12) (times `scale`) by plain tensor ops: sC gathered per sample."""
    vr = sem_net(vi, weights["w_h_vi"], weights["w_vr_h"])  # (S, N_VR)
    sc = second_order_weights(u, weights["w_sc_pb"], n_mo)[concept_index]  # (S, N_MO, 1+N_VR)
    mo = (sc * with_bias(vr)[:, None, :]).sum(-1)  # (S, N_MO), Eq. (8)
    return scale * ((mo - mo_target) ** 2).sum()


def autograd_error_and_gradients(weights: dict, u: torch.Tensor, vi: torch.Tensor, mo_target: torch.Tensor,
                                 concept_index: torch.Tensor, n_mo: int, scale: float):
    """(E, {name: dE/dW}, dE/dU) by loss.backward(). Inputs are not modified."""
    w = {k: v.detach().clone().requires_grad_(True) for k, v in weights.items()}
    uu = u.detach().clone().requires_grad_(True)
    e = autograd_error(w, uu, vi, mo_target, concept_index, n_mo, scale)
    e.backward()
    return float(e.detach()), {k: v.grad for k, v in w.items()}, uu.grad


# ---------------------------------------------------------------------------------------------
# The fast engine: samples in blocks of one concept, hand-written backward pass
# ---------------------------------------------------------------------------------------------


def _choose_block_size(counts: np.ndarray, lo: int = 768, hi: int = 1664, step: int = 32) -> int:
    """Samples per block: the size in [lo, hi] that pads least (ties: the larger). OpenBLAS runs
    these thin products near its peak (its small-matrix kernels) up to ~1700 samples per block;
    at 2048 and beyond it drops to half. When every concept fits in one block of at most `lo`,
    that block (rounded up to a multiple of `step`) is used instead."""
    if counts.max() <= lo:
        return int(-(-counts.max() // step) * step)
    best, best_pad = hi, None
    for c in range(hi, lo - 1, -step):
        padded = int((-(-counts // c) * c).sum())
        if best_pad is None or padded < best_pad:
            best, best_pad = c, padded
    return best


def _openblas_thread_functions():
    """(set, get) of every OpenBLAS loaded in this process (numpy's among them), via ctypes."""
    paths = []
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                p = line.rsplit(None, 1)[-1]
                if "openblas" in os.path.basename(p).lower() and p not in paths:
                    paths.append(p)
    except OSError:  # not Linux: leave BLAS threading alone
        return []
    found = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for prefix in ("scipy_openblas_", "openblas_"):
            for suffix in ("64_", ""):
                s, g = (getattr(lib, f"{prefix}{n}_num_threads{suffix}", None) for n in ("set", "get"))
                if s is not None and g is not None:
                    found.append((s, g))
                    break
            else:
                continue
            break
    return found


@contextlib.contextmanager
def single_threaded_libraries():
    """Run numpy's BLAS and torch's kernels on one thread each (the blocked engine's worker
    threads supply the parallelism, and two layers of threads would fight over two cores);
    the previous settings are restored on exit."""
    funcs = _openblas_thread_functions()
    before = [g() for _, g in funcs]
    torch_before = torch.get_num_threads()
    for s, _ in funcs:
        s(1)
    torch.set_num_threads(1)
    try:
        yield
    finally:
        for (s, _), n in zip(funcs, before):
            s(int(n))
        torch.set_num_threads(torch_before)


class BlockedGradients:
    """E and its exact gradients, Eq. (7)-(12), by a hand-written backward pass over blocks.

    Layout (built once): samples are grouped by concept (any input order is accepted) and cut into
    blocks of C samples of a single concept, feature-major:

        x    (P, 1+N_VI, C)   [1; VI] per block (row 0 = bias unit; 0 in padding columns)
        t    (P, N_MO, C)     MO_hat
        mask (P, 1, C)        1 for a sample, 0 for padding (the last block of a concept)
        concept (P,)          concept index of each block

    so the second-order layer (Eq. 8) of a block is one small product sC_i @ [1; VR] and
    dE/dsC_i is a sum over blocks. Every product is a batched numpy matmul over blocks of 768-1664
    samples (OpenBLAS's small-matrix kernels run these thin products near the CPU's peak; torch's
    CPU matmul, MKL, reaches about half of it on AMD CPUs), tanh is numpy's (SIMD, ~6x faster than
    torch's on this CPU) and tanh' is torch's fused tanh_backward. The blocks are shared out among
    `threads` worker threads (numpy and torch release the GIL inside each call), each with its own
    scratch buffers for `blocks_per_pass` blocks at a time, small enough to stay in cache.

    Results do not depend on thread timing: every block writes its own partial gradient and the
    partials are summed in block order, so one seed gives bit-identical training on one machine.
    """

    def __init__(self, vi, mo_target, concept_index, n_concepts: int, config: ModelConfig,
                 dtype=np.float32, threads: int = 0, block_size: int = 0, blocks_per_pass: int = 12):
        vi = np.asarray(vi, dtype=dtype)
        mo_target = np.asarray(mo_target, dtype=dtype)
        concept_index = np.asarray(concept_index, dtype=np.int64)
        self.config, self.dtype, self.n_concepts = config, np.dtype(dtype), int(n_concepts)
        self.n_samples = vi.shape[0]
        order = np.argsort(concept_index, kind="stable")  # group by concept, keep order within
        counts = np.bincount(concept_index, minlength=n_concepts)
        c = int(block_size) or _choose_block_size(counts[counts > 0])
        blocks = []  # (concept, sample indices)
        start = 0
        for i, n in enumerate(counts):
            idx = order[start:start + n]
            start += n
            blocks += [(i, idx[a:a + c]) for a in range(0, n, c)]
        p = len(blocks)
        self.block_size, self.n_blocks = c, p
        self.padded_samples = p * c
        self.x = np.zeros((p, 1 + config.n_vi, c), dtype)  # (P, 1+N_VI, C)
        self.t = np.zeros((p, config.n_mo, c), dtype)  # (P, N_MO, C)
        self.mask = np.zeros((p, 1, c), dtype)  # (P, 1, C)
        self.concept = np.empty(p, np.int64)  # (P,)
        for k, (i, idx) in enumerate(blocks):
            n = len(idx)
            self.x[k, 0, :n] = 1.0
            self.x[k, 1:, :n] = vi[idx].T
            self.t[k, :, :n] = mo_target[idx].T
            self.mask[k, 0, :n] = 1.0
            self.concept[k] = i
        self._present = np.unique(self.concept)  # concepts with samples (blocks are sorted by concept)
        self._first_block = np.searchsorted(self.concept, self._present)  # first block of each
        # per-block partial results, summed in block order after each pass
        self.g_h_vi = np.empty((p, config.n_h, 1 + config.n_vi), dtype)  # (P, N_H, 1+N_VI)
        self.g_vr_h = np.empty((p, config.n_vr, 1 + config.n_h), dtype)  # (P, N_VR, 1+N_H)
        self.g_sc = np.empty((p, config.n_mo, 1 + config.n_vr), dtype)  # (P, N_MO, 1+N_VR)
        self.sc_blocks = np.empty((p, config.n_mo, 1 + config.n_vr), dtype)  # sC of each block's concept
        self.sc_t_blocks = np.empty((p, config.n_vr, config.n_mo), dtype)  # its VR part, transposed
        n_threads = int(threads) or min(2, os.cpu_count() or 1)
        n_threads = max(1, min(n_threads, p))
        cuts = np.linspace(0, p, n_threads + 1).round().astype(int)
        self._workers = [_Worker(self, a, b, blocks_per_pass) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
        self._pool = ThreadPoolExecutor(len(self._workers) - 1) if len(self._workers) > 1 else None

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _run_workers(self, args):
        """Every worker's forward and backward pass over its blocks: the first in this thread, the
        others in the pool."""
        if self._pool is None:
            self._workers[0].run(*args)
            return
        futures = [self._pool.submit(w.run, *args) for w in self._workers[1:]]
        self._workers[0].run(*args)
        for f in futures:
            f.result()

    def error_and_gradients(self, w_h_vi, w_vr_h, w_sc_pb, u, scale: float):
        """E * scale and its gradients (dE/dw_h_vi, dE/dw_vr_h, dE/dw_sc_pb, dE/dU), numpy arrays."""
        cfg = self.config
        pbb = np.concatenate([np.ones((u.shape[0], 1), self.dtype), u], axis=1)  # (n_c, 1+N_PB)  [1, u_i]
        sc = (pbb @ w_sc_pb.T).reshape(-1, cfg.n_mo, 1 + cfg.n_vr)  # (n_c, N_MO, 1+N_VR)  Eq. (9)
        np.take(sc.astype(self.dtype, copy=False), self.concept, axis=0, out=self.sc_blocks)  # (P, N_MO, 1+N_VR)  sC of each block's concept
        self.sc_t_blocks[...] = self.sc_blocks[:, :, 1:].transpose(0, 2, 1)  # (P, N_VR, N_MO)
        w_vr_h_t = np.ascontiguousarray(w_vr_h[:, 1:].T)  # (N_H, N_VR), bias column dropped
        args = (w_h_vi, w_vr_h, w_vr_h_t)
        with np.errstate(all="ignore"):  # overflow shows up as a non-finite E, checked by the caller
            self._run_workers(args)
            two_s = 2.0 * scale  # d(scale * r^2)/dr = 2 scale r: applied once to the block sums
            g_h_vi = two_s * self.g_h_vi.sum(0)  # (N_H, 1+N_VI)
            g_vr_h = two_s * self.g_vr_h.sum(0)  # (N_VR, 1+N_H)
            g_sc = np.zeros((self.n_concepts, cfg.n_mo, 1 + cfg.n_vr), self.dtype)  # dE/dsC_i
            g_sc[self._present] = np.add.reduceat(self.g_sc, self._first_block, axis=0)  # sum each concept's blocks
            g_sc = two_s * g_sc.reshape(self.n_concepts, -1)  # (n_c, N_MO*(1+N_VR))
            g_sc_pb = g_sc.T @ pbb  # (N_MO*(1+N_VR), 1+N_PB)   through Eq. (9)
            g_u = g_sc @ w_sc_pb[:, 1:]  # (n_c, N_PB)                  dE/du_i
            e = scale * float(sum(w.e.sum() for w in self._workers))
        return e, (g_h_vi.astype(self.dtype), g_vr_h.astype(self.dtype), g_sc_pb.astype(self.dtype)), g_u.astype(self.dtype)


class _Worker:
    """One thread's share of the blocks [lo, hi): scratch buffers for k blocks, and, per pass of
    k blocks, every view the pass needs (made once, so an iteration only computes)."""

    def __init__(self, lay: BlockedGradients, lo: int, hi: int, per_pass: int):
        cfg, c, dt = lay.config, lay.block_size, lay.dtype
        n_passes = -(-(hi - lo) // max(1, per_pass))
        cuts = np.linspace(lo, hi, n_passes + 1).round().astype(int)  # passes of (nearly) equal size
        k = int(max(np.diff(cuts)))
        hb = np.ones((k, 1 + cfg.n_h, c), dt)  # [1; H]; row 0 stays 1 (bias unit)
        vrb = np.ones((k, 1 + cfg.n_vr, c), dt)  # [1; VR]
        r = np.empty((k, cfg.n_mo, c), dt)  # residual MO - MO_hat (masked)
        d_vr = np.empty((k, cfg.n_vr, c), dt)  # dE/dVR, then dE/d(VR pre-activation)
        d_h = np.empty((k, cfg.n_h, c), dt)  # dE/dH, then dE/d(H pre-activation)
        self.e = np.zeros(n_passes, np.float64)  # sum of squared residuals of each pass
        self.passes = []
        for a, b in zip(cuts[:-1], cuts[1:]):
            n = b - a
            v = dict(x=lay.x[a:b], t=lay.t[a:b], m=lay.mask[a:b],  # (n, 1+N_VI, C), (n, N_MO, C), (n, 1, C)
                     hb=hb[:n], vrb=vrb[:n], h=hb[:n, 1:], vr=vrb[:n, 1:],  # h, vr: views below the bias row
                     r=r[:n], d_vr=d_vr[:n], d_h=d_h[:n],
                     sc=lay.sc_blocks[a:b], sc_t=lay.sc_t_blocks[a:b],  # this pass's sC, refreshed per iteration
                     g_sc=lay.g_sc[a:b], g_vr_h=lay.g_vr_h[a:b], g_h_vi=lay.g_h_vi[a:b])  # its partial gradients
            # torch views of the same memory, for torch's fused tanh backward g * (1 - y^2)
            v.update(t_h=torch.from_numpy(v["h"]), t_vr=torch.from_numpy(v["vr"]),
                     t_d_h=torch.from_numpy(v["d_h"]), t_d_vr=torch.from_numpy(v["d_vr"]))
            self.passes.append(v)

    def run(self, w_h_vi, w_vr_h, w_vr_h_t):
        """Forward Eq. (7)-(8) and backward for every block of this worker. Gradients are written
        per block, up to the factor 2*scale, into the layout's partial arrays."""
        tanh_backward = torch.ops.aten.tanh_backward.grad_input  # grad_input = grad * (1 - y^2)
        for p, v in enumerate(self.passes):
            h, vr, hb, vrb, r, d_vr, d_h = v["h"], v["vr"], v["hb"], v["vrb"], v["r"], v["d_vr"], v["d_h"]
            # forward
            np.matmul(w_h_vi, v["x"], out=h)  # (k, N_H, C)     w_H<-VI [1; VI]
            np.tanh(h, out=h)  # H, Eq. (7)
            np.matmul(w_vr_h, hb, out=vr)  # (k, N_VR, C)    w_VR<-H [1; H]
            np.tanh(vr, out=vr)  # VR, Eq. (7)
            np.matmul(v["sc"], vrb, out=r)  # (k, N_MO, C)    MO = sC [1; VR], Eq. (8)
            np.subtract(r, v["t"], out=r)  # MO - MO_hat, Eq. (12)
            np.multiply(r, v["m"], out=r)  # padding columns contribute nothing
            self.e[p] = np.vdot(r, r)  # sum of squared residuals of this pass
            # backward (dE/dMO = 2 scale r; the factor is applied to the sums)
            np.matmul(r, vrb.transpose(0, 2, 1), out=v["g_sc"])  # (k, N_MO, 1+N_VR)  r [1; VR]^T
            np.matmul(v["sc_t"], r, out=d_vr)  # (k, N_VR, C)     sC[:, 1:]^T r
            tanh_backward(v["t_d_vr"], v["t_vr"], grad_input=v["t_d_vr"])  # d_vr *= 1 - VR^2
            np.matmul(d_vr, hb.transpose(0, 2, 1), out=v["g_vr_h"])  # (k, N_VR, 1+N_H)
            np.matmul(w_vr_h_t, d_vr, out=d_h)  # (k, N_H, C)      w_VR<-H[:, 1:]^T d_vr
            tanh_backward(v["t_d_h"], v["t_h"], grad_input=v["t_d_h"])  # d_h *= 1 - H^2
            np.matmul(d_h, v["x"].transpose(0, 2, 1), out=v["g_h_vi"])  # (k, N_H, 1+N_VI)


# ---------------------------------------------------------------------------------------------
# Optimisers: the paper's momentum rule, and Adam (deviation)
# ---------------------------------------------------------------------------------------------


class PaperMomentum:
    """Eq. (13)-(16): dX <- (1-eta) dX + eta * (-dE/dX);  X <- X + alpha dX.  In place."""

    def __init__(self, params: list, alphas: list[float], etas: list[float]):
        self.params, self.alphas, self.etas = params, alphas, etas
        self.deltas = [np.zeros_like(p) for p in params]  # Delta X^0 = 0

    def step(self, grads: list):
        for x, dx, g, alpha, eta in zip(self.params, self.deltas, grads, self.alphas, self.etas):
            dx *= 1.0 - eta  # (1 - eta) Delta X^T
            dx -= eta * g  # + eta delta X^{T+1}, delta X = -dE/dX      Eq. (13), (15)
            x += alpha * dx  # X^{T+1} = X^T + alpha Delta X^{T+1}        Eq. (14), (16)


class Adam:
    """Adam (Kingma & Ba 2015) as torch.optim.Adam computes it, on W and U alike.

    A DEVIATION from the paper (which uses Eq. 13-16), offered only to make live classroom runs
    converge in fewer iterations; results made with it are labelled ADAM_OPTIMISER."""

    def __init__(self, params: list, lr: float, betas: tuple[float, float], eps: float):
        self.params, self.lr, self.b1, self.b2, self.eps = params, lr, betas[0], betas[1], eps
        self.m = [np.zeros_like(p) for p in params]
        self.v = [np.zeros_like(p) for p in params]
        self.t = 0

    def step(self, grads: list):
        self.t += 1
        c1, c2 = 1.0 - self.b1 ** self.t, 1.0 - self.b2 ** self.t
        for x, m, v, g in zip(self.params, self.m, self.v, grads):
            m *= self.b1
            m += (1.0 - self.b1) * g
            v *= self.b2
            v += (1.0 - self.b2) * g * g
            x -= (self.lr / c1) * m / (np.sqrt(v) / math.sqrt(c2) + self.eps)


# ---------------------------------------------------------------------------------------------
# Algorithm 1
# ---------------------------------------------------------------------------------------------


def _check_inputs(vi, mo_target, concept_index, config: ModelConfig, n_concepts):
    vi = torch.as_tensor(vi)
    mo_target = torch.as_tensor(mo_target)
    concept_index = torch.as_tensor(concept_index)
    s = vi.shape[0]
    if vi.dim() != 2 or vi.shape[1] != config.n_vi:
        raise ValueError(f"vi must have shape (S, {config.n_vi}) for setup {config.setup!r}, got {tuple(vi.shape)}")
    if tuple(mo_target.shape) != (s, config.n_mo):
        raise ValueError(f"mo_target must have shape ({s}, {config.n_mo}) (motor-encoded, setup "
                         f"{config.setup!r}), got {tuple(mo_target.shape)}")
    if tuple(concept_index.shape) != (s,) or concept_index.is_floating_point():
        raise ValueError(f"concept_index must be ({s},) integers, got {tuple(concept_index.shape)} {concept_index.dtype}")
    if s == 0:
        raise ValueError("no training samples")
    if not (torch.isfinite(vi).all() and torch.isfinite(mo_target).all()):
        raise ValueError("vi and mo_target must be finite")
    lo, hi = int(concept_index.min()), int(concept_index.max())
    n_concepts = hi + 1 if n_concepts is None else int(n_concepts)
    if lo < 0 or hi >= n_concepts:
        raise ValueError(f"concept_index must lie in [0, {n_concepts}), got values in [{lo}, {hi}]")
    return vi, mo_target, concept_index.long(), n_concepts



def algorithm1_iterations(gradients, opt, cfg: TrainConfig, bar, what: str = "training"):
    """The loop of Algorithm 1: per iteration E and its gradients (`gradients()` -> (E, grads)),
    the divergence check, the learning curve, one update of W and every u_i (`opt.step`). The last
    pass only measures E(W^iterations). Returns (recorded iterations, recorded errors, initial E)."""
    rec_t, rec_e, e0 = [], [], None
    for it in range(cfg.iterations + 1):
        e, grads = gradients()
        if e0 is None:
            e0 = e
        if not math.isfinite(e) or e > cfg.explode_factor * max(e0, 1e-300):
            raise TrainingDiverged(
                f"{what} diverged at iteration {it} of {cfg.iterations}: error E = {e!r} "
                f"(initial {e0:.6g}, limit {cfg.explode_factor:g} x initial); "
                f"optimiser {cfg.optimiser} {cfg.optimiser_settings}: try smaller learning rates")
        if it % cfg.record_every == 0 or it == cfg.iterations:
            rec_t.append(it)
            rec_e.append(e)
            bar.set_postfix(error=f"{e:.5g}", refresh=False)
        if it == cfg.iterations:
            break
        opt.step(grads)
        bar.update(1)
    return rec_t, rec_e, e0

def train(vi, mo_target, concept_index, model_config: ModelConfig = ModelConfig(),
          train_config: TrainConfig = TrainConfig(), n_concepts: int | None = None,
          labels: list[str] | None = None, metadata: dict | None = None) -> TrainResult:
    """Algorithm 1: fit W and U = {u_i} to the teacher's motor commands, full batch.

    vi: (S, N_VI) encoded retina of every step of every sequence of every trained interaction;
    mo_target: (S, N_MO) motor-encoded teacher speeds (`model.encode_motor`); concept_index: (S,)
    int64, the row of U each sample belongs to. Samples may come in any order (they are grouped by
    concept once, at the start). n_concepts: rows of U (default max(concept_index) + 1); labels:
    interaction label of each row, kept in the metadata.

    The curve records E(W^T, U^T) (times the normalisation) every record_every iterations and
    after the last update. Returns a TrainResult; raises TrainingDiverged when E turns NaN/inf or
    exceeds explode_factor times its initial value, naming the iteration.

    train_config.optimiser = "adam" replaces Eq. (13)-(16) by Adam: faster, for live classroom
    runs only, a DEVIATION from the paper; metadata["optimiser"] then says
    "adam (deviation from the paper)".
    """
    cfg = train_config
    vi, mo_target, concept_index, n_concepts = _check_inputs(vi, mo_target, concept_index, model_config, n_concepts)
    if labels is not None and len(labels) != n_concepts:
        raise ValueError(f"{len(labels)} labels for {n_concepts} concepts")
    tdtype = torch.float32 if cfg.dtype == "float32" else torch.float64
    ndtype = np.float32 if cfg.dtype == "float32" else np.float64
    s = vi.shape[0]
    scale = error_scale(s, cfg.error_normalisation)
    w0 = init_weights(model_config, cfg.seed, tdtype)
    params = [w0[k].numpy().copy() for k in WEIGHT_NAMES] + [initial_concept_vectors(n_concepts, model_config, tdtype).numpy()]
    if cfg.optimiser == "paper":
        opt = PaperMomentum(params, [cfg.alpha_w] * 3 + [cfg.alpha_u], [cfg.eta_w] * 3 + [cfg.eta_u])
    else:
        opt = Adam(params, cfg.adam_lr, cfg.adam_betas, cfg.adam_eps)

    if cfg.engine == "blocked":
        engine = BlockedGradients(vi.detach().numpy(), mo_target.detach().numpy(), concept_index.numpy(), n_concepts, model_config,
                                  ndtype, cfg.threads, cfg.block_size, cfg.blocks_per_pass)

        def gradients():
            e, gw, gu = engine.error_and_gradients(*params, scale)
            return e, list(gw) + [gu]
    else:
        engine = contextlib.nullcontext()
        vi_t, mo_t = vi.to(tdtype), mo_target.to(tdtype)

        def gradients():
            w = {k: torch.from_numpy(p) for k, p in zip(WEIGHT_NAMES, params[:3])}
            e, gw, gu = autograd_error_and_gradients(w, torch.from_numpy(params[3]), vi_t, mo_t, concept_index,
                                                     model_config.n_mo, scale)
            return e, [gw[k].numpy() for k in WEIGHT_NAMES] + [gu.numpy()]

    t_start = time.perf_counter()
    bar = tqdm(total=cfg.iterations, disable=not cfg.progress, desc=f"Algorithm 1 ({cfg.optimiser})", leave=False)
    try:
        with engine, single_threaded_libraries() if cfg.engine == "blocked" else contextlib.nullcontext():
            rec_t, rec_e, e0 = algorithm1_iterations(gradients, opt, cfg, bar)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t_start

    weights = {k: torch.from_numpy(p.copy()) for k, p in zip(WEIGHT_NAMES, params[:3])}
    model = SNNPB(model_config, dtype=tdtype, weights=weights)
    meta = {
        "setup": model_config.setup,
        "model_config": model_config.to_dict(),
        "train_config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "optimiser": cfg.optimiser_label,
        "optimiser_settings": cfg.optimiser_settings,
        "error_normalisation": cfg.error_normalisation,
        "error_scale": scale,
        "iterations": cfg.iterations,
        "seed": cfg.seed,
        "samples": s,
        "n_concepts": n_concepts,
        "interactions": list(labels) if labels is not None else [],
        "initial_error": e0,
        "final_error": rec_e[-1],
        "seconds": elapsed,
        "engine": cfg.engine,
    }
    if cfg.engine == "blocked":
        meta["block_size"] = engine.block_size
        meta["padded_samples"] = engine.padded_samples
    meta.update(metadata or {})
    return TrainResult(model=model, concept_vectors=torch.from_numpy(params[3].copy()),
                       curve_iterations=np.asarray(rec_t, np.int64), curve_error=np.asarray(rec_e, np.float64),
                       metadata=meta)
