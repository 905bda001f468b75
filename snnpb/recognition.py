"""Recognition: fitting a concept vector to a few examples with the weights frozen.

Paper, "Testing Recognition and Imitation": for each of the 36 interactions the trained network
is shown 12 fresh teacher examples; its concept vector u_i starts at zero and is adjusted by
back-propagating the averaged output error, with the connection weights W left unchanged.

One loop does this for every network (`momentum_descent`): the paper's momentum rule, Eq.
(13)-(14) (`learning.PaperMomentum`, the rule of training, here on u alone), from u = 0 for
`RecognitionConfig.iterations` steps, with the divergence check of training. The network supplies
only its gradient dE_c/du_c and its errors E_c. The u after the last step are the recognised
vectors the imitation test uses; fewer iterations are a recognition budget (early stopping).

For the sNNPB the gradient is cheap and the optimum is known exactly. With W frozen the sem-net's
output VR(t) of every example step is fixed, and Eq. (8)-(9) make the motor output an affine
function of u:  MO_s = A_s [1, u],  A_s[i, k] = sum_j w_sC(i,j)<-PB(k) [1, VR_s]_j. The averaged
error of interaction c is therefore a quadratic in u,

    E_c(u) = [1, u]^T Q_c [1, u] - 2 b_c^T [1, u] + const,
    Q_c = mean_s A_s^T A_s,   b_c = mean_s A_s^T MO_hat_s,

and its gradient 2 (Q_c [1, u] - b_c) is exactly the gradient back-propagation computes (the
tests check this against autograd), so each iteration costs a few 7 x 7 products instead of a
pass over the data. The exact minimiser of E_c is computed alongside (`Recognition.exact_optimum`)
to show how close the iterations came.

The quadratic also says where the rule is stable. On a mode of curvature lambda (an eigenvalue of
the Hessian 2 Q_c[1:, 1:]) one step maps (Delta u, u) by a 2 x 2 matrix with determinant 1 - eta
and trace 2 - eta - alpha eta lambda, so the iteration converges iff alpha eta lambda < 2 (2 - eta)
(3.8 for eta = 0.1), and below about that bound its slowest decay is sqrt(1 - eta) per step
whatever alpha is. A network whose largest curvature breaks the bound at the configured alpha
(some Gaussian-code networks of Block 2) would diverge within a few dozen steps; for those
interactions only, alpha is lowered to STABLE_FRACTION of the bound (`stable_alpha`) and the result
says so. Everywhere else alpha is the configured one, unchanged. The first-order baselines (`baselines.recognise_baseline`)
run the same loop on gradients from their training engines; their error is not quadratic in u
and they have no exact optimum.

Two options leave the quadratic. Recognition bounded in a box (`RecognitionConfig.box` = b): after
each step every u_k is clipped to [-b, b] (the projected momentum rule), and the exact optimum is
the minimiser of the quadratic within the box (`box_minimiser`). A network whose f_sC or PB transfer
is tanh (`model.ModelConfig.is_quadratic` False) has E_c quadratic in sC rather than in u,

    E_c = sum_i sC_i G_c sC_i^T - 2 sum_ij sC_ij H_c,ij + const,
    G_c = mean_s [1, VR_s] [1, VR_s]^T,   H_c,i = mean_s MO_hat_s,i [1, VR_s],

so its exact gradient is 2 (sC G_c - H_c) taken back through f_sC and the PB transfer by the chain
rule (`sc_statistics`, `SCRecognitionError`; tests check it against autograd); there is no exact
optimum, and alpha is lowered (as above) where the Gauss-Newton curvature at u = 0 is over the bound.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from .data import RECOGNITION_STREAM, DataConfig, Dataset, generate_dataset
from .episodes import EpisodeSettings
from .interactions import ALL_INTERACTIONS
from .learning import DIVERGENCE_FACTOR, PaperMomentum, check_divergence
from .model import SNNPB, encode_motor, hold_absent_biases, with_bias
from .paper import RECOGNITION_EXAMPLES

STABLE_FRACTION = 0.9  # an interaction's alpha is lowered to this fraction of its stability bound, where it exceeds it


@dataclass(frozen=True)
class RecognitionConfig:
    """Recognition by the paper's momentum rule from u = 0."""

    examples: int = RECOGNITION_EXAMPLES  # fresh teacher examples per interaction (paper: 12)
    iterations: int = 10_000  # momentum-rule steps from u = 0; the sNNPB's E_c has converged by then (book/02)
    alpha: float = 2.0  # learning coefficient alpha_u of Eq. (14) on the averaged error
    eta: float = 0.1  # coefficient eta_u of Eq. (13)
    curve_every: int = 10  # record the error every this many iterations (and after the last)
    box: float | None = None  # b: every u_k clipped to [-b, b] after each step (projected rule); None: unbounded

    def __post_init__(self):
        number = isinstance(self.box, (int, float)) and not isinstance(self.box, bool)
        if self.box is not None and not (number and self.box > 0):
            raise ValueError(f"box must be a positive number or None, got {self.box!r}")

    def to_dict(self) -> dict:
        """The config as a dict; box is left out when None, so a record made before it existed compares equal."""
        d = asdict(self)
        if d["box"] is None:
            del d["box"]
        return d


