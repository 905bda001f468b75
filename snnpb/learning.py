"""Learning: Algorithm 1 of the paper, Eq. (10)-(16).

Sugita, Tani & Butz (2011), section "Learning". W = {w_H<-VI, w_VR<-H, w_sC<-PB} and every concept
vector u_i of the trained interactions are fitted together by steepest descent on

    E(W, U) = sum_i sum_j sum_t || MO_hat_ij(t) - MO(t; W, u_i) ||^2          Eq. (10)-(12)

in full batch: one iteration visits every step t of every sequence j of every trained
interaction i. Each iteration applies the momentum rule of Eq. (13)-(16) to the u_i and to W,

    dX <- (1 - eta) * dX + eta * deltaX,     X <- X + alpha * dX,     deltaX = -dE/dX,

with (alpha_u, eta_u) for the u_i and (alpha_w, eta_w) for W (`PaperMomentum`; recognition uses
the same rule on u alone). Both gradients are taken at the same point (W^T, U^T), as in
Algorithm 1. E may be divided by a constant (`TrainConfig.error_normalisation`, "mean" = divided
by the number of samples S): this only rescales alpha and is recorded in the result's metadata.

This module is the algorithm: its settings, the update rule, the loop with its divergence check,
and the record of a run. The gradients come from the fast blocked engine (`snnpb.engines.blocked`, the
default), the fused one (`snnpb.engines.fused`, engine="fused"; "auto" takes it where it can be built,
`engines.resolve_engine`) or, with `TrainConfig.engine = "autograd"`, from the plain autograd version of
Eq. (10)-(12) below, the reference the engines are tested against. An optional Adam optimiser
is offered for live classroom runs; it is a deviation from the paper and says so in its
metadata. The first-order baselines (`snnpb.baselines`) run the same loop on their own gradients.
The structural readings of `model.ModelConfig` (absent bias units, tanh f_sC or PB transfer) train
on every engine: an absent bias unit's weights start at 0 and get a zero gradient, so they stay 0.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import torch
from tqdm.auto import tqdm

from .engines import gradient_engine, resolve_engine
from .model import SNNPB, ModelConfig, init_weights, initial_concept_vectors, second_order_weights, sem_net, with_bias
from .paper import LEARNING_ITERATIONS
from .setups import AUTO_ENGINE, ENGINE_CHOICES, ENGINES
from .threads import single_threaded_libraries

PAPER_OPTIMISER = "paper momentum rule, Eq. (13)-(16)"
ADAM_OPTIMISER = "adam (deviation from the paper)"
WEIGHT_NAMES = ("w_h_vi", "w_vr_h", "w_sc_pb")
DIVERGENCE_FACTOR = 1e6  # a run has diverged when its error exceeds this many times its initial value


class Diverged(FloatingPointError):
    """The error became NaN/inf or exploded (training or recognition); the message names the
    iteration and the value."""


TrainingDiverged = Diverged  # the name callers of `train` catch


def check_divergence(
    error: float, initial: float, iteration: int, of: int, factor: float, what: str, hint: str
) -> None:
    """Raise Diverged when `error` is NaN/inf or above `factor` times the `initial` error.
    The one divergence check of Algorithm 1 and of recognition."""
    if not math.isfinite(error) or error > factor * max(initial, 1e-300):
        raise Diverged(
            f"{what} diverged at iteration {iteration} of {of}: error E = {error!r} "
            f"(initial {initial:.6g}, limit {factor:g} x initial); {hint}"
        )


@dataclass(frozen=True)
class TrainConfig:
    """Settings of Algorithm 1. The paper gives no alpha or eta; the defaults ("prototype") are the
    design's starting values, calibrated on the real data per setup in `PAPER_ALPHA`.

    With the prototype's alpha = 2, eta = 0.1 ("mean" error) on synthetic Block 4 snapshots
    (benchmarks/learning_curve.py, 42,000 samples) E falls to 3% of the target variance in 30,000
    iterations, but from T ~ 26,700 on it spikes briefly (up to +23%, recovering within ~50
    iterations) every few hundred iterations: the edge of stability. On dense inputs (all 27 VI
    values ~ U(0, 1)) the same rule diverges within a few hundred iterations.
    """

    iterations: int = LEARNING_ITERATIONS  # learning iterations (paper: 30,000 in every experiment)
    optimiser: str = "paper"  # "paper": Eq. (13)-(16); "adam": faster, a deviation (classroom only)
    alpha_w: float = 2.0  # alpha_w, learning coefficient of W, Eq. (16) (prototype, with "mean")
    eta_w: float = 0.1  # eta_w, "momentum" of W, Eq. (15): weight of the new gradient (prototype)
    alpha_u: float = 2.0  # alpha_u, learning coefficient of every u_i, Eq. (14) (prototype)
    eta_u: float = 0.1  # eta_u, "momentum" of every u_i, Eq. (13) (prototype)
    error_normalisation: str = "mean"  # "mean": E / S (prototype); "sum": Eq. (10)-(12) as written
    adam_lr: float = 3e-3  # Adam step size (prototype); used only with optimiser="adam"
    adam_betas: tuple[float, float] = (0.9, 0.999)  # Adam moment decay rates (torch defaults)
    adam_eps: float = 1e-8  # Adam denominator guard (torch default)
    seed: int = 0  # seeds W^0 (torch.Generator); U^0 is zero; nothing else is random
    dtype: str = "float32"  # "float32" for speed, "float64" for gradient checks
    engine: str = "blocked"  # "blocked": hand-written backward (fast, the shipped networks'); "fused": the same in one compiled loop (faster, needs a C compiler, float32; snnpb.engines.fused); "auto": fused where it can be built, else blocked (`engines.resolve_engine`, the command line's default); "autograd": the plain reference
    record_every: int = 10  # learning curve: E every this many iterations (plus the last)
    progress: bool = True  # tqdm progress bar with the current error
    explode_factor: float = DIVERGENCE_FACTOR  # stop when E > explode_factor * E(initial) (or E is NaN/inf)
    threads: int = 0  # worker threads of the blocked engine; 0: min(2, CPU count)
    block_size: int = 0  # samples per block of the blocked engine; 0: chosen in [768, 1664] to pad least
    blocks_per_pass: int = 0  # blocks one numpy call handles; 0: calibrated per machine (never changes results)

    def __post_init__(self):
        if self.optimiser not in ("paper", "adam"):
            raise ValueError(f"optimiser must be 'paper' or 'adam', got {self.optimiser!r}")
        if self.error_normalisation not in ("mean", "sum"):
            raise ValueError(f"error_normalisation must be 'mean' or 'sum', got {self.error_normalisation!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"dtype must be 'float32' or 'float64', got {self.dtype!r}")
        if self.engine not in ENGINE_CHOICES + ("autograd",):
            raise ValueError(f"engine must be 'blocked', 'fused', 'auto' or 'autograd', got {self.engine!r}")
        if self.engine in ("fused", AUTO_ENGINE) and self.dtype != "float32":
            raise ValueError(f"the fused engine computes in float32, not {self.dtype}: use engine='blocked'")
        if self.iterations < 0 or self.record_every < 1:
            raise ValueError("iterations must be >= 0 and record_every >= 1")

    @property
    def torch_dtype(self) -> torch.dtype:
        return torch.float32 if self.dtype == "float32" else torch.float64

    @property
    def optimiser_label(self) -> str:
        return PAPER_OPTIMISER if self.optimiser == "paper" else ADAM_OPTIMISER

    @property
    def optimiser_settings(self) -> dict:
        if self.optimiser == "paper":
            return {"alpha_w": self.alpha_w, "eta_w": self.eta_w, "alpha_u": self.alpha_u, "eta_u": self.eta_u}
        return {"lr": self.adam_lr, "betas": list(self.adam_betas), "eps": self.adam_eps}


# The learning coefficient of the shipped reproduction, per setup and the same for every block.
# With the error averaged over samples, alpha = 2 (the prototype) trains both linear setups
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
# The error, Eq. (10)-(12), by plain autograd (the engine's reference)
# ---------------------------------------------------------------------------------------------


def error_scale(n_samples: int, normalisation: str) -> float:
    """The constant E is multiplied by: 1/S for "mean", 1 for "sum" (Eq. 10-12 literally)."""
    return 1.0 / n_samples if normalisation == "mean" else 1.0


def autograd_error(
    weights: dict,
    u: torch.Tensor,
    vi: torch.Tensor,
    mo_target: torch.Tensor,
    concept_index: torch.Tensor,
    n_mo: int,
    scale: float,
    config: ModelConfig | None = None,
) -> torch.Tensor:
    """E of Eq. (10)-(12) (times `scale`) by plain tensor ops: sC gathered per sample. config: the
    network's structural readings (ModelConfig; None: the default ones)."""
    vr = sem_net(vi, weights["w_h_vi"], weights["w_vr_h"], config=config)  # (S, N_VR)
    sc = second_order_weights(u, weights["w_sc_pb"], n_mo, config)[concept_index]  # (S, N_MO, 1+N_VR)
    mo = (sc * with_bias(vr)[:, None, :]).sum(-1)  # (S, N_MO), Eq. (8)
    return scale * ((mo - mo_target) ** 2).sum()


