"""The second-order neural network with parametric biases (sNNPB), Eq. (7)-(9) (book/choices.md, Network).

Sugita, Tani & Butz (2011), section "Second-Order NN with Parametric Biases", Fig. 3:

    sem-net   VI --tanh--> H --tanh--> VR                       Eq. (7)
    pb-net    PB --linear--> sC                                 Eq. (9)
    output    MO_i = sum_j sC_ij [1, VR]_j   (linear)           Eq. (8)

Every layer sees a bias unit: the sums of Eq. (7)-(9) start at j = 0, and unit 0 of every layer is
the constant 1. A weight matrix therefore has one more column than its input layer has nodes, and
column 0 holds the biases: `w_h_vi` is w_{H(i) <- VI(j)} with shape (N_H, 1 + N_VI). The pb-net
makes one second-order weight for each pair (MO node i, VR node j), j = 0 included, so sC has
N_MO x (N_VR + 1) nodes.

The weights W = {w_H<-VI, w_VR<-H, w_sC<-PB} are shared by every interaction; each interaction i
has its own concept vector u_i (the PB activity), and U, the stack of all u_i, is kept outside
the network (`concept_vectors`, shape (n_concepts, N_PB)).

Three setups (`snnpb.setups`): 'hue-linear' (VI 27, MO 2), 'rgb-linear' (VI 36, MO 2) and 'hue-gaussian'
(VI 27, MO 10), where each wheel speed v is coded by five normal densities, equation in book/choices.md, Network:
G(v) = [f(-0.6; v), f(-0.3; v), f(0; v), f(0.3; v), f(0.6; v)], f(x; v) = N(x; mu=v, sigma=0.3).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from .setups import SETUPS, VALID_SETUPS, check_setup  # noqa: F401 (VALID_SETUPS: part of this module's interface)

GAUSS_CENTRES = (-0.6, -0.3, 0.0, 0.3, 0.6)  # x at which each wheel's five densities are read (book/choices.md, Network)
GAUSS_SIGMA = 0.3  # standard deviation of the normal density f (book/choices.md, Network)
DECODE_GRID = 2001  # grid points on [-1, 1] for Gaussian decoding (spacing 0.001)


class SetupSizes:
    """What a network config (ModelConfig, baselines.BaselineConfig) takes from its setup: the VI
    and MO sizes and the visual and motor codes (book/choices.md, Network). Needs fields setup, n_vi, n_mo, n_h, n_vr, n_pb."""

    def _resolve_setup_sizes(self):
        """Fill n_vi / n_mo from the setup (or check them against it) and check the layer sizes."""
        check_setup(self.setup)
        _, n_vi, _, n_mo = SETUPS[self.setup]
        for name, want in (("n_vi", n_vi), ("n_mo", n_mo)):
            got = getattr(self, name)
            if got is None:
                object.__setattr__(self, name, want)  # the configs are frozen dataclasses
            elif got != want:
                raise ValueError(f"setup {self.setup!r} has {name} = {want}, not {got}")
        for name in ("n_h", "n_vr", "n_pb"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")

    @property
    def motor_code(self) -> str:
        return SETUPS[self.setup][2]

    @property
    def visual_code(self) -> str:
        return SETUPS[self.setup][0]


@dataclass(frozen=True)
class ModelConfig(SetupSizes):
    """Layer sizes of the sNNPB (Fig. 3). Sizes the paper's text does not give are the defaults of book/choices.md, Network."""

    setup: str = "hue-linear"  # 'hue-linear', 'rgb-linear' or 'hue-gaussian' (book/choices.md, Network)
    n_vi: int | None = None  # VI nodes; None: from the setup (27 hue, 36 RGB)
    n_h: int = 20  # H nodes, tanh (default of book/choices.md, Network; not in the text)
    n_vr: int = 12  # VR nodes, tanh (paper, Fig. 3)
    n_pb: int = 6  # PB nodes = length of a concept vector u_i (default of book/choices.md, Network; PCA text implies > 4)
    n_mo: int | None = None  # MO nodes; None: from the setup (2 linear, 10 Gaussian)
    init_range: float = 0.1  # initial weights uniform in [-init_range, init_range] (paper, "Learning")

    def __post_init__(self):
        self._resolve_setup_sizes()

    @property
    def weight_shapes(self) -> dict[str, tuple[int, int]]:
        """Shape of each weight matrix; column 0 is the bias unit of the input layer."""
        return {
            "w_h_vi": (self.n_h, 1 + self.n_vi),  # w_{H <- VI}, Eq. (7)
            "w_vr_h": (self.n_vr, 1 + self.n_h),  # w_{VR <- H}, Eq. (7)
            "w_sc_pb": (self.n_mo * (1 + self.n_vr), 1 + self.n_pb),  # w_{sC <- PB}, Eq. (9)
        }

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------
# The equations, as plain functions of tensors (autograd flows through them)
# ---------------------------------------------------------------------------------------------


