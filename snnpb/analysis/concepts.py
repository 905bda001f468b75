"""The concept space: PCA of the recognised concept vectors and how compositional they are (Figs. 12-13).

A perfectly compositional concept space would be a sum of one vector per role filler:

    u(type, colour, offset) = t_type + phi * d + cos(psi) h_c + sin(psi) h_s      (orientto: phi != 0)

(the type axis, the offset continuum, the hue ring of Fig. 13). `compositionality` measures how
close the recognised vectors are to that: the R^2 of the least-squares linear model from the
features [1, moveto?, phi, cos psi, sin psi] (optionally + moveto? x (cos psi, sin psi)) to the
PB coordinates, in sample and leave-one-out; the same for an additive model of indicators (no
ring or line assumed: type + offset + colour); and the parallelism of offset steps across colours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interactions import COLOURS, OFFSETS_DEG, as_interaction


@dataclass
class ConceptPCA:
    """Principal components of a set of concept vectors (rows)."""

    labels: list[str]
    mean: np.ndarray  # (N_PB,)
    components: np.ndarray  # (N_PB, N_PB) rows = unit principal axes, by decreasing variance
    scores: np.ndarray  # (n, N_PB) coordinates of each vector on the axes
    explained_variance_ratio: np.ndarray  # (N_PB,) sorted, decreasing, sums to 1 (less if n <= N_PB)

    def cumulative(self, k: int) -> float:
        """Accumulated contribution rate of the first k components (the paper's 0.77 / 0.78)."""
        return float(self.explained_variance_ratio[:k].sum())


def pca(vectors: np.ndarray, labels=None) -> ConceptPCA:
    """PCA by SVD of the centred (n, N_PB) matrix."""
    x = np.asarray(vectors, dtype=np.float64)
    mean = x.mean(axis=0)
    _, s, vt = np.linalg.svd(x - mean, full_matrices=True)
    var = np.zeros(x.shape[1])
    var[: len(s)] = s**2
    total = var.sum()
    ratio = var / total if total > 0 else var
    return ConceptPCA(
        labels=list(labels) if labels is not None else [str(i) for i in range(len(x))],
        mean=mean,
        components=vt,
        scores=(x - mean) @ vt.T,
        explained_variance_ratio=ratio,
    )


FEATURES = ("1", "moveto", "offset", "cos hue", "sin hue")
INTERACTION_FEATURES = ("moveto x cos hue", "moveto x sin hue")


def design_matrix(labels, interactions: bool = False) -> tuple[np.ndarray, list[str]]:
    """(n, p) features of interactions and their names: 1, moveto?, offset phi [rad] (0 for moveto),
    cos psi, sin psi (psi the target hue), and with `interactions` moveto? x cos psi, moveto? x sin psi.
    Columns that are constant zero in this set (e.g. moveto? for orientto-only sets) are dropped."""
    its = [as_interaction(lab) for lab in labels]
    m = np.array([float(i.is_moveto) for i in its])
    psi = np.array([i.hue for i in its])
    cols = {
        "1": np.ones(len(its)),
        "moveto": m,
        "offset": np.array([i.offset for i in its]),
        "cos hue": np.cos(psi),
        "sin hue": np.sin(psi),
    }
    if interactions:
        cols["moveto x cos hue"] = m * np.cos(psi)
        cols["moveto x sin hue"] = m * np.sin(psi)
    names = [k for k, v in cols.items() if k == "1" or np.any(v != 0)]
    return np.stack([cols[k] for k in names], axis=1), names


def categorical_design(labels) -> tuple[np.ndarray, list[str]]:
    """(n, p) additive model with one indicator per role filler (no geometry assumed): 1, moveto?,
    one column per orientto offset but the first, one per colour but the first. Constant-zero
    columns are dropped. The additive two-way layout: every interaction = type + offset + colour."""
    its = [as_interaction(lab) for lab in labels]
    cols = {"1": np.ones(len(its)), "moveto": np.array([float(i.is_moveto) for i in its])}
    for o in OFFSETS_DEG[1:]:
        cols[f"offset {o:+d}"] = np.array([float(not i.is_moveto and i.offset_deg == o) for i in its])
    for c in COLOURS[1:]:
        cols[c] = np.array([float(i.colour == c) for i in its])
    names = [k for k, v in cols.items() if k == "1" or np.any(v != 0)]
    return np.stack([cols[k] for k in names], axis=1), names


def linear_r2(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(R^2, leave-one-out R^2) of the least-squares fit y ~ x, pooled over y's columns.

    R^2 = 1 - sum |residual|^2 / sum |y - mean y|^2. The leave-one-out residual of row i is
    e_i / (1 - h_ii) with h the hat matrix, so the second number is an honest prediction score.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    hat = x @ np.linalg.pinv(x)  # (n, n)
    res = y - hat @ y
    total = ((y - y.mean(axis=0)) ** 2).sum()
    lev = np.clip(np.diag(hat), None, 1 - 1e-12)
    loo = res / (1.0 - lev)[:, None]
    return float(1 - (res**2).sum() / total), float(1 - (loo**2).sum() / total)


def offset_step_parallelism(concepts: dict, colours=COLOURS, offsets=OFFSETS_DEG) -> tuple[float, np.ndarray]:
    """How parallel the offset steps are across colours.

    For each step k (offsets[k] -> offsets[k+1]) and colour c, d(c, k) = u(c, phi_{k+1}) - u(c, phi_k).
    Returns (mean over steps of the mean pairwise cosine similarity between colours,
    (n_steps,) that mean per step). 1: every colour moves the same way; ~0: unrelated directions.
    """
    per_step = []
    for a, b in zip(offsets[:-1], offsets[1:]):
        d = np.stack(
            [np.asarray(concepts[f"orientto-{c}{b:+d}"]) - np.asarray(concepts[f"orientto-{c}{a:+d}"]) for c in colours]
        )  # (n_colours, N_PB)
        d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        cos = d @ d.T
        iu = np.triu_indices(len(colours), 1)
        per_step.append(cos[iu].mean())
    per_step = np.array(per_step)
    return float(per_step.mean()), per_step


@dataclass
class Compositionality:
    """Compositionality scores of one set of concept vectors."""

    labels: list[str]
    r2: float  # additive model [1, moveto?, phi, cos psi, sin psi], in sample
    r2_loo: float  # the same, leave-one-out
    r2_interaction: float  # + moveto? x (cos psi, sin psi), in sample
    r2_interaction_loo: float  # the same, leave-one-out
    r2_categorical: float  # additive model with indicators (categorical_design), in sample
    r2_categorical_loo: float  # the same, leave-one-out
    r2_by_factor: dict  # R^2 of each role alone (with intercept): type, offset, hue
    parallelism: float  # offset_step_parallelism (nan if the set has no orientto rows)
    parallelism_by_step: np.ndarray

    def as_row(self) -> dict:
        return {
            "n": len(self.labels),
            "R2": self.r2,
            "R2 (LOO)": self.r2_loo,
            "R2 +type x hue": self.r2_interaction,
            "R2 +type x hue (LOO)": self.r2_interaction_loo,
            "R2 categorical": self.r2_categorical,
            "R2 categorical (LOO)": self.r2_categorical_loo,
            "offset-step parallelism": self.parallelism,
        }


def compositionality(concepts: dict, labels) -> Compositionality:
    """Score the concept vectors `concepts` (label -> vector) of the interactions in `labels`."""
    labels = list(labels)
    y = np.stack([np.asarray(concepts[lab], float) for lab in labels])
    x, names = design_matrix(labels)
    xi, _ = design_matrix(labels, interactions=True)
    r2, r2_loo = linear_r2(x, y)
    r2i, r2i_loo = linear_r2(xi, y)
    r2c, r2c_loo = linear_r2(categorical_design(labels)[0], y)
    by_factor = {}
    for factor, cols in (("type", ["moveto"]), ("offset", ["offset"]), ("hue", ["cos hue", "sin hue"])):
        keep = [0] + [names.index(c) for c in cols if c in names]
        if len(keep) > 1:
            by_factor[factor] = linear_r2(x[:, keep], y)[0]
    if any(not as_interaction(lab).is_moveto for lab in labels):
        par, steps = offset_step_parallelism(concepts)
    else:
        par, steps = float("nan"), np.array([])
    return Compositionality(labels, r2, r2_loo, r2i, r2i_loo, r2c, r2c_loo, by_factor, par, steps)


def colour_centroids(concepts: dict, labels, colours=COLOURS) -> np.ndarray:
    """(n_colours, N_PB) mean concept vector of each target colour over the interactions in `labels`."""
    labels = list(labels)
    cols = np.array([as_interaction(lab).colour for lab in labels])
    u = np.stack([np.asarray(concepts[lab], float) for lab in labels])
    return np.stack([u[cols == c].mean(axis=0) for c in colours])


def hue_order_correlation(concepts: dict, labels, colours=COLOURS) -> float:
    """Is the colour arrangement a hue ring? Pearson correlation, over the 15 pairs of colours, between
    the distance of their centroids in PB space and their chord distance 2 sin(|dpsi| / 2) on the hue
    circle. 1: the centroids lie on a circle in hue order (the paper's Fig. 13b); ~0: no relation."""
    from ..interactions import HUES_DEG

    c = colour_centroids(concepts, labels, colours)
    psi = np.radians([HUES_DEG[k] for k in colours])
    iu = np.triu_indices(len(colours), 1)
    d_pb = np.linalg.norm(c[:, None] - c[None], axis=-1)[iu]
    d_hue = 2 * np.abs(np.sin((psi[:, None] - psi[None]) / 2))[iu]
    return float(np.corrcoef(d_pb, d_hue)[0, 1])