def autograd_error_and_gradients(
    weights: dict,
    u: torch.Tensor,
    vi: torch.Tensor,
    mo_target: torch.Tensor,
    concept_index: torch.Tensor,
    n_mo: int,
    scale: float,
    config: ModelConfig | None = None,
):
    """(E, {name: dE/dW}, dE/dU) by loss.backward(). Inputs are not modified. The entries of absent
    bias units (config) get a zero gradient."""
    w = {k: v.detach().clone().requires_grad_(True) for k, v in weights.items()}
    uu = u.detach().clone().requires_grad_(True)
    e = autograd_error(w, uu, vi, mo_target, concept_index, n_mo, scale, config)
    e.backward()
    return float(e.detach()), {k: v.grad for k, v in w.items()}, uu.grad


# ---------------------------------------------------------------------------------------------
# The update rule: the paper's momentum rule, and Adam (deviation)
# ---------------------------------------------------------------------------------------------


class PaperMomentum:
    """Eq. (13)-(16): dX <- (1-eta) dX + eta * (-dE/dX);  X <- X + alpha dX.  In place, on numpy
    arrays or torch tensors. Training applies it to W and U, recognition to U alone."""

    def __init__(self, params: list, alphas: list[float], etas: list[float]):
        self.params, self.alphas, self.etas = params, alphas, etas
        self.deltas = [
            torch.zeros_like(p) if isinstance(p, torch.Tensor) else np.zeros_like(p) for p in params
        ]  # Delta X^0 = 0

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
        c1, c2 = 1.0 - self.b1**self.t, 1.0 - self.b2**self.t
        for x, m, v, g in zip(self.params, self.m, self.v, grads):
            m *= self.b1
            m += (1.0 - self.b1) * g
            v *= self.b2
            v += (1.0 - self.b2) * g * g
            x -= (self.lr / c1) * m / (np.sqrt(v) / math.sqrt(c2) + self.eps)


