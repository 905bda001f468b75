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

The structural readings the text leaves open are `ModelConfig` options whose defaults are the
kit's reading: a layer's bias unit may be absent (`vi_bias`, `h_bias`, `vr_bias`; footnote 2 of
the paper reads as if its VR layer had none), f_sC of Eq. (9) may be tanh (`f_sc`), and the
pb-net may see tanh(u) instead of u (`pb_transfer`). An absent bias unit keeps its weight column
(so every weight has the same shape), held at exactly 0 (`absent_bias_entries`): each of its
products is an exact 0, so the network is the one without the unit.

The weights W = {w_H<-VI, w_VR<-H, w_sC<-PB} are shared by every interaction; each interaction i
has its own concept vector u_i (the PB activity), and U, the stack of all u_i, is kept outside
the network (`concept_vectors`, shape (n_concepts, N_PB)).

Three setups (`snnpb.setups`): 'hue-linear' (VI 27, MO 2), 'rgb-linear' (VI 36, MO 2) and 'hue-gaussian'
(VI 27, MO 10), where each wheel speed v is coded by five normal densities, equation in book/choices.md, Network:
G(v) = [f(-0.6; v), f(-0.3; v), f(0; v), f(0.3; v), f(0.6; v)], f(x; v) = N(x; mu=v, sigma=0.3).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from .decoder import DECODE_GRID, GAUSS_CENTRES, GAUSS_SIGMA, decode_gaussian, gaussian_code  # noqa: F401 (re-exported)
from .setups import SETUPS, VALID_SETUPS, check_setup  # noqa: F401 (VALID_SETUPS: part of this module's interface)