@dataclass
class Recognition:
    """Recognised concept vectors of the interactions in canonical order, and how they were found."""

    concept_vectors: torch.Tensor  # (C, N_PB) u_c after the iterations: what the imitation test uses
    error: torch.Tensor  # (C,) averaged error E_c at concept_vectors
    error_before_last_tenth: torch.Tensor  # (C,) E_c at iteration int(0.9 * iterations)
    curve: np.ndarray  # (R,) mean over c of E_c every curve_every iterations and after the last
    interactions: list  # the C interactions, canonical order
    method: str  # how concept_vectors were found: rule, start, iterations
    exact_optimum: torch.Tensor | None = (
        None  # (C, N_PB) exact minimiser of each E_c (sNNPB: least squares); None: unknown
    )
    exact_optimum_error: torch.Tensor | None = None  # (C,) E_c at exact_optimum
    chosen_start: np.ndarray | None = (
        None  # (C,) baselines with restarts: the start each interaction went on from (0: zero)
    )
    lowered_alpha: dict | None = (
        None  # {interaction label: alpha used} where the configured alpha was over the stability bound; None: none was
    )

    @property
    def converged_gap(self) -> float:
        """How far from converged: the largest E_c minus its exact optimum where that is known,
        else the largest drop of an E_c over the last 10% of the iterations."""
        if self.exact_optimum_error is not None:
            return float((self.error - self.exact_optimum_error).max())
        return float((self.error_before_last_tenth - self.error).max())

    @property
    def optimum_error(self) -> torch.Tensor | None:
        """exact_optimum_error (the name chapter 2 uses)."""
        return self.exact_optimum_error


def momentum_method(iterations: int) -> str:
    return f"paper momentum rule, Eq. (13)-(14), from u = 0, {iterations} iterations"


def stable_alpha(
    hessian_max_eigenvalue: torch.Tensor, alpha: float, eta: float, fraction: float = STABLE_FRACTION
) -> torch.Tensor:
    """(C,) alpha per interaction: the configured alpha, or `fraction` of the momentum rule's
    stability bound 2 (2 - eta) / (eta lambda_max) where alpha is over that bound (module docstring)."""
    lam = hessian_max_eigenvalue.to(torch.float64).clamp_min(1e-300)  # (C,)
    bound = 2.0 * (2.0 - eta) / (eta * lam)  # (C,) alpha at which the stiffest mode stops converging
    return torch.where(alpha < bound, torch.full_like(lam, alpha), fraction * bound)