def optimiser_for(params: list, cfg: TrainConfig):
    """The rule of `cfg` for W (params[:-1]) and U (params[-1])."""
    n_w = len(params) - 1
    if cfg.optimiser == "paper":
        return PaperMomentum(params, [cfg.alpha_w] * n_w + [cfg.alpha_u], [cfg.eta_w] * n_w + [cfg.eta_u])
    return Adam(params, cfg.adam_lr, cfg.adam_betas, cfg.adam_eps)


# ---------------------------------------------------------------------------------------------
# Algorithm 1
# ---------------------------------------------------------------------------------------------


def algorithm1(gradients, params: list, cfg: TrainConfig, what: str = "training", label: str | None = None):
    """The loop of Algorithm 1 on `params` = [W..., U] (numpy arrays, updated in place): per
    iteration E and its gradients (`gradients()` -> (E, grads), both taken at the current
    params), the divergence check, the learning curve, one update of W and every u_i. The last
    pass only measures E(W^iterations). Returns (recorded iterations, recorded errors, initial E,
    seconds). `what` names the run in a divergence message, `label` in the progress bar."""
    opt = optimiser_for(params, cfg)
    hint = f"optimiser {cfg.optimiser} {cfg.optimiser_settings}: try smaller learning rates"
    rec_t, rec_e, e0 = [], [], None
    t_start = time.perf_counter()
    with tqdm(
        total=cfg.iterations, disable=not cfg.progress, desc=f"Algorithm 1 ({label or cfg.optimiser})", leave=False
    ) as bar:
        for it in range(cfg.iterations + 1):
            e, grads = gradients()
            e0 = e if e0 is None else e0
            check_divergence(e, e0, it, cfg.iterations, cfg.explode_factor, what, hint)
            if it % cfg.record_every == 0 or it == cfg.iterations:
                rec_t.append(it)
                rec_e.append(e)
                bar.set_postfix(error=f"{e:.5g}", refresh=False)
            if it == cfg.iterations:
                break
            opt.step(grads)
            bar.update(1)
    return np.asarray(rec_t, np.int64), np.asarray(rec_e, np.float64), e0, time.perf_counter() - t_start


