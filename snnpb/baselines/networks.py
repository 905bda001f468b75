"""The first-order networks with parametric biases: NNPB and RNNPB (see `snnpb.baselines`).

`BaselineConfig` (sizes), `Prepared` (a dataset laid out time-major for BPTT), `FirstOrderPB`
(the network, both kinds), `BaselinePolicy` (closed-loop use) and the error of Eq. (10)-(12) by
plain autograd (`baseline_error_and_gradients`), the reference the fast engines
(`baselines.engines`) are tested against.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from ..model import SetupSizes, decode_motor, fixed_order_affine, init_weights, register_weights, with_bias
from ..setups import BASELINE_MODELS

BASELINE_WEIGHT_NAMES = ("w_h_in", "w_vr_h", "w_mo_vr")


@dataclass(frozen=True)
class BaselineConfig(SetupSizes):
    """Layer sizes of a first-order baseline; the sNNPB's sizes where they apply."""

    model: str = "nnpb"  # 'nnpb' (first order, feed-forward) or 'rnnpb' (Elman, BPTT)
    setup: str = "hue-linear"  # visual and motor code, as for the sNNPB
    n_vi: int | None = None  # VI nodes; None: from the setup (27 hue, 36 RGB)
    n_h: int = 20  # H nodes, tanh (as the sNNPB); the RNNPB's context layer has as many
    n_vr: int = 12  # VR nodes, tanh (as the sNNPB)
    n_pb: int = 6  # PB nodes = length of a concept vector u_i (as the sNNPB)
    n_mo: int | None = None  # MO nodes; None: from the setup (2 linear, 10 Gaussian)
    init_range: float = 0.1  # initial weights uniform in [-init_range, init_range] (paper)

    def __post_init__(self):
        if self.model not in BASELINE_MODELS:
            raise ValueError(f"unknown baseline model {self.model!r}; valid: {', '.join(BASELINE_MODELS)}")
        self._resolve_setup_sizes()

    @property
    def recurrent(self) -> bool:
        return self.model == "rnnpb"

    @property
    def n_in(self) -> int:
        """Inputs of H besides the bias: VI, PB and (RNNPB) the context layer."""
        return self.n_vi + self.n_pb + (self.n_h if self.recurrent else 0)

    @property
    def weight_shapes(self) -> dict[str, tuple[int, int]]:
        """Column 0 of each matrix is the bias unit; w_h_in's columns are [1, VI, PB, (C)]."""
        return {
            "w_h_in": (self.n_h, 1 + self.n_in),  # w_{H <- [VI, PB, C]}
            "w_vr_h": (self.n_vr, 1 + self.n_h),  # w_{VR <- H}
            "w_mo_vr": (self.n_mo, 1 + self.n_vr),  # w_{MO <- VR}: fixed readout, no PB
        }

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------
# Sequences: time-major, longest first (for BPTT)
# ---------------------------------------------------------------------------------------------


@dataclass
class Prepared:
    """A dataset laid out once for many error evaluations. Sequences are sorted longest first
    and the samples put in time-major order (every sequence's step 0, then every step 1, ...),
    so at step t the sequences still running are the first alive[t] rows of that step.

    x (S, 1+N_VI): [1, VI] of every row; target (S, N_MO); row_concept (S,) concept index of
    every row; seq_concept (Q,) of every sorted sequence; alive (T,) sequences running at t;
    order (S,): the caller's sample index of every row."""

    x: torch.Tensor  # (S, 1 + N_VI)
    target: torch.Tensor  # (S, N_MO)
    row_concept: torch.Tensor  # (S,) int64
    seq_concept: torch.Tensor  # (Q,) int64
    alive: list  # (T,) ints, non-increasing
    order: np.ndarray  # (S,) int64

    @classmethod
    def build(cls, vi, target, concept_index, lengths, dtype=torch.float32) -> "Prepared":
        lengths = np.asarray(lengths, np.int64)
        concept_index = np.asarray(concept_index, np.int64)
        if lengths.sum() != len(concept_index) or (lengths < 1).any():
            raise ValueError(f"sequence lengths sum to {lengths.sum()} but there are {len(concept_index)} samples")
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        by_len = np.argsort(-lengths, kind="stable")  # longest first
        sl, ss = lengths[by_len], starts[by_len]
        alive = [int((sl > t).sum()) for t in range(int(sl[0]))]
        order = np.concatenate([ss[:k] + t for t, k in enumerate(alive)])  # (S,)
        x = with_bias(torch.as_tensor(np.asarray(vi)[order], dtype=dtype))
        return cls(
            x=x,
            target=torch.as_tensor(np.asarray(target)[order], dtype=dtype),
            row_concept=torch.as_tensor(concept_index[order]),
            seq_concept=torch.as_tensor(concept_index[ss]),
            alive=alive,
            order=order,
        )


