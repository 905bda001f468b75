"""The fused engine of Algorithm 1: E and its exact gradients, Eq. (7)-(12), from one compiled C
loop per block (`fused_pass.c`, built by `fused_build`) instead of a dozen numpy calls
(`blocked.BlockedGradients`), over the same blocks (`blocked.BlockLayout`).

The samples and the rows of [1; VI] are put in `sparse_order`'s order (from the data alone) so that
the pass can leave out products of inputs that are 0 in a whole vector of samples (each would add
an exact zero). Within a block the order of every sum is fixed by the C source, never by the
threads: one seed gives the same checkpoint on one machine whatever `threads` is. The two engines
agree to float32 rounding per iteration, not bit for bit (book/choices.md, The two training engines).
"""

from __future__ import annotations

import numpy as np

from ..model import ModelConfig
from .blocked import BlockLayout
from .fused_build import BLOCK_MULTIPLE, NATIVE, library_for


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
    choice, `blocked.choose_block_size`, always is). target_flags: see `fused_build.build_library`."""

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
        target_flags: tuple[str, ...] = NATIVE,
    ):
        if np.dtype(dtype) != np.float32:
            raise ValueError(
                f"the fused engine computes in float32, not {np.dtype(dtype).name}: use engine='blocked' for float64"
            )
        if block_size and int(block_size) % BLOCK_MULTIPLE:
            raise ValueError(
                f"the fused engine needs a block size that is a multiple of {BLOCK_MULTIPLE}, got {block_size}"
            )
        self._lib = library_for(config, target_flags)  # before the layout: fail fast without a compiler
        vi, mo_target, concept_index = (
            np.asarray(vi, np.float32),
            np.asarray(mo_target, np.float32),
            np.asarray(concept_index),
        )
        self.input_rows, samples = sparse_order(vi, concept_index)
        super().__init__(
            vi[samples][:, self.input_rows],
            mo_target[samples],
            concept_index[samples],
            n_concepts,
            config,
            dtype,
            threads,
            block_size,
        )
        self._w_columns = np.concatenate(
            [[0], 1 + self.input_rows]
        )  # layout row k of [1; VI] is column _w_columns[k] of w_h_vi
        self._columns_back = np.argsort(self._w_columns)  # and column j is layout row _columns_back[j]
        n_vectors = self.n_blocks * self.block_size // self._lib.vector_width
        self.row_bits = np.zeros(
            n_vectors, np.uint64
        )  # (P * C / L,) per vector of L samples: its rows of [1; VI] with a non-zero
        self._lib.snnpb_row_bits(n_vectors, self.block_size, _pointer(self.x), self.row_bits.ctypes.data)
        self._n_scratch = int(self._lib.snnpb_scratch_floats())
        self._scratch = np.zeros((self.threads, self._n_scratch), np.float32)  # (threads, n_scratch) one row per thread
        self._arrays = [self.row_bits.ctypes.data] + [
            _pointer(a) for a in (self.x, self.t, self.mask, self.sc_blocks, self.sc_t_blocks)
        ]
        self._scratch_pointer = _pointer(self._scratch)
        self._concept32 = self.concept.astype(np.int32)  # (P,) each block's concept, for the sums per concept
        self._sums = (
            np.zeros(self.g_h_vi.shape[1:], np.float32),
            np.zeros(self.g_vr_h.shape[1:], np.float32),
            np.zeros((self.n_concepts, *self.g_sc.shape[1:]), np.float32),
        )  # what _block_sums returns, made by the pass
        self._partials = [_pointer(a) for a in (self.g_h_vi, self.g_vr_h, self.g_sc, self.e_blocks)]
        self._sum_args = [self._concept32.ctypes.data, self.n_concepts] + [_pointer(a) for a in self._sums]
        self.threads_used = (
            0  # threads the last pass ran on (fewer than `threads` only if the system would not start more)
        )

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
        self.threads_used = self._lib.snnpb_pass(
            self.threads,
            self.n_blocks,
            self.block_size,
            *self._arrays,
            *[_pointer(w) for w in keep],
            self._scratch_pointer,
            self._n_scratch,
            *self._partials,
            *self._sum_args,
        )