def training_metadata(
    cfg: TrainConfig,
    network_config,
    scale: float,
    samples: int,
    n_concepts: int,
    labels,
    curve_error,
    initial_error: float,
    seconds: float,
    engine: str,
    **extra,
) -> dict:
    """The record of one run of Algorithm 1, for the sNNPB and the baselines alike (their extra
    entries in `extra`)."""
    return {
        "setup": network_config.setup,
        "model_config": network_config.to_dict(),
        "train_config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "optimiser": cfg.optimiser_label,
        "optimiser_settings": cfg.optimiser_settings,
        "error_normalisation": cfg.error_normalisation,
        "error_scale": scale,
        "iterations": cfg.iterations,
        "seed": cfg.seed,
        "samples": int(samples),
        "n_concepts": n_concepts,
        "interactions": list(labels) if labels is not None else [],
        "initial_error": initial_error,
        "final_error": float(curve_error[-1]),
        "seconds": seconds,
        "engine": engine,
        **extra,
    }


def _check_inputs(vi, mo_target, concept_index, config: ModelConfig, n_concepts):
    vi = torch.as_tensor(vi)
    mo_target = torch.as_tensor(mo_target)
    concept_index = torch.as_tensor(concept_index)
    s = vi.shape[0]
    if vi.dim() != 2 or vi.shape[1] != config.n_vi:
        raise ValueError(f"vi must have shape (S, {config.n_vi}) for setup {config.setup!r}, got {tuple(vi.shape)}")
    if tuple(mo_target.shape) != (s, config.n_mo):
        raise ValueError(
            f"mo_target must have shape ({s}, {config.n_mo}) (motor-encoded, setup "
            f"{config.setup!r}), got {tuple(mo_target.shape)}"
        )
    if tuple(concept_index.shape) != (s,) or concept_index.is_floating_point():
        raise ValueError(
            f"concept_index must be ({s},) integers, got {tuple(concept_index.shape)} {concept_index.dtype}"
        )
    if s == 0:
        raise ValueError("no training samples")
    if not (torch.isfinite(vi).all() and torch.isfinite(mo_target).all()):
        raise ValueError("vi and mo_target must be finite")
    lo, hi = int(concept_index.min()), int(concept_index.max())
    n_concepts = hi + 1 if n_concepts is None else int(n_concepts)
    if lo < 0 or hi >= n_concepts:
        raise ValueError(f"concept_index must lie in [0, {n_concepts}), got values in [{lo}, {hi}]")
    return vi, mo_target, concept_index.long(), n_concepts


