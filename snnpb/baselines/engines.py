"""Fast gradients of the baselines, tested against `networks.baseline_error_and_gradients`:
the NNPB on the sNNPB's blocked engine (`snnpb.engines.blocked`), the RNNPB by hand-written BPTT in numpy."""

from __future__ import annotations

import numpy as np

from ..engines.blocked import BlockedGradients
from .networks import BaselineConfig, Prepared


class _EngineSizes:
    """The layer sizes BlockedGradients reads, for a net whose 'VI' is [VI, PB]."""

    def __init__(self, config: BaselineConfig):
        self.n_vi, self.n_h, self.n_vr, self.n_mo = config.n_vi + config.n_pb, config.n_h, config.n_vr, config.n_mo


class FirstOrderBlocked(BlockedGradients):
    """The NNPB's E and exact gradients on the sNNPB's fast blocked engine (`snnpb.engines.blocked`).

    Blocks hold samples of one concept, so the NNPB's PB input u_c is the same for every column
    of a block: it is written into extra rows of the block's input [1; VI; u_c] before each
    pass, and the readout w_MO<-VR takes the place of sC, the same for every block (first
    order). dE/du_c = w_H<-PB^T (sum over c's samples of dE/d(H pre-activation)), and that sum
    is the bias column of the per-block gradient of w_H<-in (the bias input is 1 on samples,
    0 on padding). Tested against `baseline_error_and_gradients` (autograd)."""

    def __init__(
        self, vi, mo_target, concept_index, n_concepts: int, config: BaselineConfig, dtype=np.float32, threads: int = 0
    ):
        if config.recurrent:
            raise ValueError("the blocked engine handles the feed-forward NNPB only")
        vi = np.asarray(vi, dtype=dtype)
        vi_pb = np.concatenate([vi, np.zeros((len(vi), config.n_pb), dtype)], axis=1)  # (S, N_VI + N_PB)
        super().__init__(vi_pb, mo_target, concept_index, n_concepts, _EngineSizes(config), dtype, threads)
        self.baseline = config

    def error_and_gradients(self, w_h_in, w_vr_h, w_mo_vr, u, scale: float):
        """E * scale and (dE/dw_h_in, dE/dw_vr_h, dE/dw_mo_vr), dE/dU, numpy arrays."""
        c = self.baseline
        self.x[:, 1 + c.n_vi :, :] = u.astype(self.dtype)[self.concept][:, :, None]  # u_c in every column
        self.x[:, 1 + c.n_vi :, :] *= self.mask  # 0 in padding columns, as the rest of x
        self.sc_blocks[...] = w_mo_vr  # (P, N_MO, 1+N_VR): one readout for every block
        self.sc_t_blocks[...] = w_mo_vr[:, 1:].T
        w_vr_h_t = np.ascontiguousarray(w_vr_h[:, 1:].T)
        args = (w_h_in, w_vr_h, w_vr_h_t)
        with np.errstate(all="ignore"):  # overflow shows up as a non-finite E, checked by the caller
            self._run_workers(args)
            two_s = 2.0 * scale
            g_h_in = two_s * self.g_h_vi.sum(0)  # (N_H, 1+N_VI+N_PB)
            g_vr_h = two_s * self.g_vr_h.sum(0)  # (N_VR, 1+N_H)
            g_mo_vr = two_s * self.g_sc.sum(0)  # (N_MO, 1+N_VR)
            d_pre = np.zeros((self.n_concepts, c.n_h), self.dtype)  # sum of dE/d(H pre-act.) per concept
            d_pre[self._present] = np.add.reduceat(self.g_h_vi[:, :, 0], self._first_block, axis=0)
            g_u = two_s * d_pre @ w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb]  # (n_c, N_PB)
            e = scale * self.squared_residuals()  # per block, added in block order
        return (
            e,
            (g_h_in.astype(self.dtype), g_vr_h.astype(self.dtype), g_mo_vr.astype(self.dtype)),
            g_u.astype(self.dtype),
        )


