"""Checkpoints of trained networks: W, U and how they were made.

A checkpoint is one `torch.save` file of plain data only (tensors, dicts, lists, str, int, float,
bool, None), so `torch.load(..., weights_only=True)` reads it without running any code:

    {"format": "snnpb-checkpoint", "format_version": 1,
     "weights": {"w_h_vi": ..., "w_vr_h": ..., "w_sc_pb": ...},     # W, Eq. (7)-(9)
     "concept_vectors": (n_concepts, N_PB) tensor,                   # U, row i = u_i
     "curve": {"iteration": (R,) int64, "error": (R,) float64},      # learning curve
     "metadata": {setup, model_config, block, interactions, seed, optimiser,
                  optimiser_settings, iterations, final_error, version, command, ...}}

A first-order baseline (`snnpb.baselines`: NNPB, RNNPB) is stored the same way, with its own
weights {"w_h_in", "w_vr_h", "w_mo_vr"} and metadata["model"] = "nnpb" or "rnnpb"; a file
without "model" holds an sNNPB (every file made before the baselines existed).

Files are written atomically (a temporary file in the same folder, then os.replace), so a crash
never leaves half a checkpoint under the real name. Loading checks the format, every key, the
shapes against the setup, and the setup the caller asks for; any problem is a ValueError that
says what is wrong.
"""

from __future__ import annotations

import io
import os
import shlex
import sys
from pathlib import Path

import numpy as np
import torch

from . import __version__
from .atomic import atomic_open
from .model import SNNPB, ModelConfig, check_setup
from .validate import check_checkpoint, checkpoint_sha256, made_from_another_checkpoint  # noqa: F401  (public here too)

FORMAT = "snnpb-checkpoint"
FORMAT_VERSION = 1
REQUIRED_METADATA = (
    "setup",
    "model_config",
    "block",
    "interactions",
    "seed",
    "optimiser",
    "optimiser_settings",
    "iterations",
    "final_error",
    "version",
    "command",
)


def _plain(x, where: str = "metadata"):
    """x as plain str/int/float/bool/None/list/dict (what weights_only loading accepts)."""
    if x is None or isinstance(x, (str, bool, int, float)):
        return x
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (list, tuple)):
        return [_plain(v, where) for v in x]
    if isinstance(x, dict):
        return {str(k): _plain(v, where) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise ValueError(f"{where}: cannot store a {type(x).__name__} in a checkpoint (plain data only)")


def default_command() -> str:
    """The command line of this process, as a record of what made a checkpoint."""
    return shlex.join([os.path.basename(sys.executable)] + sys.argv)


def save_checkpoint(
    path, model: SNNPB, concept_vectors: torch.Tensor, metadata: dict, curve_iterations=None, curve_error=None
) -> Path:
    """Write W, U, the learning curve and metadata to `path` atomically. Returns the path.

    metadata must name at least: block, interactions (labels of U's rows), seed, optimiser,
    optimiser_settings, iterations, final_error; setup, model_config, version (snnpb.__version__)
    and command (this process's command line) are filled in when missing.
    """
    path = Path(path)
    cfg = model.config
    meta = dict(metadata)
    meta.setdefault("setup", cfg.setup)
    meta.setdefault("model_config", cfg.to_dict())
    meta.setdefault("version", __version__)
    meta.setdefault("command", default_command())
    if getattr(model, "kind", "snnpb") == "baseline":
        meta.setdefault("model", cfg.model)
    if meta["setup"] != cfg.setup:
        raise ValueError(f"metadata says setup {meta['setup']!r} but the model is {cfg.setup!r}")
    missing = [k for k in REQUIRED_METADATA if k not in meta]
    if missing:
        raise ValueError(f"checkpoint metadata lacks {', '.join(missing)}")
    u = torch.as_tensor(concept_vectors).detach().cpu().clone()
    if u.dim() != 2 or u.shape[1] != cfg.n_pb:
        raise ValueError(f"concept_vectors must have shape (n_concepts, {cfg.n_pb}), got {tuple(u.shape)}")
    if len(meta["interactions"]) not in (0, u.shape[0]):
        raise ValueError(f"{len(meta['interactions'])} interaction labels for {u.shape[0]} concept vectors")
    contents = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "weights": {k: v.detach().cpu().clone() for k, v in model.weights().items()},
        "concept_vectors": u,
        "curve": {
            "iteration": torch.as_tensor(np.asarray([] if curve_iterations is None else curve_iterations, np.int64)),
            "error": torch.as_tensor(np.asarray([] if curve_error is None else curve_error, np.float64)),
        },
        "metadata": _plain(meta),
    }
    with atomic_open(path, "wb") as f:
        torch.save(contents, f)
    return path


def save_result(path, result, block, interactions=None, command: str | None = None) -> Path:
    """Save a learning.TrainResult (its metadata supplies seed, optimiser, iterations, ...)."""
    meta = dict(result.metadata)
    meta["block"] = str(block)
    if interactions is not None:
        meta["interactions"] = [str(i) for i in interactions]
    meta.setdefault("interactions", [])
    if command is not None:
        meta["command"] = command
    return save_checkpoint(
        path, result.model, result.concept_vectors, meta, result.curve_iterations, result.curve_error
    )