# ---------------------------------------------------------------------------------------------
# The networks
# ---------------------------------------------------------------------------------------------


class FirstOrderPB(nn.Module):
    """NNPB or RNNPB (see the module docstring). Holds W; concept vectors u are passed in.

    net.forward_samples(vi, u)       NNPB: vi (S, N_VI), u (S, N_PB) or (N_PB,) -> MO (S, N_MO)
    net.forward_prepared(data, U)    both: every step of the sequences of a `Prepared`
                                     dataset, U (n_concepts, N_PB) -> MO (S, N_MO)
    """

    kind = "baseline"

    def __init__(
        self, config: BaselineConfig = BaselineConfig(), seed: int = 0, dtype=torch.float32, weights: dict | None = None
    ):
        super().__init__()
        self.config = config
        weights = init_weights(config, seed, dtype) if weights is None else weights
        register_weights(self, config.weight_shapes, weights, dtype, f"{config.model} {config.setup!r}")

    @property
    def model(self) -> str:
        return self.config.model

    # pieces ------------------------------------------------------------------------------------
    def _split_in(self, w_h_in):
        c = self.config
        w_vi = w_h_in[:, : 1 + c.n_vi]  # (N_H, 1+N_VI) bias and VI columns
        w_pb = w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb]  # (N_H, N_PB)
        w_ctx = w_h_in[:, 1 + c.n_vi + c.n_pb :]  # (N_H, N_H) context columns (RNNPB), else empty
        return w_vi, w_pb, w_ctx

    def readout(self, h: torch.Tensor, w: dict | None = None) -> torch.Tensor:
        """H (N, N_H) -> MO (N, N_MO): VR = tanh(w_VR<-H [1, H]), MO = w_MO<-VR [1, VR]. No PB."""
        w = w or self._w()
        vr = torch.tanh(with_bias(h) @ w["w_vr_h"].T)  # (N, N_VR)
        return with_bias(vr) @ w["w_mo_vr"].T  # (N, N_MO)

    def _w(self):
        return {k: getattr(self, k) for k in BASELINE_WEIGHT_NAMES}

    def hidden_step(self, vi, u, context=None, w: dict | None = None) -> torch.Tensor:
        """H(t) = tanh(w_H<-in [1, VI(t), u, C(t)]): vi (N, N_VI), u (N, N_PB), context (N, N_H)."""
        w = w or self._w()
        w_vi, w_pb, w_ctx = self._split_in(w["w_h_in"])
        a = with_bias(vi) @ w_vi.T + u @ w_pb.T  # (N, N_H)
        if self.config.recurrent:
            a = a + context @ w_ctx.T
        return torch.tanh(a)

    def forward_samples(self, vi, u, w: dict | None = None) -> torch.Tensor:
        """NNPB only: MO (S, N_MO) of independent samples. u (S, N_PB) or (N_PB,) shared."""
        if self.config.recurrent:
            raise ValueError("the RNNPB needs whole sequences: use forward_sequences")
        vi = self._as_input(vi)
        u = torch.as_tensor(u, dtype=vi.dtype).expand(vi.shape[0], -1)
        return self.readout(self.hidden_step(vi, u, w=w), w)

    def forward_prepared(self, data: "Prepared", u: torch.Tensor, w: dict | None = None) -> torch.Tensor:
        """MO (S, N_MO) of every sample of `data`, rows in its time-major order; u (n_concepts,
        N_PB). The NNPB treats every step alone; the RNNPB unrolls its context through time, so
        the gradient of the result is backpropagation through time."""
        w = w or self._w()
        c = self.config
        w_in = w["w_h_in"]
        drive = data.x @ w_in[:, : 1 + c.n_vi].T  # (S, N_H): bias + VI drive of every step, one product
        pb = u @ w_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb].T  # (n_concepts, N_H): PB drive of each concept
        if not c.recurrent:
            return self.readout(torch.tanh(drive + pb[data.row_concept]), w)
        w_ctx = w_in[:, 1 + c.n_vi + c.n_pb :]  # (N_H, N_H) context columns
        pb_seq = pb[data.seq_concept]  # (Q, N_H), the same at every step of a sequence
        hs, h, a = [], torch.zeros(len(data.seq_concept), c.n_h, dtype=drive.dtype), 0
        for k in data.alive:
            h = torch.tanh(drive[a : a + k] + pb_seq[:k] + h[:k] @ w_ctx.T)  # (k, N_H) H(t), C(t) = H(t-1)
            hs.append(h)
            a += k
        return self.readout(torch.cat(hs), w)

    def wheel_speeds(self, vi, u) -> torch.Tensor:
        """NNPB policy of independent steps: (N, 2) decoded and clipped to [-1, 1]."""
        with torch.no_grad():
            return decode_motor(self.forward_samples(vi, u), self.config.setup).clamp(-1.0, 1.0)

    def make_policy(self, episode_concepts: torch.Tensor) -> "BaselinePolicy":
        return BaselinePolicy(self, episode_concepts)

    def _as_input(self, vi) -> torch.Tensor:
        vi = torch.as_tensor(vi, dtype=self.w_h_in.dtype)
        if vi.dim() != 2 or vi.shape[1] != self.config.n_vi:
            raise ValueError(
                f"VI must have shape (N, {self.config.n_vi}) for setup {self.config.setup!r}, got {tuple(vi.shape)}"
            )
        return vi

    def weights(self) -> dict[str, torch.Tensor]:
        return {name: p.detach().clone() for name, p in self.named_parameters()}


