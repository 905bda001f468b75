"""Checks of what the kit reads and writes: output paths, result files, checkpoints, seeds.

Every function raises ValueError with a message that names the file (or the command-line
option) and what is wrong, so the command line can print it as one line. Nothing here imports
torch at module level (the command line checks its arguments before loading it).

- `check_output` / `check_output_folder`: before any work, an output path must not be a folder
  (or a file, for a folder), must lie in a folder that can be written, and must not be one of the
  command's inputs.
- `read_json`, `check_cells`, `mismatches`: a result file is used only if it parses, holds a
  valid success table (36 labelled cells, values finite in 0..1 or null) and was made with the
  settings asked for now.
- `check_checkpoint`: the contents of a checkpoint (finite real tensors, concept vectors that
  match the labels, metadata of the right types), called by `checkpoint.load_checkpoint`;
  `check_trained_block`, before a network is evaluated: its block is one of the kit's and its
  concept vectors are that block's.
- `command_line`: a command as recorded in a file, its paths quoted (`shlex.join`).
- `SEED_MAX`, `check_seed`: seeds are integers 0..2**32 - 1.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shlex
import tempfile
from pathlib import Path

from .atomic import temp_prefix

RESULT_FORMAT = 1  # version of the result files' layout; a file without "result_format" is version 1
SEED_MAX = 2**32 - 1


# --- output paths -----------------------------------------------------------------------------


def _same(a, b) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return Path(a).resolve() == Path(b).resolve()


def _check_folder_writable(folder: Path, what: str) -> None:
    """folder (or, when it does not exist yet, its nearest existing ancestor) must be a folder we can write in."""
    probe = folder
    while not probe.exists():
        if probe.is_symlink():
            raise ValueError(f"{what}: {probe} is a broken link")
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise ValueError(f"{what}: {probe} is a file, not a folder")
    try:
        fd, name = tempfile.mkstemp(dir=probe, prefix=temp_prefix("snnpb-write-check"), suffix=".tmp")  # as atomic's
    except OSError as e:
        raise ValueError(f"{what}: cannot write in {probe} ({e.strerror or e})") from None
    os.close(fd)
    try:
        os.remove(name)
    except FileNotFoundError:
        pass


def check_output(path, option: str, inputs: dict | None = None) -> Path:
    """Refuse (ValueError) an output file path before any work: a folder, a path whose folder
    cannot be written, or one of `inputs` ({option: path} of the files the command reads)."""
    if path is None:
        return None
    p = Path(path)
    what = f"{option} {path}"
    if p.is_dir():
        raise ValueError(f"{what} is a folder; give a file name")
    for in_option, in_path in (inputs or {}).items():
        if in_path is not None and _same(p, in_path):
            raise ValueError(
                f"{what} is the {in_option.lstrip('-')} being read ({in_option} {in_path}); choose another output"
            )
    _check_folder_writable(p.absolute().parent, what)
    return p


def check_output_folder(path, option: str) -> Path:
    """Refuse (ValueError) an output folder that is a file or cannot be written (it may not exist yet)."""
    p = Path(path)
    what = f"{option} {path}"
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what} is a file, not a folder")
    _check_folder_writable(p.absolute(), what)
    return p


# --- result files -----------------------------------------------------------------------------


def read_json(path) -> dict:
    """The JSON object in `path`; ValueError naming the file if it does not parse or is not an object."""
    try:
        text = Path(path).read_text()
    except UnicodeDecodeError:
        raise ValueError(f"{path} is not a text file (corrupt?)") from None
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not valid JSON (truncated or corrupt?): {e.msg} at line {e.lineno}") from None
    if not isinstance(payload, dict):
        raise ValueError(f"{path} holds a JSON {type(payload).__name__}, not an object")
    return payload


def _fraction(value) -> bool:
    return (
        isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and 0.0 <= value <= 1.0
    )


def check_cells(payload: dict, path, allow_missing_success: bool = False) -> dict:
    """The success table of a result file: a "cells" object with the 36 interaction labels, each
    with "success" finite in 0..1 (or null: not measured) and, if present, "trained" true/false."""
    from .interactions import ALL_INTERACTIONS

    cells = payload.get("cells")
    if not isinstance(cells, dict):
        raise ValueError(f'{path}: no "cells" table')
    labels = [it.label for it in ALL_INTERACTIONS]
    missing = [lab for lab in labels if lab not in cells]
    if missing:
        raise ValueError(
            f"{path}: cells lack {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''} ({len(missing)} of 36)"
        )
    extra = sorted(set(cells) - set(labels))
    if extra:
        raise ValueError(f"{path}: cells has unknown labels {', '.join(extra[:3])}")
    for lab in labels:
        cell = cells[lab]
        if not isinstance(cell, dict):
            raise ValueError(f"{path}: cell {lab} is not an object")
        if "success" not in cell and not allow_missing_success:
            raise ValueError(f"{path}: cell {lab} has no success")
        v = cell.get("success")
        if v is not None and not _fraction(v):
            raise ValueError(f"{path}: cell {lab} has success {v!r}; expected a number in 0..1 or null")
        if "trained" in cell and not isinstance(cell["trained"], bool):
            raise ValueError(f"{path}: cell {lab} has trained {cell['trained']!r}; expected true or false")
    return cells


def check_fields(payload: dict, path, types: dict) -> None:
    """Each {key: type or tuple of types} present in payload has that type (bool is not an int)."""
    for key, kind in types.items():
        if key not in payload:
            raise ValueError(f"{path}: no {key!r}")
        v = payload[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(v, bool) and bool not in kinds or not isinstance(v, kinds):
            names = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
            raise ValueError(f"{path}: {key} is {v!r}; expected {names}")


_MISSING = object()


def mismatches(payload: dict, expect: dict, defaults: dict | None = None) -> list[str]:
    """'key have (asked for now: want)' for each key of `expect` that the payload does not match;
    defaults: what a missing key means (e.g. result_format 1 for files made before it was recorded)."""
    out = []
    for key, want in expect.items():
        have = payload.get(key, (defaults or {}).get(key, _MISSING))
        if have is _MISSING:
            out.append(f"no {key} (asked for now: {want!r})")
        elif have != want:
            out.append(f"{key} {have!r} (asked for now: {want!r})")
    return out


def checkpoint_sha256(data: bytes) -> str:
    """The SHA-256 of a checkpoint file's bytes (hex): what a result made from it records, so a
    result is never taken for one of another network (a retrained one under the same name)."""
    return hashlib.sha256(data).hexdigest()


def made_from_another_checkpoint(payload: dict, checkpoint) -> list[str]:
    """['checkpoint_sha256 ... (the checkpoint now: ...)'] when a result records the SHA-256 of the
    checkpoint it was made from and the file `checkpoint` now holds other bytes (the network was
    trained again); [] when they agree, the checkpoint is not there, or the result is older than
    the record (every shipped result has it, tests/test_reproduction.py)."""
    made_from = payload.get("checkpoint_sha256")
    if made_from is None or not Path(checkpoint).exists():
        return []
    now = checkpoint_sha256(Path(checkpoint).read_bytes())
    return [] if made_from == now else [f"checkpoint_sha256 {made_from[:12]}... (the checkpoint now: {now[:12]}...)"]


class StaleResults(ValueError):
    """Finished results in the output folder were made with other settings than asked for now."""


def refuse_stale(stale: list[str], folder) -> None:
    """Raise StaleResults naming (up to three of) `stale`, the finished files in `folder` whose
    settings differ from those asked for now; nothing when the list is empty."""
    if stale:
        more = f"; and {len(stale) - 3} more" if len(stale) > 3 else ""
        raise StaleResults(
            f"{len(stale)} finished file(s) in {folder} were made with other settings than asked for now "
            f"(use another --out, or remove them to recompute): {'; '.join(stale[:3])}{more}"
        )


def finished(path, expect: dict, check=check_cells, checkpoint=None, again: str = "making it again") -> bool:
    """Whether a resumed run may keep the result at `path`: True if it holds a valid result made
    with `expect` (and, given `checkpoint`, from that checkpoint file as it is now); False if it is
    missing, or does not parse or pass check(payload, path) (printed with `again`: it holds nothing
    worth keeping). A valid result made otherwise is finished work: ValueError naming the file
    and the mismatch."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        payload = read_json(path)
        check(payload, path)
    except (OSError, ValueError) as e:
        print(f"{e}: {again}", flush=True)
        return False
    stale = mismatches(payload, expect)
    if checkpoint is not None:
        stale += made_from_another_checkpoint(payload, checkpoint)
    if stale:
        raise ValueError(
            f"{path}: made with other settings ({', '.join(stale)}); move it away or choose another folder"
        )
    return True