def load_checkpoint(path, setup: str | None = None, dtype: torch.dtype = torch.float32, model: str | None = None):
    """Read a checkpoint: returns (model, concept_vectors, metadata, curve).

    setup: when given, the file must hold a network of that setup; model ('snnpb', 'nnpb',
    'rnnpb'): when given, the file must hold that kind of network. The network comes back as
    the class its metadata names (an `SNNPB`, or a `baselines.FirstOrderPB`). Raises
    FileNotFoundError for a missing file and ValueError for anything else wrong (truncated,
    corrupt, not a checkpoint, missing keys, wrong shapes, another setup or model).
    """
    return _load(_read(path), Path(path), setup, dtype, model)


def read_checkpoint(path, setup: str | None = None, dtype: torch.dtype = torch.float32, model: str | None = None):
    """`load_checkpoint`, and the SHA-256 of the very bytes it loaded (the file is read once, so a
    result never records the hash of a file replaced meanwhile): (model, concept_vectors,
    metadata, curve, sha256)."""
    data = _read(path)
    return (*_load(data, Path(path), setup, dtype, model), checkpoint_sha256(data))


def load_checkpoint_bytes(data: bytes, name: str = "network", **kwargs):
    """`load_checkpoint` of a checkpoint's bytes (what a sweep's task receives or returns), with
    the same checks; the messages call it `<name>.pt`; kwargs are those of load_checkpoint."""
    return _load(data, Path(f"{name}.pt"), **kwargs)


def _read(path) -> bytes:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    return path.read_bytes()


def _load(
    data: bytes, path: Path, setup: str | None = None, dtype: torch.dtype = torch.float32, model: str | None = None
):
    """The checks and the network of `load_checkpoint`, from the file's bytes; `path` names it in the messages."""
    if setup is not None:
        check_setup(setup)
    try:
        contents = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, garbage, pickled code: all refused the same way
        raise ValueError(
            f"{path} is not a readable snnpb checkpoint (truncated or corrupt?): "
            f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        ) from None
    if not isinstance(contents, dict) or contents.get("format") != FORMAT:
        raise ValueError(f"{path} is not an snnpb checkpoint (no format marker {FORMAT!r})")
    if contents.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{path} has checkpoint format version {contents.get('format_version')!r}; "
            f"this snnpb reads version {FORMAT_VERSION}"
        )
    missing = [k for k in ("weights", "concept_vectors", "curve", "metadata") if k not in contents]
    if missing:
        raise ValueError(f"{path} lacks {', '.join(missing)}")
    meta = contents["metadata"]
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: metadata is not a dict")
    missing = [k for k in REQUIRED_METADATA if k not in meta]
    if missing:
        raise ValueError(f"{path}: metadata lacks {', '.join(missing)}")
    check_checkpoint(path, contents)  # finite real tensors, labels, typed metadata (snnpb.validate)
    if setup is not None and meta["setup"] != setup:
        raise ValueError(f"{path} holds a {meta['setup']!r} network, not the {setup!r} one asked for")
    kind = meta.get("model", "snnpb")
    if model is not None and kind != model:
        raise ValueError(f"{path} holds a {kind!r} network, not the {model!r} one asked for")
    return _network_from(path, contents, meta, kind, dtype)


def _network_from(path, contents: dict, meta: dict, kind: str, dtype):
    """The network, its concept vectors, metadata and curve, after checking model_config, every
    weight's shape and U against each other (an SNNPB, or a baselines.FirstOrderPB)."""
    if kind == "snnpb":
        config_class, network_class, what = ModelConfig, SNNPB, "setup {setup!r}"
    else:
        from .baselines import BaselineConfig, FirstOrderPB

        config_class, network_class, what = BaselineConfig, FirstOrderPB, "a {model} {setup!r}"
    try:
        cfg = config_class(**meta["model_config"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: bad model_config {meta['model_config']!r}: {e}") from None
    if getattr(cfg, "model", "snnpb") != kind or cfg.setup != meta["setup"]:
        raise ValueError(
            f"{path}: model_config ({getattr(cfg, 'model', 'snnpb')}, {cfg.setup}) disagrees with metadata ({kind}, {meta['setup']})"
        )
    weights = contents["weights"]
    if not isinstance(weights, dict):
        raise ValueError(f"{path}: weights is not a dict")
    for name, shape in cfg.weight_shapes.items():
        if name not in weights:
            raise ValueError(f"{path}: weights lack {name!r}")
        if not isinstance(weights[name], torch.Tensor) or tuple(weights[name].shape) != shape:
            raise ValueError(
                f"{path}: weight {name!r} should be a {shape} tensor for " + what.format(model=kind, setup=cfg.setup)
            )
    u = contents["concept_vectors"]
    if not isinstance(u, torch.Tensor) or u.dim() != 2 or u.shape[1] != cfg.n_pb:
        raise ValueError(f"{path}: concept_vectors should be an (n_concepts, {cfg.n_pb}) tensor")
    return network_class(cfg, dtype=dtype, weights=weights), u.to(dtype), meta, contents["curve"]