class RecurrentEngine:
    """The RNNPB's E and exact BPTT gradients by a hand-written backward pass (numpy).

    Every array is feature-major with the samples as columns in the `Prepared` time-major
    order, so the steps t of all running sequences are one contiguous column range and every
    layer that does not recur (VI -> H drive, H -> VR -> MO, and all weight gradients) is one
    product over all samples; only H(t) = tanh(drive(t) + w_H<-C H(t-1)) and its backward
    d(t-1) += w_H<-C^T d(t) loop over the steps. Tested against autograd
    (`baseline_error_and_gradients`), which the tests check against finite differences."""

    def __init__(self, data: Prepared, n_concepts: int, config: BaselineConfig, dtype=np.float32):
        self.config, self.dtype, self.n_concepts = config, np.dtype(dtype), int(n_concepts)
        x = data.x.numpy().T  # (1+N_VI, S)
        s = x.shape[1]
        self.row_concept = data.row_concept.numpy()  # (S,)
        n_x = 1 + config.n_vi
        # one stacked input z = [1; VI; onehot(concept); C] (N_X + n_c + N_H, S), so that every
        # input-weight gradient (and the per-concept sums for dE/du) is one product d @ z^T
        self.z = np.zeros((n_x + self.n_concepts + config.n_h, s), dtype)
        self.z[:n_x] = x
        self.z[n_x + self.row_concept, np.arange(s)] = 1.0
        self.x = self.z[:n_x]  # (1+N_VI, S) view
        self.ctx = self.z[n_x + self.n_concepts :]  # (N_H, S) view: C(t) = H(t-1) of each column (0 at t = 0)
        self.t = np.ascontiguousarray(data.target.numpy().T, dtype)  # (N_MO, S)
        self.alive = list(data.alive)
        self.start = np.concatenate([[0], np.cumsum(self.alive)[:-1]]).astype(int)  # first column of step t
        self.h = np.zeros((1 + config.n_h, s), dtype)  # [1; H]
        self.h[0] = 1.0
        self.vr = np.ones((1 + config.n_vr, s), dtype)  # [1; VR]
        self.n_samples = s

    def close(self):
        pass

    def error_and_gradients(self, w_h_in, w_vr_h, w_mo_vr, u, scale: float):
        """E * scale and (dE/dw_h_in, dE/dw_vr_h, dE/dw_mo_vr), dE/dU, numpy arrays."""
        c, dt = self.config, self.dtype
        n_vi, n_pb = c.n_vi, c.n_pb
        w_vi, w_pb, w_ctx = w_h_in[:, : 1 + n_vi], w_h_in[:, 1 + n_vi : 1 + n_vi + n_pb], w_h_in[:, 1 + n_vi + n_pb :]
        h, ctx, vr = self.h[1:], self.ctx, self.vr
        drive = w_vi @ self.x  # (N_H, S)
        drive += (w_pb @ u.T.astype(dt))[:, self.row_concept]  # + w_H<-PB u_c
        for t, (a, k) in enumerate(zip(self.start, self.alive)):  # forward through time
            if t:
                p = self.start[t - 1]
                ctx[:, a : a + k] = h[:, p : p + k]
                drive[:, a : a + k] += w_ctx @ ctx[:, a : a + k]
            np.tanh(drive[:, a : a + k], out=h[:, a : a + k])
        np.tanh(w_vr_h @ self.h, out=vr[1:])  # VR (N_VR, S)
        r = w_mo_vr @ vr - self.t  # (N_MO, S) MO - MO_hat
        e = scale * float(np.vdot(r, r))
        two_s = dt.type(2.0 * scale)
        r *= two_s  # dE/dMO
        g_mo_vr = r @ vr.T  # (N_MO, 1+N_VR)
        d_vr = w_mo_vr[:, 1:].T @ r  # (N_VR, S)
        d_vr *= 1.0 - vr[1:] ** 2
        g_vr_h = d_vr @ self.h.T  # (N_VR, 1+N_H)
        d = w_vr_h[:, 1:].T @ d_vr  # (N_H, S) dE/dH from the readout; becomes dE/d(pre-activation)
        carry = np.zeros((c.n_h, len(self.alive) and self.alive[0]), dt)  # dE/dH(t) through the context
        w_ctx_t = np.ascontiguousarray(w_ctx.T)
        for t in range(len(self.alive) - 1, -1, -1):  # backward through time
            a, k = self.start[t], self.alive[t]
            g = d[:, a : a + k]
            g += carry[:, :k]
            g *= 1.0 - h[:, a : a + k] ** 2
            if t:
                carry[:, :k] = w_ctx_t @ g
        g_z = d @ self.z.T  # (N_H, N_X + n_c + N_H): one pass over the samples
        n_x = 1 + n_vi
        d_pb = g_z[:, n_x : n_x + self.n_concepts]  # (N_H, n_c) sum of dE/d(pre-act.) per concept
        g_h_in = np.concatenate(
            [g_z[:, :n_x], d_pb @ u.astype(dt), g_z[:, n_x + self.n_concepts :]], axis=1
        )  # (N_H, 1+N_VI+N_PB+N_H)
        g_u = d_pb.T @ w_pb  # (n_c, N_PB)
        return e, (g_h_in.astype(dt), g_vr_h.astype(dt), g_mo_vr.astype(dt)), g_u.astype(dt)
