"""The fused engine of Algorithm 1: E and its exact gradients, Eq. (7)-(12), from one compiled C
loop per block (`fused_pass.c`) instead of a dozen numpy calls (`snnpb.engine.BlockedGradients`).

Chosen with `TrainConfig(engine="fused")` or `python -m snnpb train --engine fused`, and by the
command line's default, `--engine auto`, wherever it can be built (`learning.resolve_engine`);
`TrainConfig`'s default stays "blocked", the engine every shipped network was trained with.

Why it exists: on these thin layers (27 -> 20 -> 12 -> 2) the library calls of the blocked engine
spend about twice the time of a large SGEMM of the same FLOPs in their matrix products alone
(benchmarks/profile_engine.py); the fused loop keeps each chunk of 64 samples in the first-level
cache, applies tanh, tanh' and the mask while the products are in registers, and leaves out the
products of inputs that are 0 in a whole vector of samples. The retina of an empty sector is 0: on
Block 4's training data the first layer sums over 9.7 of the 28 rows of [1; VI] in a vector of 16
samples (AVX-512) on average, and for 62% of the vectors the gradient of w_H<-VI needs only the
first 16 of its 28 lanes (`sparse_order` sorts the rows and the samples for this). Nothing left out
changes a sum: each would add an exact zero. On the 2-core AVX-512 Xeon it was written on, one
iteration on Block 4's data takes 1.4-1.8x the time of a large SGEMM of the dense FLOPs (every
product, left out or not), where the blocked engine takes 4-5x (benchmarks/bench_train.py prints
both; that machine's timings scatter by 10-30% from one minute to the next). What is left: tanh (13
vector operations each, now the largest part), the in-register transposes and unused vector lanes,
the waiting of two threads for each other, and the data (12 MB a pass), which do not stay in the
cache.

Threads: the calling thread and workers that the library starts itself (POSIX threads, alive as
long as the process, asleep between passes and started afresh in a forked child). Python's
thread pool cost more per pass: a future, and a wake-up through the interpreter lock each way.

What the results depend on:
- The blocks are `engine.BlockLayout`'s (C samples of one concept, C from the data alone), over
  the samples in `sparse_order`'s order (also from the data alone), and within a block the order
  of every sum is fixed by the C source (see its header), never by the threads: one seed gives
  the same checkpoint on one machine whatever `threads` is (tests/test_fused.py). The pass also
  adds the blocks' partial gradients up, each sum in block order.
- The summation order differs from the blocked engine's, and tanh is a rational approximation of
  float precision, so the two engines agree to float32 rounding per iteration (tested against
  autograd), not bit for bit; over 30,000 iterations the trained weights drift apart as much as
  a retraining on another CPU does (book/choices.md, Learning, "Training engines").

Building: the first use on a machine compiles `fused_pass.c` for the network's layer sizes with
the system C compiler ($CC, else cc, gcc or clang) and `-O3 -march=native`,
and caches the library in `engine.cache_folder()`/fused, keyed by the source, the sizes, the
compiler and the CPU; libraries built more than KEEP_DAYS (90) days ago are deleted when another is
compiled. Without a compiler the engine raises `FusedUnavailable` saying so; asked for by name
it never falls back to another engine, since that would change the results ("auto" does, and
says so). Tested with GCC 11 (Colab's), GCC 12 and Clang 22 on x86-64 (AVX-512, AVX2 and SSE2
builds; all three compilers gave the same bits); Clang also compiles it without a warning for
64-bit ARM (Linux and macOS) and x86-64 macOS, which were not run.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from .engine import BlockLayout, _cpu_name, cache_folder
from .model import ModelConfig

SOURCE = Path(__file__).with_name("fused_pass.c")
BLOCK_MULTIPLE = 16  # the block size must be a multiple of the vector width L of fused_pass.c (4, 8 or 16)
FLAGS = ("-O3", "-ffp-contract=fast", "-shared", "-fPIC", "-pthread")  # always
NATIVE = ("-march=native",)  # the machine's vector instructions; dropped if the compiler refuses it
TARGETS = {"native": NATIVE, "avx2": ("-march=haswell",), "sse2": ("-march=x86-64",)}  # instruction sets by name (x86-64): the tests and benchmarks also build older ones
COMPILERS = ("cc", "gcc", "clang")  # tried in this order when $CC is not set
KEEP_DAYS = 90  # compiled libraries older than this are deleted when another is compiled (one still in use is compiled again: seconds)


class FusedUnavailable(OSError):
    """The fused engine cannot be built on this machine (no C compiler, or it failed)."""


def find_compiler() -> list[str]:
    """The C compiler to build with, as a command: $CC (which may carry options, e.g. "gcc -m64"),
    else the first of cc, gcc, clang on the PATH."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        return shlex.split(cc)
    for name in COMPILERS:
        path = shutil.which(name)
        if path:
            return [path]
    raise FusedUnavailable("the fused engine needs a C compiler (cc, gcc or clang; or set $CC), and none was found: "
                           "install one (Debian/Ubuntu: apt install gcc; macOS: xcode-select --install) "
                           "or train with engine='blocked'")