def with_bias(x: torch.Tensor) -> torch.Tensor:
    """[1, x]: prepend the bias unit (node j = 0 of Eq. 7-9) along the last axis."""
    return torch.cat([torch.ones_like(x[..., :1]), x], dim=-1)


def sem_net(vi: torch.Tensor, w_h_vi: torch.Tensor, w_vr_h: torch.Tensor, return_hidden: bool = False):
    """The sensory-to-motor net up to VR, Eq. (7).

    vi: (N, N_VI) encoded retina. Returns VR (N, N_VR) in (-1, 1), or (H, VR) with return_hidden.
    """
    h = torch.tanh(with_bias(vi) @ w_h_vi.T)  # (N, N_H)
    vr = torch.tanh(with_bias(h) @ w_vr_h.T)  # (N, N_VR)
    return (h, vr) if return_hidden else vr


def second_order_weights(u: torch.Tensor, w_sc_pb: torch.Tensor, n_mo: int) -> torch.Tensor:
    """The pb-net, Eq. (9): concept vector(s) u (..., N_PB) -> sC (..., N_MO, 1 + N_VR), linear.

    sC[..., i, j] is the weight from VR node j (j = 0: bias unit) to MO node i, Eq. (8).
    """
    sc = with_bias(u) @ w_sc_pb.T  # (..., N_MO * (1 + N_VR))
    return sc.reshape(*u.shape[:-1], n_mo, -1)


pb_net = second_order_weights  # the paper's name for the sub-network that computes Eq. (9)


def motor_output(vr: torch.Tensor, sc: torch.Tensor) -> torch.Tensor:
    """Eq. (8): MO_i = sum_j sC_ij [1, VR]_j.  vr (N, N_VR); sc (N, N_MO, 1+N_VR) or (N_MO, 1+N_VR)."""
    vrb = with_bias(vr)  # (N, 1 + N_VR)
    if sc.dim() == 2:  # one concept vector shared by every row
        return vrb @ sc.T  # (N, N_MO)
    return torch.einsum("nij,nj->ni", sc, vrb)  # (N, N_MO)


# ---------------------------------------------------------------------------------------------
# Motor codes
# ---------------------------------------------------------------------------------------------


def gaussian_code(v: torch.Tensor) -> torch.Tensor:
    """G(v) = [f(-0.6; v), ..., f(0.6; v)], f(x; v) = N(x; mu=v, sigma=0.3) (book/choices.md, Network). v (...) -> (..., 5)."""
    v = torch.as_tensor(v)
    centres = torch.tensor(GAUSS_CENTRES, dtype=v.dtype if v.is_floating_point() else torch.float32)
    z = (centres - v[..., None]) / GAUSS_SIGMA  # (..., 5)
    return torch.exp(-0.5 * z * z) / (GAUSS_SIGMA * math.sqrt(2.0 * math.pi))


_GRID_CACHE: dict = {}


def _decode_grid(dtype: torch.dtype):
    if dtype not in _GRID_CACHE:
        v = torch.linspace(-1.0, 1.0, DECODE_GRID, dtype=torch.float64)
        g = gaussian_code(v)  # (DECODE_GRID, 5)
        _GRID_CACHE[dtype] = (v.to(dtype), g.to(dtype), (g * g).sum(-1).to(dtype))
    return _GRID_CACHE[dtype]


DECODE_STRIDE = 20  # the coarse search reads every 20th grid point (101 points)
DECODE_GROUP = 3  # codes whose windows start within this many coarse steps share one product (fewer, wider products)
DECODE_MIN_ROWS = 4  # products of fewer rows take BLAS kernels of other last bits (float64: 1-3 rows): padded to this
DECODE_SPANS = (2, 8, 32)  # open coarse spans searched in windows, by tier; a code with a wider one takes the full search