def momentum_descent(
    gradient,
    u0,
    iterations: int,
    alpha,
    eta: float,
    errors=None,
    curve_every: int = 10,
    what: str = "recognition",
    box: float | None = None,
):
    """Eq. (13)-(14) on u alone, W frozen: `iterations` steps of `learning.PaperMomentum` from u0.
    alpha: a number, or (C, 1) one per interaction (`stable_alpha`).

    gradient(u) -> dE_c/du_c (C, N_PB); errors(u) -> E_c (C,), optional. u0 (C, N_PB), numpy or
    torch (kept, not modified). With `errors`, the mean E_c is recorded every curve_every
    iterations and after the last, checked for divergence (`learning.check_divergence`), and
    E_c is also kept at iteration int(0.9 * iterations). box = b: u clipped to [-b, b] after every
    step (the projected rule). Returns (u, curve, E_c at 90% or None)."""
    u = u0.clone() if isinstance(u0, torch.Tensor) else np.array(u0, copy=True)
    rule = PaperMomentum([u], [alpha], [eta])
    curve, mark = [], None
    for it in range(iterations + 1):
        if errors is not None:
            if it % curve_every == 0 or it == iterations:
                e = float(errors(u).mean())
                check_divergence(
                    e,
                    curve[0] if curve else e,
                    it,
                    iterations,
                    DIVERGENCE_FACTOR,
                    what,
                    "lower RecognitionConfig.alpha",
                )
                curve.append(e)
            if it == int(0.9 * iterations):
                mark = errors(u)
        if it == iterations:
            break
        rule.step([gradient(u)])
        if box is not None:
            # u_k in [-b, b]; the momentum term is kept
            u.clamp_(-box, box) if isinstance(u, torch.Tensor) else np.clip(u, -box, box, out=u)
    return u, np.array(curve), mark


def recognition_dataset(
    seed: int = 0, settings: EpisodeSettings = EpisodeSettings(), examples: int = RECOGNITION_EXAMPLES, jobs: int = 1
) -> Dataset:
    """The fresh examples: `examples` random-layout teacher sequences per interaction."""
    return generate_dataset(
        ALL_INTERACTIONS,
        seed=seed,
        config=DataConfig(target_only=examples, per_dummy_colour=0),
        settings=settings,
        stream=RECOGNITION_STREAM,
        random_layout=True,
        jobs=jobs,
    )


def quadratic_forms(net: SNNPB, dataset: Dataset) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, list]:
    """Per interaction c of the dataset: Q_c (C, P+1, P+1), b_c (C, P+1), e0_c (C,) = mean |MO_hat|^2."""
    cfg = net.config
    dtype = torch.float64
    with torch.no_grad():
        vr = net.sem_net(torch.as_tensor(dataset.vision(cfg.visual_code))).to(dtype)  # (S, N_VR)
        target = encode_motor(torch.as_tensor(dataset.speeds, dtype=dtype), cfg.setup)  # (S, N_MO)
        w_sc_pb = hold_absent_biases({"w_sc_pb": net.w_sc_pb}, cfg)["w_sc_pb"]  # an absent VR bias unit: its rows at 0
        w = w_sc_pb.detach().to(dtype).reshape(cfg.n_mo, 1 + cfg.n_vr, 1 + cfg.n_pb)  # (MO, 1+VR, 1+PB)
        a = torch.einsum("sj,ijk->sik", with_bias(vr), w)  # (S, MO, 1+PB): MO_s = A_s [1, u]
    concepts = torch.as_tensor(dataset.step_interaction())  # (S,) index into ALL_INTERACTIONS
    present = sorted(set(concepts.tolist()))
    q, b, e0 = [], [], []
    for c in present:
        rows = concepts == c
        ac, yc = a[rows], target[rows]
        q.append(torch.einsum("sik,sil->kl", ac, ac) / len(ac))
        b.append(torch.einsum("sik,si->k", ac, yc) / len(ac))
        e0.append((yc * yc).sum(-1).mean())
    return torch.stack(q), torch.stack(b), torch.stack(e0), [ALL_INTERACTIONS[c] for c in present]


