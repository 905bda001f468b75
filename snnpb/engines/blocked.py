"""The blocked engine of Algorithm 1: E and its exact gradients, Eq. (7)-(12), by a hand-written
backward pass over blocks of C samples of one concept (`BlockedGradients`, numpy and torch calls).

`BlockLayout` (the blocks, the sums over them) is shared with the fused engine (`fused`) and the
NNPB baseline (`baselines.engines`). The block is the unit of summation and C comes from the data
alone (`choose_block_size`), so results do not depend on the machine's timings; the blocks one call
handles (`calibrated_blocks_per_pass`, timed once per machine and cached in `cache_folder()`) and
the threads change no bit on one machine (tests/test_engine.py). The plain autograd version
(`learning.autograd_error_and_gradients`) is the reference it is tested against.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch

from ..model import ModelConfig, absent_bias_entries
from ..native import cache_folder  # noqa: F401  (the calibrations are kept there too)

CALIBRATION_FORMAT = 2  # version of the calibration cache file; another version is recalibrated (1: chosen by median time, which a busy machine could mislead)
CANDIDATE_BLOCKS_PER_PASS = (1, 2, 3, 4, 6, 8, 12, 16)  # what the calibration times
DEFAULT_BLOCKS_PER_PASS = 4  # when calibration is switched off (SNNPB_ENGINE_CALIBRATION=off)
WEIGHT_ORDER = ("w_h_vi", "w_vr_h", "w_sc_pb")  # the order of the weights an engine takes and returns
_calibrations: dict[str, int] = {}  # this process's choices, by key (also when the cache cannot be written)


def choose_block_size(counts: np.ndarray, lo: int = 768, hi: int = 1664, step: int = 32) -> int:
    """Samples per block, from the samples per concept alone: the size in [lo, hi] that pads least
    (ties: the larger); when every concept fits in one block of at most `lo`, that block (rounded
    up to a multiple of `step`). The block is the unit of summation, so this must not depend on
    the machine: it is what makes two machines' runs comparable and one machine's runs equal."""
    if counts.max() <= lo:
        return int(-(-counts.max() // step) * step)
    best, best_pad = hi, None
    for c in range(hi, lo - 1, -step):
        padded = int((-(-counts // c) * c).sum())
        if best_pad is None or padded < best_pad:
            best, best_pad = c, padded
    return best


class BlockLayout:
    """The training data cut into blocks of C samples of one concept, and what an engine does with
    the per-block partial results (`error_and_gradients`); the engines differ only in
    `_run_workers`, the forward and backward pass over the blocks (`BlockedGradients` here with
    numpy and torch calls, `fused.FusedGradients` with one compiled loop).

    Layout (built once): samples are grouped by concept (any input order is accepted) and cut into
    blocks of C samples of a single concept, feature-major:

        x    (P, 1+N_VI, C)   [1; VI] per block (row 0 = bias unit; 0 in padding columns)
        t    (P, N_MO, C)     MO_hat
        mask (P, 1, C)        1 for a sample, 0 for padding (the last block of a concept)
        concept (P,)          concept index of each block

    so the second-order layer (Eq. 8) of a block is one small product sC_i @ [1; VR] and
    dE/dsC_i is a sum over blocks. Every block writes its own partial gradient and
    squared-residual sum, and these are added in block order, so however an engine shares the
    blocks out among its `threads`, no bit of the results changes.
    """

    def __init__(
        self,
        vi,
        mo_target,
        concept_index,
        n_concepts: int,
        config: ModelConfig,
        dtype=np.float32,
        threads: int = 0,
        block_size: int = 0,
    ):
        vi = np.asarray(vi, dtype=dtype)
        mo_target = np.asarray(mo_target, dtype=dtype)
        concept_index = np.asarray(concept_index, dtype=np.int64)
        self.config, self.dtype, self.n_concepts = config, np.dtype(dtype), int(n_concepts)
        self.n_samples = vi.shape[0]
        order = np.argsort(concept_index, kind="stable")  # group by concept, keep order within
        counts = np.bincount(concept_index, minlength=n_concepts)
        c = int(block_size) or choose_block_size(counts[counts > 0])
        blocks = []  # (concept, sample indices)
        start = 0
        for i, n in enumerate(counts):
            idx = order[start : start + n]
            start += n
            blocks += [(i, idx[a : a + c]) for a in range(0, n, c)]
        p = len(blocks)
        self.block_size, self.n_blocks = c, p
        self.padded_samples = p * c
        self.x = np.zeros((p, 1 + config.n_vi, c), dtype)  # (P, 1+N_VI, C)
        self.t = np.zeros((p, config.n_mo, c), dtype)  # (P, N_MO, C)
        self.mask = np.zeros((p, 1, c), dtype)  # (P, 1, C)
        self.concept = np.empty(p, np.int64)  # (P,)
        self.padded = np.zeros(p, bool)  # (P,) blocks with padding columns
        for k, (i, idx) in enumerate(blocks):
            n = len(idx)
            self.x[k, 0, :n] = 1.0
            self.x[k, 1:, :n] = vi[idx].T
            self.t[k, :, :n] = mo_target[idx].T
            self.mask[k, 0, :n] = 1.0
            self.concept[k] = i
            self.padded[k] = n < c
        self._present = np.unique(self.concept)  # concepts with samples (blocks are sorted by concept)
        self._first_block = np.searchsorted(self.concept, self._present)  # first block of each
        # per-block partial results, summed in block order after each iteration
        self.g_h_vi = np.empty((p, config.n_h, 1 + config.n_vi), dtype)  # (P, N_H, 1+N_VI)
        self.g_vr_h = np.empty((p, config.n_vr, 1 + config.n_h), dtype)  # (P, N_VR, 1+N_H)
        self.g_sc = np.empty((p, config.n_mo, 1 + config.n_vr), dtype)  # (P, N_MO, 1+N_VR)
        self.e_blocks = np.zeros((p, 1, 1), dtype)  # (P, 1, 1) sum of squared residuals of each block
        self.sc_blocks = np.zeros((p, config.n_mo, 1 + config.n_vr), dtype)  # sC of each block's concept
        self.sc_t_blocks = np.zeros((p, config.n_vr, config.n_mo), dtype)  # its VR part, transposed
        n_threads = int(threads) or min(2, os.cpu_count() or 1)
        self.threads = max(1, min(n_threads, p))

    @property
    def flops_per_iteration(self) -> int:
        """Floating-point operations of the matrix products of one iteration (2 per multiply-add),
        padding included: the work a SGEMM roofline is measured against."""
        cfg = self.config
        forward = cfg.n_h * (1 + cfg.n_vi) + cfg.n_vr * (1 + cfg.n_h) + cfg.n_mo * (1 + cfg.n_vr)
        backward = forward + cfg.n_vr * cfg.n_mo + cfg.n_h * cfg.n_vr  # three gradient products, two back-propagations
        return 2 * self.padded_samples * (forward + backward)

    def close(self):
        """Let go of what the engine holds besides its arrays (the blocked engine's thread pool)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _run_workers(self, args):
        """The engine's forward and backward pass over every block, writing the partial arrays."""
        raise NotImplementedError

    def _block_sums(self):
        """The partials of the last pass added over the blocks: dE/dw_H<-VI (N_H, 1+N_VI), dE/dw_VR<-H
        (N_VR, 1+N_H) and, over each concept's blocks, dE/dsC (n_c, N_MO, 1+N_VR); all without the factor 2 scale."""
        g_sc = np.zeros((self.n_concepts, self.config.n_mo, 1 + self.config.n_vr), self.dtype)
        g_sc[self._present] = np.add.reduceat(self.g_sc, self._first_block, axis=0)  # sum each concept's blocks
        return self.g_h_vi.sum(0), self.g_vr_h.sum(0), g_sc

    def squared_residuals(self) -> float:
        """Sum of squared residuals of the last pass over the blocks, added in block order."""
        return float(self.e_blocks.astype(np.float64).sum())

    def error_and_gradients(self, w_h_vi, w_vr_h, w_sc_pb, u, scale: float):
        """E * scale and its gradients (dE/dw_h_vi, dE/dw_vr_h, dE/dw_sc_pb, dE/dU), numpy arrays.

        The pb-net, Eq. (9), runs here, outside the per-sample pass, which sees only sC: a tanh
        f_sC or PB transfer (ModelConfig.f_sc, pb_transfer) enters by the chain rule around the
        pass's dE/dsC. An absent bias unit (ModelConfig.vi_bias, h_bias, vr_bias) is its weight
        entries held at 0 (`model.absent_bias_entries`): they come in as 0 (`init_weights`), their
        gradient goes out as 0, so the update rule never moves them; each of their products is an
        exact 0, so E and every other gradient are those of the network without the unit (up to the
        order in which the pass adds exact zeros, which changes no sum)."""
        cfg = self.config
        pb = np.tanh(u) if cfg.pb_transfer == "tanh" else u  # (n_c, N_PB)  what the pb-net sees of u_i
        pbb = np.concatenate([np.ones((u.shape[0], 1), self.dtype), pb], axis=1)  # (n_c, 1+N_PB)  [1, u_i]
        sc = (pbb @ w_sc_pb.T).reshape(-1, cfg.n_mo, 1 + cfg.n_vr)  # (n_c, N_MO, 1+N_VR)  Eq. (9)
        if cfg.f_sc == "tanh":
            sc = np.tanh(sc)  # f_sC, Eq. (9)
        np.take(
            sc.astype(self.dtype, copy=False), self.concept, axis=0, out=self.sc_blocks
        )  # (P, N_MO, 1+N_VR)  sC of each block's concept
        self.sc_t_blocks[...] = self.sc_blocks[:, :, 1:].transpose(0, 2, 1)  # (P, N_VR, N_MO)
        w_vr_h_t = np.ascontiguousarray(w_vr_h[:, 1:].T)  # (N_H, N_VR), bias column dropped
        args = (w_h_vi, w_vr_h, w_vr_h_t)
        with np.errstate(all="ignore"):  # overflow shows up as a non-finite E, checked by the caller
            self._run_workers(args)
            two_s = 2.0 * scale  # d(scale * r^2)/dr = 2 scale r: applied once to the block sums
            sum_h_vi, sum_vr_h, sum_sc = self._block_sums()
            g_h_vi = two_s * sum_h_vi  # (N_H, 1+N_VI)
            g_vr_h = two_s * sum_vr_h  # (N_VR, 1+N_H)
            g_sc = two_s * sum_sc.reshape(self.n_concepts, -1)  # (n_c, N_MO*(1+N_VR))  dE/dsC_i
            if cfg.f_sc == "tanh":
                g_sc = g_sc * (1.0 - sc.reshape(self.n_concepts, -1) ** 2)  # dE/d(w_sC<-PB [1, u_i]): tanh' = 1 - sC^2
            g_sc_pb = g_sc.T @ pbb  # (N_MO*(1+N_VR), 1+N_PB)   through Eq. (9)
            g_u = g_sc @ w_sc_pb[:, 1:]  # (n_c, N_PB)                  dE/du_i
            if cfg.pb_transfer == "tanh":
                g_u = g_u * (1.0 - pb**2)  # d tanh(u)/du = 1 - tanh(u)^2
            e = scale * self.squared_residuals()
        grads = [g_h_vi.astype(self.dtype), g_vr_h.astype(self.dtype), g_sc_pb.astype(self.dtype)]
        for name, index in absent_bias_entries(cfg).items():
            grads[WEIGHT_ORDER.index(name)][index] = 0.0  # an absent bias unit's entries stay at 0
        return e, tuple(grads), g_u.astype(self.dtype)


class BlockedGradients(BlockLayout):
    """E and its exact gradients, Eq. (7)-(12), by a hand-written backward pass over blocks.

    The layout is `BlockLayout`'s. Every product is a batched numpy matmul (one BLAS call per
    block: thin products that BLAS's small-matrix kernels handle without packing), tanh is numpy's
    (SIMD) and tanh' is torch's fused tanh_backward. The blocks are shared out among `threads`
    worker threads (numpy and torch release the GIL inside each call), each with its own scratch
    buffers for `blocks_per_pass` blocks at a time (0: calibrated, `calibrated_blocks_per_pass`).

    Results do not depend on the threads or the blocks per pass: every block writes its own
    partial gradient and its own squared-residual sum, and these are added in block order.

    Its speed, measured: book/choices.md, The two training engines.
    """

    def __init__(
        self,
        vi,
        mo_target,
        concept_index,
        n_concepts: int,
        config: ModelConfig,
        dtype=np.float32,
        threads: int = 0,
        block_size: int = 0,
        blocks_per_pass: int = 0,
    ):
        super().__init__(vi, mo_target, concept_index, n_concepts, config, dtype, threads, block_size)
        p = self.n_blocks
        self._cuts = np.linspace(0, p, self.threads + 1).round().astype(int)  # each thread's contiguous run of blocks
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self._workers = []
        if int(blocks_per_pass) < 0:
            raise ValueError(f"blocks_per_pass must be >= 0 (0: calibrated), got {blocks_per_pass}")
        self.blocks_per_pass = int(blocks_per_pass) or calibrated_blocks_per_pass(self)
        self._use(self.blocks_per_pass)

    # -- set-up -------------------------------------------------------------------------------

    def _use(self, blocks_per_pass: int):
        """Worker scratch and views for `blocks_per_pass` blocks per numpy call."""
        self._workers = [_Worker(self, a, b, blocks_per_pass) for a, b in zip(self._cuts[:-1], self._cuts[1:]) if b > a]
        self.blocks_per_pass = int(blocks_per_pass)

    @property
    def blocks_per_thread(self) -> int:
        return int(max(np.diff(self._cuts)))

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # -- one iteration ----------------------------------------------------------------------------

    def _run_workers(self, args):
        """Every worker's forward and backward pass over its blocks: the first in this thread, the
        others in the pool."""
        if self._pool is None or len(self._workers) == 1:
            for w in self._workers:
                w.run(*args)
            return
        futures = [self._pool.submit(w.run, *args) for w in self._workers[1:]]
        self._workers[0].run(*args)
        for f in futures:
            f.result()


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
        self.passes = []
        for a, b in zip(cuts[:-1], cuts[1:]):
            n = b - a
            v = dict(
                x=lay.x[a:b],
                t=lay.t[a:b],  # (n, 1+N_VI, C), (n, N_MO, C)
                hb=hb[:n],
                vrb=vrb[:n],
                h=hb[:n, 1:],
                vr=vrb[:n, 1:],  # h, vr: views below the bias row
                r=r[:n],
                d_vr=d_vr[:n],
                d_h=d_h[:n],
                r_row=r[:n].reshape(n, 1, -1),
                r_col=r[:n].reshape(n, -1, 1),  # each block's residuals as a row / a column
                sc=lay.sc_blocks[a:b],
                sc_t=lay.sc_t_blocks[a:b],  # this pass's sC, refreshed per iteration
                e=lay.e_blocks[a:b],  # its blocks' squared-residual sums
                g_sc=lay.g_sc[a:b],
                g_vr_h=lay.g_vr_h[a:b],
                g_h_vi=lay.g_h_vi[a:b],  # its partial gradients
                # blocks with padding columns: (residual view, mask) each, the rest need no mask (r * 1 = r)
                pad=[(r[j - a], lay.mask[j]) for j in range(a, b) if lay.padded[j]],
            )
            # torch views of the same memory, for torch's fused tanh backward g * (1 - y^2)
            v.update(
                t_h=torch.from_numpy(v["h"]),
                t_vr=torch.from_numpy(v["vr"]),
                t_d_h=torch.from_numpy(v["d_h"]),
                t_d_vr=torch.from_numpy(v["d_vr"]),
            )
            self.passes.append(v)

    def run(self, w_h_vi, w_vr_h, w_vr_h_t):
        """Forward Eq. (7)-(8) and backward for every block of this worker. Gradients are written
        per block, up to the factor 2*scale, into the layout's partial arrays."""
        tanh_backward = torch.ops.aten.tanh_backward.grad_input  # grad_input = grad * (1 - y^2)
        for v in self.passes:
            h, vr, hb, vrb, r, d_vr, d_h = v["h"], v["vr"], v["hb"], v["vrb"], v["r"], v["d_vr"], v["d_h"]
            # forward
            np.matmul(w_h_vi, v["x"], out=h)  # (k, N_H, C)     w_H<-VI [1; VI]
            np.tanh(h, out=h)  # H, Eq. (7)
            np.matmul(w_vr_h, hb, out=vr)  # (k, N_VR, C)    w_VR<-H [1; H]
            np.tanh(vr, out=vr)  # VR, Eq. (7)
            np.matmul(v["sc"], vrb, out=r)  # (k, N_MO, C)    MO = sC [1; VR], Eq. (8)
            np.subtract(r, v["t"], out=r)  # MO - MO_hat, Eq. (12)
            for rj, mj in v["pad"]:
                np.multiply(rj, mj, out=rj)  # padding columns contribute nothing
            np.matmul(v["r_row"], v["r_col"], out=v["e"])  # (k, 1, 1)  sum of squared residuals of each block
            # backward (dE/dMO = 2 scale r; the factor is applied to the sums)
            np.matmul(r, vrb.transpose(0, 2, 1), out=v["g_sc"])  # (k, N_MO, 1+N_VR)  r [1; VR]^T
            np.matmul(v["sc_t"], r, out=d_vr)  # (k, N_VR, C)     sC[:, 1:]^T r
            tanh_backward(v["t_d_vr"], v["t_vr"], grad_input=v["t_d_vr"])  # d_vr *= 1 - VR^2
            np.matmul(d_vr, hb.transpose(0, 2, 1), out=v["g_vr_h"])  # (k, N_VR, 1+N_H)
            np.matmul(w_vr_h_t, d_vr, out=d_h)  # (k, N_H, C)      w_VR<-H[:, 1:]^T d_vr
            tanh_backward(v["t_d_h"], v["t_h"], grad_input=v["t_d_h"])  # d_h *= 1 - H^2
            np.matmul(d_h, v["x"].transpose(0, 2, 1), out=v["g_h_vi"])  # (k, N_H, 1+N_VI)


# ---------------------------------------------------------------------------------------------
# Calibration: blocks per numpy call, timed once per machine and kind of engine, cached
# ---------------------------------------------------------------------------------------------


def calibration_file() -> Path | None:
    """Where the calibrations are cached: engine-calibration.json in `cache_folder()`."""
    folder = cache_folder()
    return None if folder is None else folder / "engine-calibration.json"


@functools.lru_cache(maxsize=None)
def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@functools.lru_cache(maxsize=None)
def _blas_name() -> str:
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{blas.get('name')} {blas.get('version')}"
    except Exception:  # noqa: BLE001 - older numpy: the version is enough
        return "?"


def calibration_key(engine: BlockedGradients) -> str:
    """What the best blocks per call depends on: the machine and its libraries, the threads, the
    block size, the layer sizes, the float type and how many blocks each thread has."""
    cfg = engine.config
    return "|".join(
        [
            _cpu_name(),
            f"cpus={os.cpu_count()}",
            f"numpy={np.__version__}",
            _blas_name(),
            f"torch={torch.__version__}",
            f"threads={engine.threads}",
            f"C={engine.block_size}",
            f"sizes={1 + cfg.n_vi},{cfg.n_h},{cfg.n_vr},{cfg.n_mo}",
            f"dtype={engine.dtype.name}",
            f"blocks_per_thread={engine.blocks_per_thread}",
        ]
    )


def _candidates(engine: BlockedGradients) -> list[int]:
    most = engine.blocks_per_thread
    return sorted({min(k, most) for k in CANDIDATE_BLOCKS_PER_PASS})


def read_calibrations(path: Path | None) -> dict:
    """The cached choices {key: {"blocks_per_pass": k, ...}}; {} when the file is missing,
    unreadable, corrupt or of another format (it is then recalibrated and rewritten)."""
    if path is None:
        return {}
    try:
        payload = json.loads(Path(path).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    if not isinstance(payload, dict) or payload.get("format") != CALIBRATION_FORMAT:
        return {}
    entries = payload.get("engines")
    return {k: v for k, v in entries.items() if isinstance(v, dict)} if isinstance(entries, dict) else {}


def _write_calibration(path: Path | None, key: str, entry: dict) -> None:
    """Add one choice to the cache file (atomically); a cache that cannot be written is skipped."""
    if path is None:
        return
    from ..atomic import write_json

    try:
        entries = read_calibrations(path)
        entries[key] = entry
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, {"format": CALIBRATION_FORMAT, "engines": entries})
    except OSError:
        pass


def calibrated_blocks_per_pass(engine: BlockedGradients) -> int:
    """Blocks per numpy call for this engine: from this process's earlier choice, else the cache
    file, else a short calibration (`calibrate`), then cached. SNNPB_ENGINE_CALIBRATION=off uses
    DEFAULT_BLOCKS_PER_PASS without timing anything."""
    candidates = _candidates(engine)
    if len(candidates) == 1:
        return candidates[0]
    if os.environ.get("SNNPB_ENGINE_CALIBRATION", "").lower() in ("off", "0", "no", "false"):
        return min(DEFAULT_BLOCKS_PER_PASS, candidates[-1])
    key = calibration_key(engine)
    if key in _calibrations:
        return _calibrations[key]
    path = calibration_file()
    cached = read_calibrations(path).get(key, {}).get("blocks_per_pass")
    if isinstance(cached, int) and not isinstance(cached, bool) and cached in candidates:
        _calibrations[key] = cached
        return cached
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    choice, timings = calibrate(engine, candidates)
    _calibrations[key] = choice
    _write_calibration(
        path,
        key,
        {
            "blocks_per_pass": choice,
            "min_ms": timings,
            "load_average": load,
            "calibrated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
    )
    return choice


def calibrate(engine: BlockedGradients, candidates: list[int], rounds: int = 7, budget_s: float = 3.0):
    """Time the worker passes of `engine` (on its own data, at fixed synthetic weights) for every
    candidate number of blocks per call, interleaved over `rounds` rounds (fewer when a pass is
    slow: about `budget_s` seconds in all); returns the fastest candidate by its fastest round and
    {candidate: fastest ms}. Other work on the machine only ever adds time, so the fastest round is
    the steadiest estimate of a candidate's own speed (a median let one busy calibration pick a
    choice 1.5x slower than the best). A candidate whose per-block results (partial gradients,
    squared residuals) differ in any bit from those of one block per call is never chosen."""
    from ..threads import single_threaded_libraries

    cfg, dt = engine.config, engine.dtype
    rng = np.random.default_rng(0)
    w_h_vi, w_vr_h = [
        (rng.standard_normal(s) / np.sqrt(s[1])).astype(dt) for s in ((cfg.n_h, 1 + cfg.n_vi), (cfg.n_vr, 1 + cfg.n_h))
    ]
    engine.sc_blocks[...] = rng.standard_normal(engine.sc_blocks.shape[1:]).astype(
        dt
    )  # every iteration refreshes these
    engine.sc_t_blocks[...] = engine.sc_blocks[:, :, 1:].transpose(0, 2, 1)
    args = (w_h_vi, w_vr_h, np.ascontiguousarray(w_vr_h[:, 1:].T))
    order = [1] + [k for k in candidates if k != 1]
    times: dict[int, list[float]] = {k: [] for k in order}
    reference, ok = None, set()

    def timed(k):
        engine._use(k)
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):
            engine._run_workers(args)
        times[k].append(time.perf_counter() - t0)

    with single_threaded_libraries():
        for k in order:  # once each: warm-up and the bit check
            timed(k)
            result = b"".join(a.tobytes() for a in (engine.g_h_vi, engine.g_vr_h, engine.g_sc, engine.e_blocks))
            reference = result if reference is None else reference
            if result == reference:
                ok.add(k)
        slowest = max(t[0] for t in times.values())
        rounds = max(1, min(rounds, int(budget_s / max(1e-6, slowest * len(order)))))
        for _ in range(rounds):
            for k in order:
                if k in ok:
                    timed(k)
    fastest = {
        k: float(np.min(times[k][1:] or times[k])) * 1e3 for k in order if k in ok
    }  # the first run of each is its warm-up
    return min(fastest, key=fastest.get), {str(k): round(v, 3) for k, v in fastest.items()}