def _sizes(config: ModelConfig) -> tuple[int, int, int, int]:
    """(NX, NH, NVR, NMO) of fused_pass.c for these layer sizes."""
    return 1 + config.n_vi, config.n_h, config.n_vr, config.n_mo


def _compiler_version(cc: list[str]) -> str:
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as e:
        raise FusedUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None
    text = out.stdout or out.stderr
    return text.splitlines()[0] if text else shlex.join(cc)


def _library_folder() -> Path:
    folder = cache_folder()
    if folder is not None:
        try:
            (folder / "fused").mkdir(parents=True, exist_ok=True)
            return folder / "fused"
        except OSError:
            pass
    folder = Path(tempfile.gettempdir()) / f"snnpb-fused-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _compile(cc: list[str], flags: tuple[str, ...], defines: list[str], target: Path) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([*cc, *flags, *defines, str(SOURCE), "-o", str(target)], capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.SubprocessError) as e:
        raise FusedUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None


def prune_libraries(folder: Path, keep_days: float = KEEP_DAYS) -> list[Path]:
    """Delete the compiled libraries in `folder` built more than keep_days ago (each change of
    the source, the compiler or the CPU adds one, of some 30 KB), and the leftovers of compilations
    that were stopped, more than a day old. Returns what was deleted. A library that a running
    process has loaded stays usable there (it is mapped); the next process compiles it again."""
    now, gone = time.time(), []
    for pattern, days in (("snnpb-fused-*.so", keep_days), (".snnpb-fused-*.tmp", 1)):
        for path in folder.glob(pattern):
            try:
                if now - path.stat().st_mtime > days * 86400:
                    path.unlink()
                    gone.append(path)
            except OSError:  # taken by another process meanwhile, or not ours to delete
                pass
    return gone


def build_library(sizes: tuple[int, int, int, int], target_flags: tuple[str, ...] = NATIVE) -> Path:
    """The compiled fused pass for these sizes: from the cache, else compiled now (written
    atomically, so two processes building at once both end with a whole library).
    target_flags: the instruction set to compile for (default this machine's; the tests also
    build older ones, `TARGETS`, or () for the compiler's baseline)."""
    cc = find_compiler()
    source = SOURCE.read_bytes()
    key = hashlib.sha256(b"\0".join([source, repr((sizes, FLAGS, target_flags, cc)).encode(), _compiler_version(cc).encode(),
                                     _cpu_name().encode()])).hexdigest()[:16]
    folder = _library_folder()
    target = folder / f"snnpb-fused-{'-'.join(map(str, sizes))}-{key}.so"
    if target.exists():
        return target
    prune_libraries(folder)
    defines = [f"-D{name}={value}" for name, value in zip(("NX", "NH", "NVR", "NMO"), sizes)]
    tmp = folder / f".{target.name}.{os.getpid()}.tmp"
    out = _compile(cc, FLAGS + tuple(target_flags), defines, tmp)
    if out.returncode != 0 and target_flags:  # e.g. a compiler without -march=native: portable code, slower
        out = _compile(cc, FLAGS, defines, tmp)
    if out.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise FusedUnavailable(f"compiling the fused engine with {shlex.join(cc)!r} failed (GCC or Clang needed):\n{out.stderr.strip()[-2000:]}")
    os.replace(tmp, target)
    return target