TRANSFERS = ("linear", "tanh")  # the transfer functions f_sC and the PB transfer may take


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
    n_pb: int = (
        6  # PB nodes = length of a concept vector u_i (default of book/choices.md, Network; PCA text implies > 4)
    )
    n_mo: int | None = None  # MO nodes; None: from the setup (2 linear, 10 Gaussian)
    init_range: float = 0.1  # initial weights uniform in [-init_range, init_range] (paper, "Learning")
    # structural readings (module docstring); the defaults are the kit's reading, that of every shipped network
    vi_bias: bool = True  # VI's bias unit VI_0 = 1, w_H<-VI column 0 (every H node's bias); False: held at 0
    h_bias: bool = True  # H's bias unit H_0 = 1, w_VR<-H column 0 (every VR node's bias); False: held at 0
    vr_bias: bool = True  # VR's bias unit VR_0 = 1 of Eq. (8), sC's column j = 0; False: footnote 2's reading
    f_sc: str = "linear"  # f_sC of Eq. (9): "linear" (book/choices.md, Network) or "tanh" (Eq. 9 allows either)
    pb_transfer: str = "linear"  # what the pb-net sees of u: "linear", u itself; "tanh", tanh(u) (PB squashed)

    def __post_init__(self):
        self._resolve_setup_sizes()
        for name in ("f_sc", "pb_transfer"):
            if getattr(self, name) not in TRANSFERS:
                raise ValueError(f"{name} must be one of {', '.join(TRANSFERS)}, got {getattr(self, name)!r}")
        for name in ("vi_bias", "h_bias", "vr_bias"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")

    @property
    def is_quadratic(self) -> bool:
        """Whether MO is affine in u with W frozen (linear f_sC and PB transfer), so that a recognition
        error is a quadratic in u (`recognition`)."""
        return self.f_sc == "linear" and self.pb_transfer == "linear"

    @property
    def weight_shapes(self) -> dict[str, tuple[int, int]]:
        """Shape of each weight matrix; column 0 is the bias unit of the input layer."""
        return {
            "w_h_vi": (self.n_h, 1 + self.n_vi),  # w_{H <- VI}, Eq. (7)
            "w_vr_h": (self.n_vr, 1 + self.n_h),  # w_{VR <- H}, Eq. (7)
            "w_sc_pb": (self.n_mo * (1 + self.n_vr), 1 + self.n_pb),  # w_{sC <- PB}, Eq. (9)
        }

    def to_dict(self) -> dict:
        """The config as a dict; a structural reading at its default is left out, so a default
        network's record is the one made before these options existed (and compares equal to it)."""
        d = asdict(self)
        for name, default in STRUCTURE_DEFAULTS.items():
            if d[name] == default:
                del d[name]
        return d


# ModelConfig's structural readings and their defaults
STRUCTURE_DEFAULTS = {"vi_bias": True, "h_bias": True, "vr_bias": True, "f_sc": "linear", "pb_transfer": "linear"}


def absent_bias_entries(config) -> dict[str, tuple]:
    """{weight name: index} of the entries an absent bias unit holds at 0 (ModelConfig.vi_bias,
    h_bias, vr_bias): column 0 of w_H<-VI or w_VR<-H, or the rows of w_sC<-PB that make sC's column
    j = 0 (row i (1 + N_VR) for MO node i). Empty for the default network and for configs without
    these options (the baselines')."""
    out = {}
    if not getattr(config, "vi_bias", True):
        out["w_h_vi"] = (slice(None), 0)
    if not getattr(config, "h_bias", True):
        out["w_vr_h"] = (slice(None), 0)
    if not getattr(config, "vr_bias", True):
        out["w_sc_pb"] = (slice(0, None, 1 + config.n_vr), slice(None))
    return out


def hold_absent_biases(weights: dict, config) -> dict:
    """`weights` (all of W or some of it, by name) with the entries of absent bias units
    (`absent_bias_entries`) set to 0: the same tensors where none is absent, else copies (autograd
    gives those entries a zero gradient)."""
    absent = {name: index for name, index in absent_bias_entries(config).items() if name in weights}
    if not absent:
        return weights
    out = dict(weights)
    for name, index in absent.items():
        w = torch.as_tensor(out[name]).clone()
        w[index] = 0.0
        out[name] = w
    return out


def pb_activity(u: torch.Tensor, config=None) -> torch.Tensor:
    """What the pb-net sees of concept vector(s) u (..., N_PB): u itself (default), or tanh(u)
    (ModelConfig.pb_transfer = "tanh")."""
    return torch.tanh(u) if config is not None and config.pb_transfer == "tanh" else u


# ---------------------------------------------------------------------------------------------
# The equations, as plain functions of tensors (autograd flows through them)
# ---------------------------------------------------------------------------------------------


def with_bias(x: torch.Tensor) -> torch.Tensor:
    """[1, x]: prepend the bias unit (node j = 0 of Eq. 7-9) along the last axis."""
    return torch.cat([torch.ones_like(x[..., :1]), x], dim=-1)


def sem_net(vi: torch.Tensor, w_h_vi: torch.Tensor, w_vr_h: torch.Tensor, return_hidden: bool = False, config=None):
    """The sensory-to-motor net up to VR, Eq. (7).

    vi: (N, N_VI) encoded retina. Returns VR (N, N_VR) in (-1, 1), or (H, VR) with return_hidden.
    config (a ModelConfig; None: the default one): its absent bias units are held at 0.
    """
    if config is not None and absent_bias_entries(config):
        w = hold_absent_biases({"w_h_vi": w_h_vi, "w_vr_h": w_vr_h}, config)
        w_h_vi, w_vr_h = w["w_h_vi"], w["w_vr_h"]
    h = torch.tanh(with_bias(vi) @ w_h_vi.T)  # (N, N_H)
    vr = torch.tanh(with_bias(h) @ w_vr_h.T)  # (N, N_VR)
    return (h, vr) if return_hidden else vr


def second_order_weights(u: torch.Tensor, w_sc_pb: torch.Tensor, n_mo: int, config=None) -> torch.Tensor:
    """The pb-net, Eq. (9): concept vector(s) u (..., N_PB) -> sC (..., N_MO, 1 + N_VR), linear
    (config None or default), or with config's f_sC, PB transfer and VR bias unit (held at 0 when absent).

    sC[..., i, j] is the weight from VR node j (j = 0: bias unit) to MO node i, Eq. (8).
    """
    if config is not None:
        w_sc_pb = hold_absent_biases({"w_sc_pb": w_sc_pb}, config)["w_sc_pb"]
        u = pb_activity(u, config)
    sc = with_bias(u) @ w_sc_pb.T  # (..., N_MO * (1 + N_VR))
    if config is not None and config.f_sc == "tanh":
        sc = torch.tanh(sc)  # f_sC, Eq. (9)
    return sc.reshape(*u.shape[:-1], n_mo, -1)


pb_net = second_order_weights  # the paper's name for the sub-network that computes Eq. (9)


def motor_output(vr: torch.Tensor, sc: torch.Tensor) -> torch.Tensor:
    """Eq. (8): MO_i = sum_j sC_ij [1, VR]_j.  vr (N, N_VR); sc (N, N_MO, 1+N_VR) or (N_MO, 1+N_VR)."""
    vrb = with_bias(vr)  # (N, 1 + N_VR)
    if sc.dim() == 2:  # one concept vector shared by every row
        return vrb @ sc.T  # (N, N_MO)
    return torch.einsum("nij,nj->ni", sc, vrb)  # (N, N_MO)


def fixed_order_affine(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """w [1, x] for rows x (N, n_in) and weights w (n_out, 1 + n_in) -> (N, n_out), without autograd.

    The sum runs in a fixed order, w_0 + w_1 x_1 + ... + w_n x_n, element by element (each product
    and each sum rounded once), so row i of the result depends on x[i] alone: the same bits
    whatever N, the thread count, the CPU or its BLAS (a matrix product's blocking, and so its last
    bits, changes with the number of rows and the CPU). Used where such rows must not depend on
    their batch: the policies of closed-loop episodes (book/choices.md, Reproducibility)."""
    x_t = np.ascontiguousarray(torch.as_tensor(x).detach().numpy().T)  # (n_in, N)
    w = torch.as_tensor(w).detach().numpy()  # (n_out, 1 + n_in)
    if w.shape[1] != x_t.shape[0] + 1:
        raise ValueError(f"weights of shape {w.shape} do not fit {x_t.shape[0]} inputs and a bias")
    y = np.empty((w.shape[0], x_t.shape[1]), dtype=np.result_type(x_t, w))  # (n_out, N)
    y[:] = w[:, :1]
    tmp = np.empty_like(y)
    for j in range(x_t.shape[0]):
        np.multiply(w[:, j + 1 : j + 2], x_t[j], out=tmp)
        y += tmp
    return torch.from_numpy(y.T)


def fixed_order_motor_output(vr: torch.Tensor, sc: torch.Tensor) -> torch.Tensor:
    """Eq. (8) with `fixed_order_affine`'s order of summation: MO_i = sC_i0 + sC_i1 VR_1 + ...
    vr (N, N_VR), sc (N, N_MO, 1 + N_VR) -> (N, N_MO); row n depends on vr[n] and sc[n] alone."""
    vr_t = np.ascontiguousarray(torch.as_tensor(vr).detach().numpy().T)  # (N_VR, N)
    sc_t = np.ascontiguousarray(torch.as_tensor(sc).detach().numpy().transpose(2, 1, 0))  # (1 + N_VR, N_MO, N)
    mo = sc_t[0].copy()  # (N_MO, N)
    tmp = np.empty_like(mo)
    for j in range(vr_t.shape[0]):
        np.multiply(sc_t[j + 1], vr_t[j], out=tmp)
        mo += tmp
    return torch.from_numpy(mo.T)


def fixed_order_forward(net, vi: torch.Tensor, sc: torch.Tensor) -> torch.Tensor:
    """Motor output MO (N, N_MO) of Eq. (7)-(8) for rows vi (N, N_VI) and their second-order weights
    sc (N, N_MO, 1 + N_VR) (`fixed_order_second_order_weights`), every sum in `fixed_order_affine`'s
    order: row n depends on vi[n] and sc[n] alone. Agrees with `net.forward` to float rounding;
    tanh is torch's, element by element. Absent bias units (net.config) are held at 0."""
    w = hold_absent_biases({"w_h_vi": net.w_h_vi, "w_vr_h": net.w_vr_h}, net.config)
    h = torch.tanh(fixed_order_affine(vi, w["w_h_vi"]))  # (N, N_H)    Eq. (7)
    vr = torch.tanh(fixed_order_affine(h, w["w_vr_h"]))  # (N, N_VR)   Eq. (7)
    return fixed_order_motor_output(vr, sc)  # (N, N_MO)  Eq. (8)


def fixed_order_second_order_weights(net, u: torch.Tensor) -> torch.Tensor:
    """sC (E, N_MO, 1 + N_VR) of Eq. (9) for concept vectors u (E, N_PB), the sum in
    `fixed_order_affine`'s order (row e depends on u[e] alone), with net.config's PB transfer,
    f_sC and VR bias unit."""
    cfg = net.config
    w = hold_absent_biases({"w_sc_pb": net.w_sc_pb}, cfg)["w_sc_pb"]
    sc = fixed_order_affine(pb_activity(u, cfg), w)  # (E, N_MO * (1 + N_VR))
    if cfg.f_sc == "tanh":
        sc = torch.tanh(sc)  # f_sC, Eq. (9)
    return sc.reshape(len(u), cfg.n_mo, 1 + cfg.n_vr)


# ---------------------------------------------------------------------------------------------
# Motor codes
# ---------------------------------------------------------------------------------------------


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
    and then cast, so float32 and float64 networks of one seed start from the same values. The
    entries of absent bias units (`absent_bias_entries`) are drawn too and then set to 0, so every
    other weight is that of the default network of the same seed.
    """
    gen = torch.Generator().manual_seed(int(seed))
    r = config.init_range
    weights = {
        name: ((torch.rand(shape, generator=gen, dtype=torch.float64) * 2.0 - 1.0) * r).to(dtype)
        for name, shape in config.weight_shapes.items()
    }
    return hold_absent_biases(weights, config)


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

    def __init__(
        self,
        config: ModelConfig = ModelConfig(),
        seed: int = 0,
        dtype: torch.dtype = torch.float32,
        weights: dict[str, torch.Tensor] | None = None,
    ):
        super().__init__()
        self.config = config
        weights = init_weights(config, seed, dtype) if weights is None else hold_absent_biases(weights, config)
        register_weights(self, config.weight_shapes, weights, dtype, f"setup {config.setup!r}")

    # the paper's sub-networks ------------------------------------------------------------------
    def sem_net(self, vi: torch.Tensor, return_hidden: bool = False):
        """Eq. (7): VI (N, N_VI) -> VR (N, N_VR) (and H (N, N_H) with return_hidden)."""
        return sem_net(self._as_input(vi), self.w_h_vi, self.w_vr_h, return_hidden, self.config)

    def second_order_weights(self, u: torch.Tensor) -> torch.Tensor:
        """Eq. (9): concept vector(s) u (..., N_PB) -> sC (..., N_MO, 1 + N_VR)."""
        u = torch.as_tensor(u, dtype=self.w_sc_pb.dtype)
        if u.shape[-1] != self.config.n_pb:
            raise ValueError(f"a concept vector has {self.config.n_pb} entries, got shape {tuple(u.shape)}")
        return second_order_weights(u, self.w_sc_pb, self.config.n_mo, self.config)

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
            raise ValueError(
                f"VI must have shape (N, {self.config.n_vi}) for setup {self.config.setup!r}, got {tuple(vi.shape)}"
            )
        return vi

    def weights(self) -> dict[str, torch.Tensor]:
        """W as plain detached tensors, by name (a copy)."""
        return {name: p.detach().clone() for name, p in self.named_parameters()}
