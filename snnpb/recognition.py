"""Recognition: fitting a concept vector to a few examples with the weights frozen.

Paper, "Testing Recognition and Imitation": for each of the 36 interactions the trained network
is shown 12 fresh teacher examples; its concept vector u_i starts at zero and is adjusted by
back-propagating the averaged output error, with the connection weights W left unchanged.

One loop does this for every network (`momentum_descent`): the paper's momentum rule, Eq.
(13)-(14) (`learning.PaperMomentum`, the rule of training, here on u alone), from u = 0 for
`RecognitionConfig.iterations` steps, with the divergence check of training. The network supplies
only its gradient dE_c/du_c and its errors E_c. The u after the last step are the recognised
vectors the imitation test uses; fewer iterations are a recognition budget (early stopping).

For the sNNPB the gradient is cheap and the optimum is known exactly. With W frozen the sem-net's
output VR(t) of every example step is fixed, and Eq. (8)-(9) make the motor output an affine
function of u:  MO_s = A_s [1, u],  A_s[i, k] = sum_j w_sC(i,j)<-PB(k) [1, VR_s]_j. The averaged
error of interaction c is therefore a quadratic in u,

    E_c(u) = [1, u]^T Q_c [1, u] - 2 b_c^T [1, u] + const,
    Q_c = mean_s A_s^T A_s,   b_c = mean_s A_s^T MO_hat_s,

and its gradient 2 (Q_c [1, u] - b_c) is exactly the gradient back-propagation computes (the
tests check this against autograd), so each iteration costs a few 7 x 7 products instead of a
pass over the data. The exact minimiser of E_c is computed alongside (`Recognition.exact_optimum`)
to show how close the iterations came.

The quadratic also says where the rule is stable. On a mode of curvature lambda (an eigenvalue of
the Hessian 2 Q_c[1:, 1:]) one step maps (Delta u, u) by a 2 x 2 matrix with determinant 1 - eta
and trace 2 - eta - alpha eta lambda, so the iteration converges iff alpha eta lambda < 2 (2 - eta)
(3.8 for eta = 0.1), and below about that bound its slowest decay is sqrt(1 - eta) per step
whatever alpha is. A network whose largest curvature breaks the bound at the configured alpha
(some Gaussian-code networks of Block 2) would diverge within a few dozen steps; for those
interactions only, alpha is lowered to STABLE_FRACTION of the bound (`stable_alpha`) and the result
says so. Everywhere else alpha is the configured one, unchanged. The first-order baselines (`baselines.recognise_baseline`)
run the same loop on gradients from their training engines; their error is not quadratic in u
and they have no exact optimum.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from .data import RECOGNITION_STREAM, DataConfig, Dataset, generate_dataset
from .episodes import EpisodeSettings
from .interactions import ALL_INTERACTIONS
from .learning import DIVERGENCE_FACTOR, PaperMomentum, check_divergence
from .model import SNNPB, encode_motor, with_bias


STABLE_FRACTION = 0.9  # an interaction's alpha is lowered to this fraction of its stability bound, where it exceeds it


@dataclass(frozen=True)
class RecognitionConfig:
    """Recognition by the paper's momentum rule from u = 0."""

    examples: int = 12  # fresh teacher examples per interaction (paper)
    iterations: int = 10_000  # momentum-rule steps from u = 0; the sNNPB's E_c has converged by then (book/02)
    alpha: float = 2.0  # learning coefficient alpha_u of Eq. (14) on the averaged error
    eta: float = 0.1  # coefficient eta_u of Eq. (13)
    curve_every: int = 10  # record the error every this many iterations (and after the last)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Recognition:
    """Recognised concept vectors of the interactions in canonical order, and how they were found."""

    concept_vectors: torch.Tensor  # (C, N_PB) u_c after the iterations: what the imitation test uses
    error: torch.Tensor  # (C,) averaged error E_c at concept_vectors
    error_before_last_tenth: torch.Tensor  # (C,) E_c at iteration int(0.9 * iterations)
    curve: np.ndarray  # (R,) mean over c of E_c every curve_every iterations and after the last
    interactions: list  # the C interactions, canonical order
    method: str  # how concept_vectors were found: rule, start, iterations
    exact_optimum: torch.Tensor | None = None  # (C, N_PB) exact minimiser of each E_c (sNNPB: least squares); None: unknown
    exact_optimum_error: torch.Tensor | None = None  # (C,) E_c at exact_optimum
    chosen_start: np.ndarray | None = None  # (C,) baselines with restarts: the start each interaction went on from (0: zero)
    lowered_alpha: dict | None = None  # {interaction label: alpha used} where the configured alpha was over the stability bound; None: none was

    @property
    def converged_gap(self) -> float:
        """How far from converged: the largest E_c minus its exact optimum where that is known,
        else the largest drop of an E_c over the last 10% of the iterations."""
        if self.exact_optimum_error is not None:
            return float((self.error - self.exact_optimum_error).max())
        return float((self.error_before_last_tenth - self.error).max())

    @property
    def optimum_error(self) -> torch.Tensor | None:
        """exact_optimum_error (the name chapter 2 uses)."""
        return self.exact_optimum_error