@functools.lru_cache(maxsize=None)
def load_library(sizes: tuple[int, int, int, int], target_flags: tuple[str, ...] = NATIVE) -> ctypes.CDLL:
    """The fused pass for these sizes, built if needed, with its argument types set and its
    compiled sizes checked."""
    lib = ctypes.CDLL(str(build_library(sizes, target_flags)))
    compiled = (ctypes.c_int * 5)()
    lib.snnpb_sizes(compiled)
    if tuple(compiled[:4]) != tuple(sizes) or BLOCK_MULTIPLE % compiled[4]:
        raise FusedUnavailable(f"the cached fused engine was compiled for sizes {tuple(compiled)}, not {sizes}: delete it")
    lib.vector_width = compiled[4]  # L: floats per vector, samples per word of snnpb_row_bits
    lib.snnpb_scratch_floats.restype = ctypes.c_long
    lib.snnpb_pass.restype = ctypes.c_int
    lib.snnpb_pass.argtypes = ([ctypes.c_int] * 3 + [ctypes.c_void_p] * 10 + [ctypes.c_long] + [ctypes.c_void_p] * 5
                               + [ctypes.c_int] + [ctypes.c_void_p] * 3)
    lib.snnpb_row_bits.restype = None
    lib.snnpb_row_bits.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    lib.snnpb_tanh.restype = None
    lib.snnpb_tanh.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    return lib


def library_for(config: ModelConfig, target_flags: tuple[str, ...] = NATIVE) -> ctypes.CDLL:
    """The fused pass for this network's layer sizes; raises FusedUnavailable saying why not."""
    return load_library(_sizes(config), tuple(target_flags))


def available(config: ModelConfig = ModelConfig()) -> str | None:
    """None when the fused engine can be built here for these layer sizes, else why not."""
    try:
        library_for(config)
    except (FusedUnavailable, OSError) as e:
        return str(e)
    return None


def _pointer(a: np.ndarray) -> int:
    if not (a.flags.c_contiguous and a.dtype == np.float32):
        raise ValueError("the fused engine needs C-contiguous float32 arrays")
    return a.ctypes.data