class BaselinePolicy:
    """A trained baseline as a closed-loop policy. The RNNPB keeps one context per episode,
    zero at step 0 (as in training, where every sequence starts from the start pose)."""

    def __init__(self, net: FirstOrderPB, episode_concepts: torch.Tensor):
        self.net = net
        self.u = torch.as_tensor(episode_concepts, dtype=net.w_h_in.dtype)  # (E, N_PB)
        self.context = torch.zeros(self.u.shape[0], net.config.n_h, dtype=self.u.dtype)  # (E, N_H)

    def __call__(self, obs) -> np.ndarray:
        cfg = self.net.config
        e = torch.as_tensor(obs.episodes)
        vi = self.net._as_input(obs.vision(cfg.visual_code))  # (N, N_VI)
        if obs.step == 0:
            self.context[e] = 0.0
        # every sum in a fixed order, row by row: an episode's speeds do not depend on its batch
        inputs = [vi, self.u[e]] + ([self.context[e]] if cfg.recurrent else [])
        h = torch.tanh(fixed_order_affine(torch.cat(inputs, dim=1), self.net.w_h_in))  # (N, N_H)
        if cfg.recurrent:
            self.context[e] = h
        vr = torch.tanh(fixed_order_affine(h, self.net.w_vr_h))  # (N, N_VR)
        mo = fixed_order_affine(vr, self.net.w_mo_vr)  # (N, N_MO)
        return decode_motor(mo, cfg.setup).clamp(-1.0, 1.0).numpy()


# ---------------------------------------------------------------------------------------------
# Error and gradients (autograd), Algorithm 1
# ---------------------------------------------------------------------------------------------


def baseline_error(net: FirstOrderPB, w: dict, u: torch.Tensor, data: Prepared, scale: float) -> torch.Tensor:
    """E of Eq. (10)-(12) (times scale): squared motor error summed over every step of every
    sequence; u (n_concepts, N_PB)."""
    return scale * ((net.forward_prepared(data, u, w) - data.target) ** 2).sum()


def baseline_error_and_gradients(net: FirstOrderPB, weights: dict, u, data: Prepared, scale: float):
    """(E, {name: dE/dW}, dE/dU) by autograd (BPTT for the RNNPB). Inputs are not modified."""
    w = {k: torch.as_tensor(v).detach().clone().requires_grad_(True) for k, v in weights.items()}
    uu = torch.as_tensor(u).detach().clone().requires_grad_(True)
    e = baseline_error(net, w, uu, data, scale)
    e.backward()
    return float(e.detach()), {k: v.grad for k, v in w.items()}, uu.grad