def _decode_bounds() -> tuple[float, float, float, float]:
    """Constants of the exclusion bound of `decode_gaussian`, over v in [-1, 1]:
    (max f, max |G(v)|^2, max |f''|, max |d^2/dv^2 |G(v)|^2|).

    f = A exp(-z^2/2), z = (x - v)/sigma, A = 1/(sigma sqrt(2 pi)): f'' = A (z^2 - 1) e^(-z^2/2) / sigma^2,
    largest at z = 0. The two |G|^2 figures are read on a grid 100x finer than the decoding grid
    and padded by 1% (their next derivative is below 1e3, so the padding covers what falls between)."""
    if "bounds" not in _GRID_CACHE:
        a = 1.0 / (GAUSS_SIGMA * math.sqrt(2.0 * math.pi))
        v = torch.linspace(-1.0, 1.0, 100 * (DECODE_GRID - 1) + 1, dtype=torch.float64)
        g2 = (gaussian_code(v) ** 2).sum(-1)
        h = float(v[1] - v[0])
        g2pp = (g2[2:] - 2.0 * g2[1:-1] + g2[:-2]) / (h * h)
        _GRID_CACHE["bounds"] = (a, 1.01 * float(g2.max()), a / GAUSS_SIGMA**2, 1.01 * float(g2pp.abs().max()) + 1.0)
    return _GRID_CACHE["bounds"]


def _decode_full(x: torch.Tensor, grid_g: torch.Tensor, grid_g2: torch.Tensor) -> torch.Tensor:
    """(n, 5) -> (n, DECODE_GRID) squared distances less |x|^2, every grid point (the reference search)."""
    return grid_g2 - 2.0 * (x @ grid_g.T)


def _first_min(d2: torch.Tensor) -> torch.Tensor:
    """(n,) column of the smallest entry of each row of d2 (n, w): the first on ties, a row's first
    NaN where it has one (as torch.argmin); numpy's SIMD argmin, several times quicker here."""
    return torch.from_numpy(np.ascontiguousarray(d2.detach().numpy()).argmin(1))


def _decode_pick(d2: torch.Tensor, start: torch.Tensor, grid_v: torch.Tensor) -> torch.Tensor:
    """Nearest grid point of each row of d2 (grid points start .. start + width - 1), refined by a
    parabola through it and its two neighbours."""
    step = 2.0 / (DECODE_GRID - 1)
    k = (start + _first_min(d2)).clamp(1, DECODE_GRID - 2)  # (n,) nearest interior grid point
    j = (k - start)[:, None]
    lo, mid, hi = d2.gather(1, j - 1)[:, 0], d2.gather(1, j)[:, 0], d2.gather(1, j + 1)[:, 0]
    curv = lo - 2.0 * mid + hi
    shift = torch.where(curv > 0, 0.5 * (lo - hi) / curv, torch.zeros_like(curv)).clamp(-1.0, 1.0)
    return (grid_v[k] + shift * step).clamp(-1.0, 1.0)


def _decode_coarse(dtype: torch.dtype):
    """(coarse grid points' -2 G^T (5, C), their |G|^2 (C,))."""
    key = ("coarse", dtype)
    if key not in _GRID_CACHE:
        _, grid_g, grid_g2 = _decode_grid(dtype)
        coarse = torch.arange(0, DECODE_GRID, DECODE_STRIDE)
        _GRID_CACHE[key] = ((-2.0 * grid_g[coarse]).T.contiguous(), grid_g2[coarse].contiguous())
    return _GRID_CACHE[key]


def _padded(rows: torch.Tensor) -> torch.Tensor:
    """rows, followed by copies of its first up to DECODE_MIN_ROWS: a product of fewer rows takes a
    BLAS kernel of other last bits than the full search's chunks of many rows."""
    short = DECODE_MIN_ROWS - rows.numel()
    return torch.cat([rows, rows[:1].repeat(short)]) if short > 0 else rows