def momentum_method(iterations: int) -> str:
    return f"paper momentum rule, Eq. (13)-(14), from u = 0, {iterations} iterations"


def stable_alpha(hessian_max_eigenvalue: torch.Tensor, alpha: float, eta: float, fraction: float = STABLE_FRACTION) -> torch.Tensor:
    """(C,) alpha per interaction: the configured alpha, or `fraction` of the momentum rule's
    stability bound 2 (2 - eta) / (eta lambda_max) where alpha is over that bound (module docstring)."""
    lam = hessian_max_eigenvalue.to(torch.float64).clamp_min(1e-300)  # (C,)
    bound = 2.0 * (2.0 - eta) / (eta * lam)  # (C,) alpha at which the stiffest mode stops converging
    return torch.where(alpha < bound, torch.full_like(lam, alpha), fraction * bound)


def momentum_descent(gradient, u0, iterations: int, alpha, eta: float, errors=None, curve_every: int = 10,
                     what: str = "recognition"):
    """Eq. (13)-(14) on u alone, W frozen: `iterations` steps of `learning.PaperMomentum` from u0.
    alpha: a number, or (C, 1) one per interaction (`stable_alpha`).

    gradient(u) -> dE_c/du_c (C, N_PB); errors(u) -> E_c (C,), optional. u0 (C, N_PB), numpy or
    torch (kept, not modified). With `errors`, the mean E_c is recorded every curve_every
    iterations and after the last, checked for divergence (`learning.check_divergence`), and
    E_c is also kept at iteration int(0.9 * iterations). Returns (u, curve, E_c at 90% or None)."""
    u = u0.clone() if isinstance(u0, torch.Tensor) else np.array(u0, copy=True)
    rule = PaperMomentum([u], [alpha], [eta])
    curve, mark = [], None
    for it in range(iterations + 1):
        if errors is not None:
            if it % curve_every == 0 or it == iterations:
                e = float(errors(u).mean())
                check_divergence(e, curve[0] if curve else e, it, iterations, DIVERGENCE_FACTOR, what,
                                 "lower RecognitionConfig.alpha")
                curve.append(e)
            if it == int(0.9 * iterations):
                mark = errors(u)
        if it == iterations:
            break
        rule.step([gradient(u)])
    return u, np.array(curve), mark


def recognition_dataset(seed: int = 0, settings: EpisodeSettings = EpisodeSettings(), examples: int = 12, jobs: int = 1) -> Dataset:
    """The fresh examples: `examples` random-layout teacher sequences per interaction."""
    return generate_dataset(
        ALL_INTERACTIONS, seed=seed, config=DataConfig(target_only=examples, per_dummy_colour=0), settings=settings,
        stream=RECOGNITION_STREAM, random_layout=True, jobs=jobs,
    )