def sparse_order(vi: np.ndarray, concept_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How the fused engine orders its data, from the data alone: (rows, samples).

    rows (N_VI,): the inputs by how often they are non-zero, most often first (ties: in order);
    samples (S,): the samples grouped by concept and, within one, by which inputs are non-zero
    (the rows' bits in that order as a number; ties: in order). The pass skips the products of
    rows that are 0 in all L samples of a vector (empty sectors of the retina): sorted this way,
    a vector's samples tend to see objects in the same sectors, and its empty rows come last, so
    that the gradient of w_H<-VI can leave out its last vectors of lanes as well."""
    nonzero = vi != 0  # (S, N_VI)
    rows = np.argsort(-nonzero.sum(0), kind="stable")  # (N_VI,)
    key = np.zeros(len(vi), np.uint64)
    for bit, row in enumerate(rows):  # the row at layout position 1 + bit
        key |= nonzero[:, row].astype(np.uint64) << np.uint64(bit)
    samples = np.lexsort((key, np.asarray(concept_index)))  # (S,) by concept, then key, then as given
    return rows, samples


class FusedGradients(BlockLayout):
    """E and its exact gradients, Eq. (7)-(12), by the compiled fused pass (`fused_pass.c`) over
    `BlockLayout`'s blocks, on `threads` threads (the calling one, which releases the GIL, and
    workers of the compiled library's own), each with scratch of its own, that take the next
    block not yet taken until none is left: a thread that other work slows takes fewer blocks,
    and no bit changes, since every block writes its own partial results; the pass then adds
    them up itself (`_block_sums`). The layout holds the samples and the rows of [1; VI] in
    `sparse_order`'s order, and `row_bits` the rows of each vector of samples that are not all
    0, which the pass skips. float32 only; the block size must be a multiple of 16 (the kit's
    choice, `engine.choose_block_size`, always is). target_flags: see `build_library`."""

    def __init__(self, vi, mo_target, concept_index, n_concepts: int, config: ModelConfig,
                 dtype=np.float32, threads: int = 0, block_size: int = 0, target_flags: tuple[str, ...] = NATIVE):
        if np.dtype(dtype) != np.float32:
            raise ValueError(f"the fused engine computes in float32, not {np.dtype(dtype).name}: use engine='blocked' for float64")
        if block_size and int(block_size) % BLOCK_MULTIPLE:
            raise ValueError(f"the fused engine needs a block size that is a multiple of {BLOCK_MULTIPLE}, got {block_size}")
        self._lib = library_for(config, target_flags)  # before the layout: fail fast without a compiler
        vi, mo_target, concept_index = np.asarray(vi, np.float32), np.asarray(mo_target, np.float32), np.asarray(concept_index)
        self.input_rows, samples = sparse_order(vi, concept_index)
        super().__init__(vi[samples][:, self.input_rows], mo_target[samples], concept_index[samples], n_concepts, config,
                         dtype, threads, block_size)
        self._w_columns = np.concatenate([[0], 1 + self.input_rows])  # layout row k of [1; VI] is column _w_columns[k] of w_h_vi
        self._columns_back = np.argsort(self._w_columns)  # and column j is layout row _columns_back[j]
        n_vectors = self.n_blocks * self.block_size // self._lib.vector_width
        self.row_bits = np.zeros(n_vectors, np.uint64)  # (P * C / L,) per vector of L samples: its rows of [1; VI] with a non-zero
        self._lib.snnpb_row_bits(n_vectors, self.block_size, _pointer(self.x), self.row_bits.ctypes.data)
        self._n_scratch = int(self._lib.snnpb_scratch_floats())
        self._scratch = np.zeros((self.threads, self._n_scratch), np.float32)  # (threads, n_scratch) one row per thread
        self._arrays = [self.row_bits.ctypes.data] + [_pointer(a) for a in (self.x, self.t, self.mask, self.sc_blocks, self.sc_t_blocks)]
        self._scratch_pointer = _pointer(self._scratch)
        self._concept32 = self.concept.astype(np.int32)  # (P,) each block's concept, for the sums per concept
        self._sums = (np.zeros(self.g_h_vi.shape[1:], np.float32), np.zeros(self.g_vr_h.shape[1:], np.float32),
                      np.zeros((self.n_concepts, *self.g_sc.shape[1:]), np.float32))  # what _block_sums returns, made by the pass
        self._partials = [_pointer(a) for a in (self.g_h_vi, self.g_vr_h, self.g_sc, self.e_blocks)]
        self._sum_args = [self._concept32.ctypes.data, self.n_concepts] + [_pointer(a) for a in self._sums]
        self.threads_used = 0  # threads the last pass ran on (fewer than `threads` only if the system would not start more)

    def error_and_gradients(self, w_h_vi, w_vr_h, w_sc_pb, u, scale: float):
        """As `BlockLayout.error_and_gradients`, in the original order of the inputs: the layout
        stores the rows of [1; VI] in `sparse_order`'s order, so w_h_vi goes in with its columns
        in that order and its gradient comes back in the original one."""
        w = np.take(w_h_vi, self._w_columns, axis=1)
        e, (g_h_vi, g_vr_h, g_sc_pb), g_u = super().error_and_gradients(w, w_vr_h, w_sc_pb, u, scale)
        return e, (np.take(g_h_vi, self._columns_back, axis=1), g_vr_h, g_sc_pb), g_u

    def _block_sums(self):
        """As `BlockLayout._block_sums`, added by the pass itself in block order (each sum by one
        thread, whichever), so that the partials are added while they are still in the cache."""
        return self._sums

    def _run_workers(self, args):
        """The fused pass over every block, on `threads` threads."""
        keep = [np.ascontiguousarray(w, dtype=np.float32) for w in args]  # w_h_vi, w_vr_h, w_vr_h_t
        self.threads_used = self._lib.snnpb_pass(self.threads, self.n_blocks, self.block_size, *self._arrays,
                                                 *[_pointer(w) for w in keep], self._scratch_pointer, self._n_scratch,
                                                 *self._partials, *self._sum_args)
