"""Recognition for the baselines: the one recognition loop (`recognition.momentum_descent`) on
gradients from their training engines, and the iteration counts the shipped evaluations used."""

from __future__ import annotations

import numpy as np
import torch

from ..interactions import ALL_INTERACTIONS
from ..model import encode_motor
from ..recognition import Recognition, RecognitionConfig, momentum_descent, momentum_method
from ..threads import single_threaded_libraries
from .engines import FirstOrderBlocked, RecurrentEngine
from .networks import BASELINE_WEIGHT_NAMES, FirstOrderPB, Prepared

# Recognition iterations (Eq. 13-14 on u, W frozen, from u = 0); each JSON result records how
# much any E_c still fell over the last 10% of them ("recognition_converged_gap").
BASELINE_RECOGNITION_ITERATIONS = {"nnpb": 3_000, "rnnpb": 1_500}


def baseline_recognition_config(model: str) -> RecognitionConfig:
    """The recognition of the shipped baseline evaluations: RecognitionConfig with their iterations."""
    return RecognitionConfig(iterations=BASELINE_RECOGNITION_ITERATIONS[model])


def recognise_baseline(
    net: FirstOrderPB, dataset, config: RecognitionConfig | None = None, starts=None, start_iterations: int = 300
) -> Recognition:
    """Fit one concept vector per interaction of `dataset` with W frozen, u from zero.

    E_c(u_c) = mean over the steps of interaction c's examples of |MO - MO_hat|^2; all u_c are
    updated together by Eq. (13)-(14) on dE_c/du_c (`recognition.momentum_descent`, the loop of
    the sNNPB's recognition). The gradient comes from the training engines (blocked NNPB, numpy
    BPTT for the RNNPB) on one thread: u_c touches only c's samples, so dE_c/du_c = (S / S_c)
    dE/du_c of the error averaged over all S samples. There is no exact optimum here
    (`exact_optimum` is None); `error_before_last_tenth` shows how far from flat the curve was.

    starts (K, N_PB), optional: a DEVIATION from the paper's protocol (u from zero), for the
    book's diagnosis of the baselines, whose error is not convex in u. Every interaction is
    first fitted for `start_iterations` from zero and from each of the K starts (e.g. the
    network's trained concept vectors); the main iterations then continue from the start that
    reached the lowest E_c, for that interaction (`chosen_start`)."""
    cfg = net.config
    config = config or baseline_recognition_config(cfg.model)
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
            per_sample = ((net.forward_prepared(data, torch.as_tensor(u, dtype=dtype), w) - data.target) ** 2).sum(
                -1
            )  # (S,)
            return torch.zeros(n_c, dtype=dtype).index_add(0, data.row_concept, per_sample) / counts_t

    def gradient(u):  # dE_c/du_c (C, N_PB)
        _, _, g_u = engine.error_and_gradients(*weights, u, 1.0 / s)
        return g_u * (s / counts)[:, None]

    u0 = np.zeros((n_c, cfg.n_pb), ndtype)
    chosen = np.zeros(n_c, np.int64)  # 0: from zero; k: from starts[k - 1]
    method = momentum_method(config.iterations)
    with single_threaded_libraries():
        if starts is not None:
            candidates = [np.zeros((n_c, cfg.n_pb), ndtype)] + [
                np.tile(np.asarray(v, ndtype), (n_c, 1)) for v in np.asarray(starts)
            ]
            ends = [momentum_descent(gradient, c0, start_iterations, config.alpha, config.eta)[0] for c0 in candidates]
            errs = np.stack([errors(e).numpy() for e in ends])  # (K+1, C)
            chosen = errs.argmin(0)
            u0 = np.stack([candidates[k][c] for c, k in enumerate(chosen)])
            method = (
                f"paper momentum rule, Eq. (13)-(14), {config.iterations} iterations from the best of u = 0 and "
                f"{len(candidates) - 1} starts ({start_iterations} iterations each; a deviation from the paper)"
            )
        u, curve, mark = momentum_descent(
            gradient, u0, config.iterations, config.alpha, config.eta, errors, config.curve_every
        )
        final = errors(u)
    engine.close()
    return Recognition(
        concept_vectors=torch.as_tensor(u, dtype=dtype),
        error=final,
        error_before_last_tenth=mark,
        curve=curve,
        interactions=[ALL_INTERACTIONS[c] for c in present],
        method=method,
        chosen_start=chosen,
    )
