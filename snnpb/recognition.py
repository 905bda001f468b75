"""Recognition: fitting a concept vector to a few examples with the weights frozen (SPEC 9).

Paper, "Testing Recognition and Imitation": for each of the 36 interactions the trained network
is shown 12 fresh teacher examples; its concept vector u_i starts at zero and is adjusted by
back-propagating the averaged output error, with the connection weights W left unchanged.

With W frozen the sem-net's output VR(t) of every example step is fixed, and Eq. (8)-(9) make
the motor output an affine function of u:  MO_s = A_s [1, u],  A_s[i, k] = sum_j w_sC(i,j)<-PB(k)
[1, VR_s]_j. The averaged error of interaction c is therefore a quadratic in u,

    E_c(u) = [1, u]^T Q_c [1, u] - 2 b_c^T [1, u] + const,
    Q_c = mean_s A_s^T A_s,   b_c = mean_s A_s^T MO_hat_s,

and its gradient 2 (Q_c [1, u] - b_c) is exactly the gradient back-propagation computes (the
tests check this against autograd). The kit iterates the paper's momentum rule, Eq. (13)-(14),
on that gradient, so each iteration costs a few 7 x 7 products instead of a pass over the data;
the exact minimiser of E_c is computed alongside to show that the iterations have converged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from .data import RECOGNITION_STREAM, DataConfig, Dataset, generate_dataset
from .episodes import EpisodeSettings
from .interactions import ALL_INTERACTIONS
from .model import SNNPB, encode_motor, with_bias


@dataclass(frozen=True)
class RecognitionConfig:
    """Recognition of SPEC 9."""

    examples: int = 12  # fresh teacher examples per interaction (paper)
    iterations: int = 10_000  # momentum-rule iterations from u = 0; the error has converged (book/02)
    alpha: float = 2.0  # learning coefficient alpha_u of Eq. (14) on the averaged error
    eta: float = 0.1  # coefficient eta_u of Eq. (13)
    curve_every: int = 10  # record the error every this many iterations

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Recognition:
    """Recognised concept vectors of the interactions in canonical order."""

    concept_vectors: torch.Tensor  # (C, N_PB) u_c after the iterations
    optimum: torch.Tensor  # (C, N_PB) exact minimiser of each E_c (least squares)
    error: torch.Tensor  # (C,) averaged error E_c at concept_vectors
    optimum_error: torch.Tensor  # (C,) E_c at the optimum
    curve: np.ndarray  # (iterations // curve_every + 1,) mean over c of E_c during the iterations
    interactions: list  # the C interactions, canonical order


def recognition_dataset(seed: int = 0, settings: EpisodeSettings = EpisodeSettings(), examples: int = 12, jobs: int = 1) -> Dataset:
    """The fresh examples of SPEC 9: `examples` random-layout teacher sequences per interaction."""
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


def recognise(net: SNNPB, dataset: Dataset, config: RecognitionConfig = RecognitionConfig()) -> Recognition:
    """Fit one concept vector per interaction of `dataset`, W frozen, u from zero (SPEC 9)."""
    q, b, e0, interactions = quadratic_forms(net, dataset)
    c, p = q.shape[0], q.shape[1] - 1
    u = torch.zeros(c, p, dtype=torch.float64)
    delta = torch.zeros_like(u)
    curve = [float(quadratic_error(q, b, e0, u).mean())]
    for it in range(1, config.iterations + 1):
        grad = 2.0 * (torch.einsum("ckl,cl->ck", q, with_bias(u)) - b)[:, 1:]  # dE_c/du, (C, P)
        delta = (1.0 - config.eta) * delta + config.eta * (-grad)  # Eq. (13)
        u = u + config.alpha * delta  # Eq. (14)
        if it % config.curve_every == 0:
            err = float(quadratic_error(q, b, e0, u).mean())
            if not np.isfinite(err) or err > 1e6 * max(curve[0], 1e-12):
                raise FloatingPointError(f"recognition diverged at iteration {it} (mean error {err:.3g}); lower RecognitionConfig.alpha")
            curve.append(err)
    optimum = torch.linalg.lstsq(q[:, 1:, 1:], (b[:, 1:] - q[:, 1:, 0]).unsqueeze(-1)).solution.squeeze(-1)  # (C, P)
    return Recognition(
        concept_vectors=u.to(net.w_sc_pb.dtype),
        optimum=optimum.to(net.w_sc_pb.dtype),
        error=quadratic_error(q, b, e0, u),
        optimum_error=quadratic_error(q, b, e0, optimum),
        curve=np.array(curve),
        interactions=interactions,
    )
