"""Algorithm 1 for the baselines: the loop of `learning.algorithm1` on their own gradients, and
the iteration counts and learning coefficients the shipped baselines were trained with."""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
import torch

from ..learning import TrainConfig, TrainResult, algorithm1, error_scale, training_metadata
from ..setups import AUTO_ENGINE
from ..threads import single_threaded_libraries, single_threaded_torch
from .engines import FirstOrderBlocked, RecurrentEngine
from .networks import BASELINE_WEIGHT_NAMES, BaselineConfig, FirstOrderPB, Prepared, baseline_error_and_gradients

# Iterations of Algorithm 1 for the shipped baselines, chosen by measured cost (the budget:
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

_ITERATIONS_NOTE = {
    "nnpb": "30,000 iterations, as the paper and the sNNPB (the blocked engine: ~3 ms per Block 3 and ~10 ms per "
    "Block 4 iteration on one core)",
    "rnnpb": "12,000 iterations (the paper: 30,000): one BPTT iteration over every sequence costs ~30 ms on a free core, "
    "so a Block 4 network trains in about 6 minutes, the budget of issue 7",
}


def baseline_train_config(model: str, setup: str = "hue-linear", **overrides) -> TrainConfig:
    """The paper's rule (Eq. 13-16) with the baseline's alpha and iteration count (recorded above)."""
    alpha = BASELINE_ALPHA[model]
    return TrainConfig(**{"alpha_w": alpha, "alpha_u": alpha, "iterations": BASELINE_ITERATIONS[model], **overrides})


def train_baseline(
    vi,
    mo_target,
    concept_index,
    sequence_length,
    config: BaselineConfig,
    train_config: TrainConfig,
    n_concepts: int | None = None,
    labels=None,
    metadata: dict | None = None,
) -> TrainResult:
    """Algorithm 1 for a baseline: W and every u_i by the paper's momentum rule, full batch.

    vi (S, N_VI), mo_target (S, N_MO), concept_index (S,): as for `learning.train`, with the
    samples of each sequence consecutive; sequence_length (Q,) the length of each sequence in
    that order. Gradients by the fast engines (engine="blocked") or autograd (BPTT for the
    RNNPB), on one thread. Raises TrainingDiverged as `learning.train` does.
    """
    cfg = (
        train_config if train_config.engine != AUTO_ENGINE else replace(train_config, engine="blocked")
    )  # their fast engine
    if cfg.optimiser != "paper":
        raise ValueError("the baselines are trained with the paper's rule only (optimiser='paper')")
    if cfg.engine == "fused":
        raise ValueError("the fused engine trains the sNNPB only; train a baseline with engine='blocked' or 'autograd'")
    dtype = cfg.torch_dtype
    vi = torch.as_tensor(vi, dtype=dtype)
    mo_target = torch.as_tensor(mo_target, dtype=dtype)
    concept_index = np.asarray(concept_index, np.int64)
    n_concepts = int(concept_index.max()) + 1 if n_concepts is None else int(n_concepts)
    if vi.dim() != 2 or vi.shape[1] != config.n_vi or tuple(mo_target.shape) != (len(vi), config.n_mo):
        raise ValueError(
            f"vi must be (S, {config.n_vi}) and mo_target (S, {config.n_mo}), got {tuple(vi.shape)} and {tuple(mo_target.shape)}"
        )
    data = Prepared.build(vi, mo_target, concept_index, sequence_length, dtype)
    net = FirstOrderPB(config, seed=cfg.seed, dtype=dtype)
    scale = error_scale(len(vi), cfg.error_normalisation)
    weights = [getattr(net, k).detach().numpy().copy() for k in BASELINE_WEIGHT_NAMES]  # W^0 (model.init_weights)
    params = weights + [np.zeros((n_concepts, config.n_pb), weights[0].dtype)]  # U^0 = 0
    blocked = cfg.engine == "blocked"  # hand-written gradients; engine="autograd": the reference
    if blocked and config.recurrent:
        engine = RecurrentEngine(data, n_concepts, config, params[0].dtype)
    elif blocked:  # the NNPB on the sNNPB's fast blocked engine
        engine = FirstOrderBlocked(
            vi.numpy(), mo_target.numpy(), concept_index, n_concepts, config, params[0].dtype, cfg.threads
        )

    def gradients():
        if blocked:
            e, gw, gu = engine.error_and_gradients(*params, scale)
            return e, list(gw) + [gu]
        w = {k: torch.from_numpy(p) for k, p in zip(BASELINE_WEIGHT_NAMES, params[:3])}
        e, gw, gu = baseline_error_and_gradients(net, w, torch.from_numpy(params[3]), data, scale)
        return e, [gw[k].numpy() for k in BASELINE_WEIGHT_NAMES] + [gu.numpy()]

    try:  # the RNNPB's BPTT on one core (the budget above)
        with single_threaded_torch(), single_threaded_libraries() if blocked else contextlib.nullcontext():
            curve_t, curve_e, e0, seconds = algorithm1(
                gradients, params, cfg, what=f"{config.model} training", label=config.model
            )
    finally:
        if blocked:
            engine.close()
    trained = FirstOrderPB(
        config, dtype=dtype, weights={k: torch.from_numpy(p.copy()) for k, p in zip(BASELINE_WEIGHT_NAMES, params[:3])}
    )
    meta = {
        "model": config.model,
        **training_metadata(
            cfg,
            config,
            scale,
            len(vi),
            n_concepts,
            labels,
            curve_e,
            e0,
            seconds,
            engine=("numpy BPTT" if config.recurrent else "blocked (first order)") if blocked else "autograd",
            sequences=int(len(data.seq_concept)),
            longest_sequence=int(len(data.alive)),
            ms_per_iteration=1000.0 * seconds / max(1, cfg.iterations + 1),
            iterations_choice=_ITERATIONS_NOTE[config.model],
        ),
    }
    meta.update(metadata or {})
    return TrainResult(
        model=trained,
        concept_vectors=torch.from_numpy(params[3].copy()),
        curve_iterations=curve_t,
        curve_error=curve_e,
        metadata=meta,
    )
