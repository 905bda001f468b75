"""The second-order weights over the target hues: a sin(psi - b) + c, and c = A phi + B (Figs. 14-16).

Paper, Eq. (23): for a fixed interaction type and offset, the weight sC_ij of every recognised
concept vector, taken over the six target hues psi_tau, is fitted by a_ij sin(psi_tau - b_ij) + c_ij
with the Levenberg-Marquardt method; for orientto, the function offset c_ij is then regressed on the
offset phi: c_ij = A_ij phi + B_ij. The fits say which VR node does what:

    target-relevant   sC_ij follows a sinusoid over hue (high R) with a large amplitude a
    offset-relevant   c_ij moves along a line with phi (|A| large, the line fits)
    moveto-specific   moveto's sC_ij adds to both wheels alike (a forward drive) where orientto's do not

Indices: i = 0 left wheel, 1 right wheel (linear setups); j = 0 the bias unit of VR, j = 1..12 the
VR nodes #0..#11 (the paper numbers the VR nodes from 0 and leaves the bias out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit

from ..interactions import COLOURS, HUES_DEG, OFFSETS_DEG

GROUPS = tuple(f"orient{o:+d}" for o in OFFSETS_DEG) + ("moveto",)  # rows of the fit arrays
RIGHT, LEFT = 1, 0  # MO node of each wheel (linear setups)


def sinusoid(psi, a, b, c):
    """a sin(psi - b) + c, psi and b in radians (Eq. 23)."""
    return a * np.sin(np.asarray(psi) - b) + c


def fit_sinusoid(psi, y) -> tuple[float, float, float, float]:
    """Levenberg-Marquardt fit of y(psi) by a sin(psi - b) + c (scipy curve_fit, method 'lm').

    Returns (a, b, c, R) with a >= 0, b in (-pi, pi] and R the multiple correlation between y and
    the fit (sqrt of 1 - SS_res / SS_tot; 1 when y is constant). The start is the exact linear
    least-squares solution in (sin psi, cos psi, 1), so LM only polishes it.
    """
    psi, y = np.asarray(psi, float), np.asarray(y, float)
    basis = np.stack([np.sin(psi), np.cos(psi), np.ones_like(psi)], axis=1)
    (p, q, c0), *_ = np.linalg.lstsq(basis, y, rcond=None)  # p sin + q cos = a sin(psi - b)
    a0, b0 = np.hypot(p, q), np.arctan2(-q, p)
    if a0 < 1e-12:
        a, b, c = 0.0, 0.0, float(c0)
    else:
        (a, b, c), _ = curve_fit(sinusoid, psi, y, p0=(a0, b0, c0), method="lm")
    if a < 0:
        a, b = -a, b + np.pi
    b = float(np.angle(np.exp(1j * b)))  # wrap to (-pi, pi]
    ss_tot = ((y - y.mean()) ** 2).sum()
    ss_res = ((y - sinusoid(psi, a, b, c)) ** 2).sum()
    r = 1.0 if ss_tot <= 1e-30 else float(np.sqrt(max(0.0, 1.0 - ss_res / ss_tot)))
    return float(a), b, float(c), r


@dataclass
class SCFits:
    """sC of the recognised concept vectors and the Eq. (23) fits, for the groups GROUPS."""

    hues_deg: np.ndarray  # (6,) target hues, in COLOURS order
    sc: np.ndarray  # (6 groups, 6 colours, N_MO, 1 + N_VR)
    a: np.ndarray  # (6 groups, N_MO, 1 + N_VR) amplitude
    b: np.ndarray  # phase offset [rad]
    c: np.ndarray  # function offset
    r: np.ndarray  # multiple correlation of each fit
    A: np.ndarray  # (N_MO, 1 + N_VR) slope of c over the five offsets, per degree
    B: np.ndarray  # (N_MO, 1 + N_VR) intercept (c at phi = 0)
    r_line: np.ndarray  # (N_MO, 1 + N_VR) correlation |r| of the line c = A phi + B


def fit_offset_lines(c: np.ndarray, offsets_deg=OFFSETS_DEG):
    """c (5 offsets, ...) -> (A per degree, B, |Pearson r|) of c = A phi + B, elementwise over '...'."""
    phi = np.asarray(offsets_deg, float)
    pc = phi - phi.mean()
    cc = c - c.mean(axis=0)
    A = np.tensordot(pc, cc, axes=(0, 0)) / (pc**2).sum()
    B = c.mean(axis=0) - A * phi.mean()
    denom = np.sqrt((pc**2).sum() * (cc**2).sum(axis=0))
    r = np.where(denom > 1e-30, np.abs(np.tensordot(pc, cc, axes=(0, 0))) / np.maximum(denom, 1e-30), 0.0)
    return A, B, r


def fit_sc(net) -> SCFits:
    """Fit Eq. (23) to every sC_ij of an AnalysedNetwork (linear motor code only)."""
    if net.model.config.motor_code != "linear":
        raise ValueError("the sC fits read MO nodes as wheels: use a linear-motor setup")
    psi = np.radians([HUES_DEG[c] for c in COLOURS])
    labels = [[f"orientto-{c}{o:+d}" for c in COLOURS] for o in OFFSETS_DEG] + [[f"moveto-{c}" for c in COLOURS]]
    sc = np.stack(
        [
            np.stack([net.model.second_order_weights(net.u(lab)).detach().numpy().astype(np.float64) for lab in row])
            for row in labels
        ]
    )  # (6, 6, N_MO, 13)
    shape = sc.shape[:1] + sc.shape[2:]
    a, b, c, r = (np.zeros(shape) for _ in range(4))
    for g in range(sc.shape[0]):
        for i in range(sc.shape[2]):
            for j in range(sc.shape[3]):
                a[g, i, j], b[g, i, j], c[g, i, j], r[g, i, j] = fit_sinusoid(psi, sc[g, :, i, j])
    A, B, r_line = fit_offset_lines(c[: len(OFFSETS_DEG)])
    return SCFits(np.degrees(psi), sc, a, b, c, r, A, B, r_line)


@dataclass(frozen=True)
class RoleThresholds:
    """When a VR node counts as target-, offset- or moveto-relevant. Weights are in sC units: an sC
    change of 0.05 changes a wheel speed by up to 0.05 cm/step (|VR| < 1), about a tenth of the
    teacher's orientto speeds at 60 deg off target (0.5 x 1.05 rad ~ 0.5)."""

    wheel: int = RIGHT  # MO node the target and offset tests read (the paper shows the right wheel)
    target_min_r: float = 0.85  # mean R of the orientto sinusoid fits over the five offsets; a fit to
    # pure noise on six hues (3 parameters) reaches R > 0.85 with probability ~0.15, so one lucky fit is not enough
    target_min_amplitude: float = 0.05  # mean orientto amplitude a: the node's hue tuning moves vR by >= 0.05
    offset_min_r: float = 0.95  # |r| of the line c = A phi + B over the five offsets (paper: 0.98)
    offset_min_swing: float = 0.05  # |A| x 60 deg: c changes by >= 0.05 between phi = -30 and +30
    moveto_min_forward: float = 0.1  # |forward drive of moveto - that of orientto| >= 0.1, where the forward
    # drive of node j is the hue mean of (sC_Lj + sC_Rj) / 2: what the node adds to both wheels alike (orientto: ~0)