def quadratic_forms(net: SNNPB, dataset: Dataset) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, list]:
    """Per interaction c of the dataset: Q_c (C, P+1, P+1), b_c (C, P+1), e0_c (C,) = mean |MO_hat|^2."""
    cfg = net.config
    dtype = torch.float64
    with torch.no_grad():
        vr = net.sem_net(torch.as_tensor(dataset.vision(cfg.visual_code))).to(dtype)  # (S, N_VR)
        target = encode_motor(torch.as_tensor(dataset.speeds, dtype=dtype), cfg.setup)  # (S, N_MO)
        w = net.w_sc_pb.detach().to(dtype).reshape(cfg.n_mo, 1 + cfg.n_vr, 1 + cfg.n_pb)  # (MO, 1+VR, 1+PB)
        a = torch.einsum("sj,ijk->sik", with_bias(vr), w)  # (S, MO, 1+PB): MO_s = A_s [1, u]
    concepts = torch.as_tensor(dataset.step_interaction())  # (S,) index into ALL_INTERACTIONS
    present = sorted(set(concepts.tolist()))
    q, b, e0 = [], [], []
    for c in present:
        rows = concepts == c
        ac, yc = a[rows], target[rows]
        q.append(torch.einsum("sik,sil->kl", ac, ac) / len(ac))
        b.append(torch.einsum("sik,si->k", ac, yc) / len(ac))
        e0.append((yc * yc).sum(-1).mean())
    return torch.stack(q), torch.stack(b), torch.stack(e0), [ALL_INTERACTIONS[c] for c in present]


def quadratic_error(q, b, e0, u) -> torch.Tensor:
    """E_c(u) for every c: (C,) from Q (C, P+1, P+1), b (C, P+1), e0 (C,), u (C, P)."""
    x = with_bias(u)  # (C, P+1)
    return torch.einsum("ck,ckl,cl->c", x, q, x) - 2 * (b * x).sum(-1) + e0


def _step_sizes(q: torch.Tensor, config: RecognitionConfig, interactions: list):
    """alpha for `momentum_descent` on the quadratic forms q (C, P+1, P+1): config.alpha itself
    when every interaction is within its stability bound, else (C, 1) from `stable_alpha`; and
    {label: lowered alpha} of the interactions over it (None: none)."""
    lam_max = torch.linalg.eigvalsh(2.0 * q[:, 1:, 1:])[:, -1]  # (C,) largest curvature of each E_c
    alphas = stable_alpha(lam_max, config.alpha, config.eta)  # (C,)
    lowered = torch.nonzero(alphas < config.alpha).flatten().tolist()
    if not lowered:
        return config.alpha, None
    return alphas.unsqueeze(1), {interactions[c].label: round(float(alphas[c]), 6) for c in lowered}


def recognise(net: SNNPB, dataset: Dataset, config: RecognitionConfig = RecognitionConfig(), stabilise: bool = True) -> Recognition:
    """Fit one concept vector per interaction of `dataset` to its examples, W frozen, u from zero:
    `momentum_descent` on the quadratic form of each E_c; the exact optimum alongside.
    stabilise: lower alpha where it is over an interaction's stability bound (`stable_alpha`);
    False runs the configured alpha everywhere (and may diverge)."""
    q, b, e0, interactions = quadratic_forms(net, dataset)

    def gradient(u):  # dE_c/du, (C, P)
        return 2.0 * (torch.einsum("ckl,cl->ck", q, with_bias(u)) - b)[:, 1:]

    def errors(u):
        return quadratic_error(q, b, e0, u)

    u0 = torch.zeros(q.shape[0], q.shape[1] - 1, dtype=torch.float64)
    alpha, lowered_alpha = _step_sizes(q, config, interactions) if stabilise else (config.alpha, None)
    u, curve, mark = momentum_descent(gradient, u0, config.iterations, alpha, config.eta, errors, config.curve_every)
    method = momentum_method(config.iterations)
    if lowered_alpha:
        method += f"; alpha lowered to {STABLE_FRACTION:g} of its stability bound for {len(lowered_alpha)} interaction(s)"
    optimum = torch.linalg.lstsq(q[:, 1:, 1:], (b[:, 1:] - q[:, 1:, 0]).unsqueeze(-1)).solution.squeeze(-1)  # (C, P)
    return Recognition(
        concept_vectors=u.to(net.w_sc_pb.dtype),
        error=errors(u),
        error_before_last_tenth=mark,
        curve=curve,
        interactions=interactions,
        method=method,
        exact_optimum=optimum.to(net.w_sc_pb.dtype),
        exact_optimum_error=errors(optimum),
        lowered_alpha=lowered_alpha,
    )