def quadratic_error(q, b, e0, u) -> torch.Tensor:
    """E_c(u) for every c: (C,) from Q (C, P+1, P+1), b (C, P+1), e0 (C,), u (C, P)."""
    x = with_bias(u)  # (C, P+1)
    return torch.einsum("ck,ckl,cl->c", x, q, x) - 2 * (b * x).sum(-1) + e0


def _step_sizes(q: torch.Tensor, config: RecognitionConfig, interactions: list):
    """alpha for `momentum_descent` on the quadratic forms q (C, P+1, P+1): config.alpha itself
    when every interaction is within its stability bound, else (C, 1) from `stable_alpha`; and
    {label: lowered alpha} of the interactions over it (None: none)."""
    lam_max = torch.linalg.eigvalsh(2.0 * q[:, 1:, 1:])[:, -1]  # (C,) largest curvature of each E_c
    return _lowered(stable_alpha(lam_max, config.alpha, config.eta), config, interactions)


def box_minimiser(q: torch.Tensor, b: torch.Tensor, box: float, max_steps: int = 200) -> torch.Tensor:
    """(C, P) the minimiser of each quadratic E_c (`quadratic_error`) with every u_k in [-box, box],
    by the primal active-set method (exact: it ends at a point that meets the KKT conditions, each
    free coordinate solved by least squares with the bound ones fixed)."""
    a, g = q[:, 1:, 1:], b[:, 1:] - q[:, 1:, 0]  # E_c = u^T A u - 2 g^T u + const
    out = torch.zeros_like(g)
    for c in range(len(g)):
        u, bound = torch.zeros_like(g[c]), torch.zeros(len(g[c]), dtype=torch.long)  # bound: -1 / +1 at a bound, 0 free
        for _ in range(max_steps):
            free = bound == 0
            target = u.clone()
            if free.any():
                rhs = g[c][free] - a[c][free][:, ~free] @ u[~free]
                target[free] = torch.linalg.lstsq(a[c][free][:, free], rhs.unsqueeze(-1)).solution.squeeze(-1)
            outside = target.abs() > box
            if outside.any():  # step towards target up to the first bound met, which joins the bound set
                d = target - u
                to_bound = (torch.sign(d) * box - u) / torch.where(d == 0, torch.ones_like(d), d)
                t = torch.where(outside, to_bound, torch.full_like(d, 2.0))
                k = int(torch.argmin(t))
                u = u + float(t[k].clamp(0, 1)) * d
                u[k] = torch.sign(d[k]) * box
                bound[k] = int(torch.sign(d[k]))
                continue
            u = target
            grad = 2.0 * (a[c] @ u - g[c])  # dE_c/du; at a bound it must push outwards
            wrong = (bound != 0) & (grad * bound > 0)
            if not wrong.any():
                break
            bound[int(torch.argmax(torch.where(wrong, (grad * bound).abs(), torch.zeros_like(grad))))] = 0
        out[c] = u
    return out


def sc_statistics(net: SNNPB, dataset: Dataset) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, list]:
    """Per interaction c of the dataset: G_c (C, J, J), H_c (C, N_MO, J) and e0_c (C,) = mean |MO_hat|^2
    with J = 1 + N_VR (module docstring): E_c as a quadratic in sC, for any f_sC and PB transfer."""
    cfg = net.config
    dtype = torch.float64
    with torch.no_grad():
        vrb = with_bias(net.sem_net(torch.as_tensor(dataset.vision(cfg.visual_code))).to(dtype))  # (S, J)
        target = encode_motor(torch.as_tensor(dataset.speeds, dtype=dtype), cfg.setup)  # (S, N_MO)
    concepts = torch.as_tensor(dataset.step_interaction())  # (S,)
    present = sorted(set(concepts.tolist()))
    g, h, e0 = [], [], []
    for c in present:
        rows = concepts == c
        xc, yc = vrb[rows], target[rows]
        g.append(xc.T @ xc / len(xc))
        h.append(yc.T @ xc / len(xc))
        e0.append((yc * yc).sum(-1).mean())
    return torch.stack(g), torch.stack(h), torch.stack(e0), [ALL_INTERACTIONS[c] for c in present]


