"""The engines Algorithm 1 runs on: E and its exact gradients, Eq. (7)-(12), and which one a run uses.

- `blocked`: numpy and torch calls over blocks of one concept (the shipped networks' engine);
- `fused`: the same blocks in one compiled C loop, built and cached by `fused_build`;
- `resolve_engine`: the one place where "auto" becomes an engine (training, a sweep's folder, the
  command line, the benchmarks all call it); `gradient_engine`: the object for a resolved name.
"""

from __future__ import annotations

import sys

from ..model import ModelConfig
from ..setups import AUTO_ENGINE


def resolve_engine(engine: str, *configs: ModelConfig, found: set[str] | None = None, folder=None) -> str:
    """The training engine that `engine` names on this machine; any name but "auto" is itself.

    "auto" in a folder (`found`: the engines recorded by the sNNPB networks already in `folder`, a
    sweep's resume): the engine of those networks (a run goes on as it began; ValueError when they
    hold both), else "fused" where it can be built for the layer sizes of every one of `configs`
    (default: the default network's; a C compiler, `fused_build.available`), else "blocked" with a
    note on stderr (the same mathematics, slower, other last bits). With `found`, says which on
    stdout and why."""
    if engine != AUTO_ENGINE:
        return engine
    found = set(found or ()) - {None}
    if len(found) > 1:
        raise ValueError(
            f"--engine auto: {folder} holds networks of both training engines ({' and '.join(sorted(found))}): "
            "name the one to go on with (--engine blocked or --engine fused)"
        )
    if found:
        chosen, why = found.pop(), f"the engine of the networks already in {folder}"
    else:
        from .fused_build import available

        reason = next(filter(None, (available(c) for c in configs or (ModelConfig(),))), None)
        chosen = "fused" if reason is None else "blocked"
        if reason is not None:
            print(
                "note: engine 'auto' trains with the blocked engine (slower, other last bits), since the fused engine "
                f"cannot be built here: {reason}",
                file=sys.stderr,
                flush=True,
            )
        why = (
            "this machine can build it" if chosen == "fused" else "the fused engine cannot be built here, see the note"
        )
    if folder is not None:
        print(f"training engine: {chosen} (--engine auto: {why})", flush=True)
    return chosen


def gradient_engine(
    vi,
    mo_target,
    concept_index,
    n_concepts: int,
    model_config: ModelConfig,
    dtype,
    cfg,
    fused_target_flags: tuple[str, ...] | None = None,
):
    """The engine object of cfg.engine ("blocked" or "fused", a `learning.TrainConfig`) over these
    samples (numpy arrays), with cfg's threads, block size and (blocked) blocks per call.
    fused_target_flags: the instruction set the fused engine is compiled for (None: this
    machine's; `fused_build.TARGETS`)."""
    data = (vi, mo_target, concept_index, n_concepts, model_config, dtype, cfg.threads, cfg.block_size)
    if cfg.engine == "blocked":
        from .blocked import BlockedGradients

        return BlockedGradients(*data, cfg.blocks_per_pass)
    if cfg.engine == "fused":
        from .fused import FusedGradients
        from .fused_build import NATIVE

        return FusedGradients(*data, target_flags=NATIVE if fused_target_flags is None else fused_target_flags)
    raise ValueError(f"engine {cfg.engine!r} has no gradient engine object (autograd is computed in place)")