def _decode_windows(flat: torch.Tensor, rows: np.ndarray, start: np.ndarray, width: int, dtype) -> torch.Tensor:
    """Decoded values of the codes flat[rows], each searched on grid points start .. start + width - 1.

    Codes are sorted by window; those whose windows start within DECODE_GROUP coarse steps share one
    product over the union of their windows (a superset of each: the same minimum). The distances
    are columns of the full search's product |G|^2 - 2 x.G, so the same numbers."""
    grid_v, grid_g, grid_g2 = _decode_grid(dtype)
    order = np.argsort(start.astype(np.int16), kind="stable")  # grouped by window (radix sort)
    rows, key = rows[order], start[order]
    wide = width + DECODE_GROUP * DECODE_STRIDE
    bucket = (key + 1) // (DECODE_GROUP * DECODE_STRIDE)
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(bucket)) + 1, [rows.size]])
    first = np.minimum(key[cuts[:-1]], DECODE_GRID - wide)  # (groups,) first grid point of each group's product
    x = flat[torch.from_numpy(rows)]
    dots = torch.empty(rows.size, wide, dtype=dtype)
    gt = grid_g.T  # (5, DECODE_GRID), the operand of the full search
    for a, b, k0 in zip(cuts[:-1].tolist(), cuts[1:].tolist(), first.tolist()):  # one product per group
        if b - a < DECODE_MIN_ROWS:
            dots[a:b] = (x[_padded(torch.arange(a, b))] @ gt[:, k0 : k0 + wide])[: b - a]
        else:
            torch.mm(x[a:b], gt[:, k0 : k0 + wide], out=dots[a:b])
        dots[a:b].mul_(-2.0).add_(grid_g2[k0 : k0 + wide])  # |G|^2 - 2 x.G, as the full search
    decoded = _decode_pick(dots, torch.from_numpy(np.repeat(first, np.diff(cuts))), grid_v)
    return decoded[torch.from_numpy(np.argsort(order))]  # back in the order of `rows`


def decode_gaussian(g: torch.Tensor, chunk: int = 8192) -> torch.Tensor:
    """The v in [-1, 1] whose G(v) is nearest (Euclidean) to g (..., 5) -> (...).

    A 2001-point grid (spacing 0.001) finds the nearest grid point; a parabola through the squared
    distances at it and its two neighbours then refines v (exact codes decode to within ~1e-6).

    The result is that of searching all 2001 points, found faster: a coarse search reads every
    20th point, a bound rules out all of the grid but a window around the coarse minimum, and the
    window is searched exactly. d(v) = |G(v)|^2 - 2 g.G(v) has |d''| <= D(g) = max|(|G|^2)''| +
    2 |g|_1 max|f''| on [-1, 1], so between two coarse points a, b (h apart) d >= min(d(a), d(b))
    - D h^2 / 8. A grid point outside the window is then, with e bounding the rounding error of a
    computed distance, more than 2e above the best coarse distance: no computed distance there
    can reach the minimum, nor tie with it. Window distances come from the same matrix product as
    the full search's (a block of its columns), so they are the same numbers. The window spans the
    coarse points the bound leaves open (usually the minimum and its neighbours, 83 grid points;
    wider for flat, far-off codes, in the tiers of DECODE_SPANS). Codes whose open span is wider
    than the last tier, or that are not finite, take the full search (as do codes that require a
    gradient).
    """
    g = torch.as_tensor(g)
    dtype = g.dtype if g.is_floating_point() else torch.float32
    flat = g.reshape(-1, len(GAUSS_CENTRES)).to(dtype)
    grid_v, grid_g, grid_g2 = _decode_grid(dtype)
    n, s = flat.shape[0], DECODE_STRIDE
    out = torch.empty(n, dtype=dtype)
    if n == 0:
        return out.reshape(g.shape[:-1])
    f_max, g2_max, fpp_max, g2pp_max = _decode_bounds()
    m2gc_t, g2c = _decode_coarse(dtype)
    c = g2c.numel()
    x_np = flat.detach().numpy()  # (n, 5) the bookkeeping below is numpy's (quicker on these small rows)
    dc = torch.addmm(g2c, flat.detach(), m2gc_t).numpy()  # (n, C) distances at the coarse points, within e of the exact ones
    c0 = dc.argmin(1)  # (n,) best coarse point (the first on ties; a NaN row: its first NaN)
    best = np.take_along_axis(dc, c0[:, None], 1)[:, 0].astype(np.float64)  # (n,) best coarse distance
    l1 = np.abs(x_np).sum(1, dtype=np.float64) * (1 + 1e-5)
    # e >= the rounding error of a computed distance, coarse (any summation order, |G|^2 included:
    # 6u |G|^2 + 12u |g|_1 max f) or full search's (2u |G|^2 + 14u |g|_1 max f); u the unit roundoff
    err = 8.0 * (torch.finfo(dtype).eps / 2) * (g2_max + 8.0 * f_max * l1)
    h = float(grid_v.to(torch.float64)[s] - grid_v.to(torch.float64)[0]) * (1 + 1e-9)
    slack = (g2pp_max + 2.0 * fpp_max * l1) * h * h / 8.0
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite rows go to the full search below
        thr = (best + slack + 4.0 * err) * (1 + 1e-12) + 1e-300  # a coarse point above it rules out both its intervals
        thr = np.nextafter(thr.astype(dc.dtype), np.inf)
        near = dc <= thr[:, None]  # (n, C)
    first_near = near.argmax(1)  # (n,) first coarse point the bound leaves open (c0 is always open)
    span = (c - 1 - near[:, ::-1].argmax(1)) - first_near  # (n,) coarse steps from the first open point to the last
    fast = (span <= DECODE_SPANS[-1]) & np.isfinite(best) & np.isfinite(x_np).all(1)
    tail = n % chunk
    if 0 < tail < DECODE_MIN_ROWS:  # the full search met these rows in a chunk of their own, of another kernel: do the same
        fast[n - tail :] = False
    if flat.requires_grad and torch.is_grad_enabled():  # the full search's speeds carry a gradient (the parabola)
        fast[:] = False
    lower = -1
    for widest in DECODE_SPANS:  # open spans in (lower, widest]: windows of s (widest + 2) + 3 points
        rows = np.flatnonzero(fast & (span > lower) & (span <= widest))
        lower = widest
        if rows.size:
            # the window: the intervals beside the open coarse points, one more grid point each side (parabola)
            width = s * (widest + 2) + 3
            start = np.clip(s * (first_near[rows] - 1) - 1, 0, DECODE_GRID - width)
            out[torch.from_numpy(rows)] = _decode_windows(flat, rows, start, width, dtype)
    fast = torch.from_numpy(fast)
    slow = (~fast).nonzero()[:, 0]
    alone = slow[slow >= n - tail] if 0 < tail < DECODE_MIN_ROWS else slow[:0]
    slow = slow[: slow.numel() - alone.numel()]
    for r in [slow[a : a + chunk] for a in range(0, slow.numel(), chunk)] + [alone]:  # bounded memory
        if r.numel() == 0:
            continue
        m = r.numel()
        r = r if r is alone else _padded(r)  # the kernel of the full search's chunks of many rows
        out[r[:m]] = _decode_pick(_decode_full(flat[r], grid_g, grid_g2), torch.zeros(r.numel(), dtype=torch.long), grid_v)[:m]
    return out.reshape(g.shape[:-1])