class SCRecognitionError:
    """E_c(u) of every interaction and its exact gradient, through sC (module docstring): for a
    network of any f_sC and PB transfer. g, h, e0: `sc_statistics`. In float64 numpy (u (C, N_PB) in,
    numpy out): these products are a few microseconds each, where torch's small matrix products
    take up to milliseconds on a busy machine."""

    def __init__(self, net: SNNPB, g: torch.Tensor, h: torch.Tensor, e0: torch.Tensor):
        cfg = self.config = net.config
        w = hold_absent_biases({"w_sc_pb": net.w_sc_pb}, cfg)["w_sc_pb"]
        w = w.detach().to(torch.float64).numpy()  # (N_MO J, 1+N_PB)
        self.w_bias, self.w_u = w[:, 0].copy(), np.ascontiguousarray(w[:, 1:])  # (N_MO J,), (N_MO J, N_PB)
        self.g, self.h, self.e0 = (np.asarray(x, np.float64) for x in (g, h, e0))  # (C, J, J), (C, N_MO, J), (C,)

    def sc(self, u) -> np.ndarray:
        """sC (C, N_MO, J) of concept vectors u (C, N_PB), Eq. (9) with the network's transfers."""
        u = np.asarray(u, np.float64)
        pb = np.tanh(u) if self.config.pb_transfer == "tanh" else u
        z = (pb @ self.w_u.T + self.w_bias).reshape(len(u), self.config.n_mo, -1)
        return np.tanh(z) if self.config.f_sc == "tanh" else z

    def errors(self, u) -> np.ndarray:
        """(C,) E_c at u (C, N_PB)."""
        sc = self.sc(u)
        return np.einsum("cij,cjk,cik->c", sc, self.g, sc) - 2.0 * (sc * self.h).sum((1, 2)) + self.e0

    def gradient(self, u) -> np.ndarray:
        """(C, N_PB) dE_c/du_c: 2 (sC G_c - H_c), back through f_sC, Eq. (9) and the PB transfer."""
        u = np.asarray(u, np.float64)
        sc = self.sc(u)
        d = 2.0 * (sc @ self.g - self.h)  # (C, N_MO, J)  dE_c/dsC
        if self.config.f_sc == "tanh":
            d *= 1.0 - sc * sc
        dp = d.reshape(len(u), -1) @ self.w_u  # (C, N_PB)  dE_c/d(what the pb-net sees)
        return dp * (1.0 - np.tanh(u) ** 2) if self.config.pb_transfer == "tanh" else dp

    def start_curvature(self, n: int) -> torch.Tensor:
        """(C,) the largest eigenvalue of E_c's Gauss-Newton Hessian at u = 0 (exact there for a
        linear f_sC: tanh'(0) = 1 and tanh''(0) = 0)."""
        sc = self.sc(np.zeros((n, self.w_u.shape[1])))
        p = self.w_u.shape[1]
        jac = np.broadcast_to(self.w_u.reshape(1, self.config.n_mo, -1, p), (n, *sc.shape[1:], p))  # (C, N_MO, J, P)
        if self.config.f_sc == "tanh":
            jac = jac * (1.0 - sc * sc)[..., None]
        hess = 2.0 * np.einsum("cijp,cjk,cikq->cpq", jac, self.g, jac)  # (C, P, P)
        return torch.from_numpy(np.linalg.eigvalsh(hess)[:, -1])


def _lowered(alphas: torch.Tensor, config: RecognitionConfig, interactions: list):
    """(alpha for `momentum_descent`, {label: lowered alpha} or None) from the (C,) `stable_alpha`."""
    lowered = torch.nonzero(alphas < config.alpha).flatten().tolist()
    if not lowered:
        return config.alpha, None
    return alphas.unsqueeze(1), {interactions[c].label: round(float(alphas[c]), 6) for c in lowered}