@dataclass
class NodeRoles:
    """Classification of the VR nodes (indices 0..N_VR-1 = the paper's #0..#11; the bias unit excluded)."""

    thresholds: RoleThresholds
    target: list[int]
    offset: list[int]
    moveto: list[int]
    target_r: np.ndarray  # (N_VR,) mean orientto R
    target_amplitude: np.ndarray  # (N_VR,) mean orientto a
    offset_swing: np.ndarray  # (N_VR,) |A| x 60 deg
    offset_r: np.ndarray  # (N_VR,) |r| of the c-phi line
    moveto_forward: np.ndarray  # (N_VR,) forward drive of moveto minus that of orientto (signed)

    def counts(self) -> dict:
        return {"target": len(self.target), "offset": len(self.offset), "moveto": len(self.moveto)}

    def table(self) -> list[dict]:
        """One row per VR node with its scores and roles."""
        rows = []
        for k in range(len(self.target_r)):
            rows.append(
                {
                    "node": k,
                    "R (hue)": self.target_r[k],
                    "a": self.target_amplitude[k],
                    "|A| x 60deg": self.offset_swing[k],
                    "r (c~phi)": self.offset_r[k],
                    "forward (moveto)": self.moveto_forward[k],
                    "roles": ",".join(
                        n
                        for n, s in (("target", self.target), ("offset", self.offset), ("moveto", self.moveto))
                        if k in s
                    ),
                }
            )
        return rows


def classify_nodes(fits: SCFits, thresholds: RoleThresholds = RoleThresholds()) -> NodeRoles:
    """Target-, offset- and moveto-relevant VR nodes from the Eq. (23) fits (see RoleThresholds)."""
    t, w, n_off = thresholds, thresholds.wheel, len(OFFSETS_DEG)
    target_r = fits.r[:n_off, w, 1:].mean(axis=0)
    target_a = fits.a[:n_off, w, 1:].mean(axis=0)
    swing = np.abs(fits.A[w, 1:]) * 60.0
    off_r = fits.r_line[w, 1:]
    forward = fits.sc[..., [LEFT, RIGHT], 1:].mean(axis=(1, 2))  # (6 groups, N_VR): hue mean of (sC_L + sC_R) / 2
    diff = forward[-1] - forward[:n_off].mean(axis=0)  # (N_VR,) moveto minus orientto
    idx = np.arange(len(target_r))
    return NodeRoles(
        thresholds=t,
        target=[int(k) for k in idx[(target_r >= t.target_min_r) & (target_a >= t.target_min_amplitude)]],
        offset=[int(k) for k in idx[(off_r >= t.offset_min_r) & (swing >= t.offset_min_swing)]],
        moveto=[int(k) for k in idx[np.abs(diff) >= t.moveto_min_forward]],
        target_r=target_r,
        target_amplitude=target_a,
        offset_swing=swing,
        offset_r=off_r,
        moveto_forward=diff,
    )