def encode_motor(speeds: torch.Tensor, setup: str = "hue-linear") -> torch.Tensor:
    """Wheel speeds (N, 2) = (vL, vR) -> motor targets (N, N_MO): identity for the linear setups,
    [G(vL), G(vR)] (N, 10) for 'hue-gaussian'."""
    speeds = torch.as_tensor(speeds)
    if speeds.shape[-1] != 2:
        raise ValueError(f"wheel speeds must have last dimension 2 (vL, vR), got shape {tuple(speeds.shape)}")
    if SETUPS[check_setup(setup)][2] == "linear":
        return speeds
    return torch.cat([gaussian_code(speeds[..., 0]), gaussian_code(speeds[..., 1])], dim=-1)


def decode_motor(mo: torch.Tensor, setup: str = "hue-linear") -> torch.Tensor:
    """Motor output (N, N_MO) -> wheel speeds (N, 2): identity for the linear setups (no clipping
    here), nearest Gaussian code per wheel for 'hue-gaussian'."""
    mo = torch.as_tensor(mo)
    n_mo = SETUPS[check_setup(setup)][3]
    if mo.shape[-1] != n_mo:
        raise ValueError(f"setup {setup!r} has {n_mo} motor outputs, got shape {tuple(mo.shape)}")
    if n_mo == 2:
        return mo
    return decode_gaussian(mo.reshape(*mo.shape[:-1], 2, len(GAUSS_CENTRES)))  # (..., 2): both wheels in one search


# ---------------------------------------------------------------------------------------------
# The network
# ---------------------------------------------------------------------------------------------