def _recognise_through_sc(net: SNNPB, dataset: Dataset, config: RecognitionConfig, stabilise: bool) -> Recognition:
    """`recognise` for a network whose E_c is not quadratic in u (tanh f_sC or PB transfer)."""
    g, h, e0, interactions = sc_statistics(net, dataset)
    err = SCRecognitionError(net, g, h, e0)
    u0 = np.zeros((len(g), net.config.n_pb))
    alpha, lowered_alpha = (config.alpha, None)
    if stabilise:
        alphas = stable_alpha(err.start_curvature(len(g)), config.alpha, config.eta)
        alpha, lowered_alpha = _lowered(alphas, config, interactions)
        alpha = alpha.numpy() if isinstance(alpha, torch.Tensor) else alpha
    u, curve, mark = momentum_descent(
        err.gradient, u0, config.iterations, alpha, config.eta, err.errors, config.curve_every, box=config.box
    )
    method = momentum_method(config.iterations)
    method += f"; exact gradient through sC (f_sC {net.config.f_sc}, PB {net.config.pb_transfer})"
    if config.box is not None:
        method += f"; u bounded in [-{config.box:g}, {config.box:g}]"
    if lowered_alpha:
        method += f"; alpha lowered to {STABLE_FRACTION:g} of the bound (u = 0) for {len(lowered_alpha)} interaction(s)"
    mark = None if mark is None else torch.from_numpy(mark)
    return Recognition(
        concept_vectors=torch.from_numpy(u).to(net.w_sc_pb.dtype),
        error=torch.from_numpy(err.errors(u)),
        error_before_last_tenth=mark,
        curve=curve,
        interactions=interactions,
        method=method,
        lowered_alpha=lowered_alpha,
    )


def recognise(
    net: SNNPB, dataset: Dataset, config: RecognitionConfig = RecognitionConfig(), stabilise: bool = True
) -> Recognition:
    """Fit one concept vector per interaction of `dataset` to its examples, W frozen, u from zero:
    `momentum_descent` on the quadratic form of each E_c; the exact optimum alongside (within the
    box where config.box is set). A network whose E_c is not quadratic in u (tanh f_sC or PB
    transfer) runs the same rule on the exact gradient through sC, without an exact optimum.
    stabilise: lower alpha where it is over an interaction's stability bound (`stable_alpha`);
    False runs the configured alpha everywhere (and may diverge)."""
    if not net.config.is_quadratic:
        return _recognise_through_sc(net, dataset, config, stabilise)
    q, b, e0, interactions = quadratic_forms(net, dataset)

    def gradient(u):  # dE_c/du, (C, P)
        return 2.0 * (torch.einsum("ckl,cl->ck", q, with_bias(u)) - b)[:, 1:]

    def errors(u):
        return quadratic_error(q, b, e0, u)

    u0 = torch.zeros(q.shape[0], q.shape[1] - 1, dtype=torch.float64)
    alpha, lowered_alpha = _step_sizes(q, config, interactions) if stabilise else (config.alpha, None)
    u, curve, mark = momentum_descent(
        gradient, u0, config.iterations, alpha, config.eta, errors, config.curve_every, box=config.box
    )
    method = momentum_method(config.iterations)
    if config.box is not None:
        method += f"; u bounded in [-{config.box:g}, {config.box:g}]"
    if lowered_alpha:
        method += (
            f"; alpha lowered to {STABLE_FRACTION:g} of its stability bound for {len(lowered_alpha)} interaction(s)"
        )
    if config.box is None:
        optimum = torch.linalg.lstsq(q[:, 1:, 1:], (b[:, 1:] - q[:, 1:, 0]).unsqueeze(-1)).solution.squeeze(-1)
    else:
        optimum = box_minimiser(q, b, config.box)  # (C, P)
    return Recognition(
        concept_vectors=u.to(net.w_sc_pb.dtype),
        error=errors(u),
        error_before_last_tenth=mark,
        curve=curve,
        interactions=interactions,
        method=method,
        exact_optimum=optimum.to(net.w_sc_pb.dtype),
        exact_optimum_error=errors(optimum),
        lowered_alpha=lowered_alpha,
    )