def train(
    vi,
    mo_target,
    concept_index,
    model_config: ModelConfig = ModelConfig(),
    train_config: TrainConfig = TrainConfig(),
    n_concepts: int | None = None,
    labels: list[str] | None = None,
    metadata: dict | None = None,
    fused_target_flags: tuple[str, ...] | None = None,
) -> TrainResult:
    """Algorithm 1: fit W and U = {u_i} to the teacher's motor commands, full batch.

    vi: (S, N_VI) encoded retina of every step of every sequence of every trained interaction;
    mo_target: (S, N_MO) motor-encoded teacher speeds (`model.encode_motor`); concept_index: (S,)
    int64, the row of U each sample belongs to. Samples may come in any order (they are grouped by
    concept once, at the start). n_concepts: rows of U (default max(concept_index) + 1); labels:
    interaction label of each row, kept in the metadata. fused_target_flags: the instruction set
    the fused engine is built for (None: this machine's; `engines.fused_build.TARGETS`, for benchmarks).

    The curve records E(W^T, U^T) (times the normalisation) every record_every iterations and
    after the last update. Returns a TrainResult; raises TrainingDiverged when E turns NaN/inf or
    exceeds explode_factor times its initial value, naming the iteration.

    train_config.optimiser = "adam" replaces Eq. (13)-(16) by Adam: faster, for live classroom
    runs only, a DEVIATION from the paper; metadata["optimiser"] then says
    "adam (deviation from the paper)".
    """
    cfg = replace(
        train_config, engine=resolve_engine(train_config.engine, model_config)
    )  # "auto" made concrete: recorded as run
    vi, mo_target, concept_index, n_concepts = _check_inputs(vi, mo_target, concept_index, model_config, n_concepts)
    if labels is not None and len(labels) != n_concepts:
        raise ValueError(f"{len(labels)} labels for {n_concepts} concepts")
    tdtype = cfg.torch_dtype
    scale = error_scale(vi.shape[0], cfg.error_normalisation)
    w0 = init_weights(model_config, cfg.seed, tdtype)
    params = [w0[k].numpy().copy() for k in WEIGHT_NAMES] + [
        initial_concept_vectors(n_concepts, model_config, tdtype).numpy()
    ]
    extra = {}
    if cfg.engine in ENGINES:
        engine = gradient_engine(
            vi.detach().numpy(),
            mo_target.detach().numpy(),
            concept_index.numpy(),
            n_concepts,
            model_config,
            params[0].dtype,
            cfg,
            fused_target_flags,
        )
        extra = {"block_size": engine.block_size, "padded_samples": engine.padded_samples}

        def gradients():
            e, gw, gu = engine.error_and_gradients(*params, scale)
            return e, list(gw) + [gu]
    else:
        engine = contextlib.nullcontext()
        vi_t, mo_t = vi.to(tdtype), mo_target.to(tdtype)

        def gradients():
            w = {k: torch.from_numpy(p) for k, p in zip(WEIGHT_NAMES, params[:3])}
            e, gw, gu = autograd_error_and_gradients(
                w, torch.from_numpy(params[3]), vi_t, mo_t, concept_index, model_config.n_mo, scale, model_config
            )
            return e, [gw[k].numpy() for k in WEIGHT_NAMES] + [gu.numpy()]

    with engine, single_threaded_libraries() if cfg.engine != "autograd" else contextlib.nullcontext():
        curve_t, curve_e, e0, seconds = algorithm1(gradients, params, cfg, what="training")

    model = SNNPB(
        model_config, dtype=tdtype, weights={k: torch.from_numpy(p.copy()) for k, p in zip(WEIGHT_NAMES, params[:3])}
    )
    meta = training_metadata(
        cfg, model_config, scale, vi.shape[0], n_concepts, labels, curve_e, e0, seconds, cfg.engine, **extra
    )
    meta.update(metadata or {})
    return TrainResult(
        model=model,
        concept_vectors=torch.from_numpy(params[3].copy()),
        curve_iterations=curve_t,
        curve_error=curve_e,
        metadata=meta,
    )