def init_weights(config, seed: int = 0, dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
    """W^0: every weight (biases included) uniform in [-init_range, init_range] (paper, "Learning"),
    for any network config with `weight_shapes` and `init_range` (ModelConfig, baselines.BaselineConfig).

    Drawn in the order w_h_vi, w_vr_h, w_sc_pb from a torch.Generator seeded with `seed`, in float64
    and then cast, so float32 and float64 networks of one seed start from the same values.
    """
    gen = torch.Generator().manual_seed(int(seed))
    r = config.init_range
    return {
        name: ((torch.rand(shape, generator=gen, dtype=torch.float64) * 2.0 - 1.0) * r).to(dtype)
        for name, shape in config.weight_shapes.items()
    }


def initial_concept_vectors(n_concepts: int, config: ModelConfig, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """U^0: every u_i starts at zero (paper, "Learning"). (n_concepts, N_PB)."""
    return torch.zeros(n_concepts, config.n_pb, dtype=dtype)


def register_weights(module: nn.Module, shapes: dict, weights: dict, dtype: torch.dtype, what: str) -> None:
    """Register every weight named in `shapes` as a parameter of `module` (a copy, in `dtype`);
    ValueError for a missing weight or a wrong shape, naming `what` needs it."""
    for name, shape in shapes.items():
        if name not in weights:
            raise ValueError(f"missing weight {name!r}")
        w = torch.as_tensor(weights[name])
        if tuple(w.shape) != shape:
            raise ValueError(f"weight {name!r} has shape {tuple(w.shape)}, {what} needs {shape}")
        module.register_parameter(name, nn.Parameter(w.detach().clone().to(dtype)))


class SNNPB(nn.Module):
    """sem-net + pb-net, Eq. (7)-(9). Holds W only; concept vectors u_i are passed in.

    Usage:  net = SNNPB(ModelConfig("hue-linear"), seed=0)
            speeds = net.wheel_speeds(vi, u)   # vi (N, 27), u (N, 6) or (6,) -> (N, 2) in [-1, 1]
    """

    def __init__(self, config: ModelConfig = ModelConfig(), seed: int = 0, dtype: torch.dtype = torch.float32,
                 weights: dict[str, torch.Tensor] | None = None):
        super().__init__()
        self.config = config
        weights = init_weights(config, seed, dtype) if weights is None else weights
        register_weights(self, config.weight_shapes, weights, dtype, f"setup {config.setup!r}")

    # the paper's sub-networks ------------------------------------------------------------------
    def sem_net(self, vi: torch.Tensor, return_hidden: bool = False):
        """Eq. (7): VI (N, N_VI) -> VR (N, N_VR) (and H (N, N_H) with return_hidden)."""
        return sem_net(self._as_input(vi), self.w_h_vi, self.w_vr_h, return_hidden)

    def second_order_weights(self, u: torch.Tensor) -> torch.Tensor:
        """Eq. (9): concept vector(s) u (..., N_PB) -> sC (..., N_MO, 1 + N_VR)."""
        u = torch.as_tensor(u, dtype=self.w_sc_pb.dtype)
        if u.shape[-1] != self.config.n_pb:
            raise ValueError(f"a concept vector has {self.config.n_pb} entries, got shape {tuple(u.shape)}")
        return second_order_weights(u, self.w_sc_pb, self.config.n_mo)

    pb_net = second_order_weights

    # outputs -----------------------------------------------------------------------------------
    def forward(self, vi: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Motor output MO (N, N_MO), Eq. (7)-(9). u: (N, N_PB) one per row, or (N_PB,) shared."""
        vr = self.sem_net(vi)
        sc = self.second_order_weights(u)
        if sc.dim() == 3 and sc.shape[0] != vr.shape[0]:
            raise ValueError(f"{vr.shape[0]} VI rows but {sc.shape[0]} concept vectors")
        return motor_output(vr, sc)

    def wheel_speeds(self, vi: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The policy: wheel speeds (N, 2) = (vL, vR), decoded (Gaussian setup) and clipped to [-1, 1]."""
        with torch.no_grad():
            return decode_motor(self.forward(vi, u), self.config.setup).clamp(-1.0, 1.0)

    policy = wheel_speeds

    def _as_input(self, vi) -> torch.Tensor:
        vi = torch.as_tensor(vi, dtype=self.w_h_vi.dtype)
        if vi.dim() != 2 or vi.shape[1] != self.config.n_vi:
            raise ValueError(f"VI must have shape (N, {self.config.n_vi}) for setup {self.config.setup!r}, "
                             f"got {tuple(vi.shape)}")
        return vi

    def weights(self) -> dict[str, torch.Tensor]:
        """W as plain detached tensors, by name (a copy)."""
        return {name: p.detach().clone() for name, p in self.named_parameters()}