# --- checkpoints --------------------------------------------------------------------------------

METADATA_TYPES = {
    "setup": str,
    "block": str,
    "interactions": list,
    "seed": int,
    "optimiser": str,
    "optimiser_settings": dict,
    "iterations": int,
    "final_error": (int, float),
    "version": str,
    "command": str,
    "model_config": dict,
}
CONFIG_TYPES = {
    "model": str,
    "setup": str,
    "n_vi": (int, type(None)),
    "n_h": int,
    "n_vr": int,
    "n_pb": int,
    "n_mo": (int, type(None)),
    "init_range": (int, float),
    "vi_bias": bool,
    "h_bias": bool,
    "vr_bias": bool,
    "f_sc": str,
    "pb_transfer": str,
}  # the readings: recorded only where not the default


def check_checkpoint(path, contents: dict) -> None:
    """The contents of a checkpoint file (after its format marker and keys were checked): typed
    metadata and model_config, finite real floating-point tensors, concept vectors one per label.
    Shapes against the setup are checked by the loader."""
    import torch

    meta = contents["metadata"]
    check_fields(meta, f"{path}: metadata", METADATA_TYPES)
    if "model" in meta:
        check_fields(meta, f"{path}: metadata", {"model": str})
    if not all(isinstance(x, str) for x in meta["interactions"]):
        raise ValueError(f"{path}: metadata interactions must be a list of labels (strings)")
    if meta["seed"] < 0 or meta["iterations"] < 0:
        raise ValueError(f"{path}: metadata seed and iterations must not be negative")
    if not math.isfinite(meta["final_error"]):
        raise ValueError(f"{path}: metadata final_error is {meta['final_error']!r}")
    cfg = meta["model_config"]
    check_fields(cfg, f"{path}: metadata model_config", {k: t for k, t in CONFIG_TYPES.items() if k in cfg})
    for k in ("n_vi", "n_h", "n_vr", "n_pb", "n_mo"):
        if isinstance(cfg.get(k), int) and cfg[k] < 1:
            raise ValueError(f"{path}: metadata model_config {k} is {cfg[k]}; expected a positive integer")

    def tensor(name, t):
        if not isinstance(t, torch.Tensor):
            raise ValueError(f"{path}: {name} is a {type(t).__name__}, not a tensor")
        if t.is_complex() or not t.is_floating_point():
            raise ValueError(f"{path}: {name} has dtype {t.dtype}; expected real floating point")
        if not bool(torch.isfinite(t).all()):
            raise ValueError(f"{path}: {name} holds {int((~torch.isfinite(t)).sum())} non-finite values (NaN or inf)")

    weights = contents["weights"]
    if not isinstance(weights, dict):
        raise ValueError(f"{path}: weights is not a dict")
    for name, t in weights.items():
        tensor(f"weight {name!r}", t)
    u = contents["concept_vectors"]
    tensor("concept_vectors", u)
    if u.dim() != 2:
        raise ValueError(f"{path}: concept_vectors should be 2-D (one row per concept), got shape {tuple(u.shape)}")
    labels = meta["interactions"]
    if labels and len(labels) != u.shape[0]:
        raise ValueError(f"{path}: concept_vectors has {u.shape[0]} rows for {len(labels)} interaction labels")
    from .interactions import ALL_INTERACTIONS

    unknown = sorted(set(labels) - {it.label for it in ALL_INTERACTIONS})
    if unknown:
        raise ValueError(f"{path}: metadata interactions has unknown labels {', '.join(unknown[:3])}")
    if len(set(labels)) != len(labels):
        raise ValueError(f"{path}: metadata interactions repeat a label")
    if not isinstance(contents["curve"], dict):
        raise ValueError(f"{path}: curve is not a dict")


def check_trained_block(meta: dict, rows: int, where) -> str:
    """The block a checkpoint's network was trained on (its metadata's "block"), after checking
    that it is a block of the kit and that the checkpoint's `rows` concept vectors (and their
    labels, where recorded) are that block's trained interactions: called before any evaluation,
    so that a relabelled file is refused before the work, not after it. ValueError naming `where`."""
    from .interactions import VALID_BLOCKS, block

    name = meta.get("block")
    if name not in VALID_BLOCKS:
        raise ValueError(f"{where}: metadata block {name!r} is not a block of the kit ({', '.join(VALID_BLOCKS)})")
    labels = [it.label for it in block(name)]
    if rows != len(labels):
        raise ValueError(
            f"{where}: block {name!r} trains {len(labels)} interactions, "
            f"but the checkpoint holds {rows} concept vector(s)"
        )
    recorded = meta.get("interactions") or []
    if recorded and sorted(recorded) != sorted(labels):
        raise ValueError(f"{where}: metadata interactions are not the trained interactions of block {name!r}")
    return name


# --- recorded commands ------------------------------------------------------------------------------


def command_line(*words) -> str:
    """`python -m snnpb <words>` as a file records it: one string a shell reads back into the same
    words (shlex.join: a path with spaces is quoted)."""
    return shlex.join(["python", "-m", "snnpb", *(str(w) for w in words)])


# --- seeds ------------------------------------------------------------------------------------------


def check_seed(seed, option: str = "--seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ValueError(f"{option} {seed!r}: a seed is an integer from 0 to {SEED_MAX}")
    return seed
