"""What the VR nodes encode: activity against one object's distance, direction and hue (Figs. 17-20).

The paper finds two kinds of VR node in its network: a few that code the distance to any object
whatever its colour (its #1 and #8, recruited by moveto for approaching and stopping) and ten
whose activity is a sinusoid of the object's hue, shifted with its direction (colour-selective,
direction-sensitive "Braitenberg sensors"). `classify_distance_nodes` finds the first kind;
`orientto_components` splits an orientto mapping into the paper's three reusable parts (Fig. 19).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..interactions import COLOURS, HUES_DEG
from .behaviour import DIRECTIONS_DEG, HUES_40_DEG, MAP_DISTANCE, one_object_vi

SIX_HUES_DEG = np.array([HUES_DEG[c] for c in COLOURS])
DISTANCES = np.arange(30.0, 130.1, 2.5)  # cm: from just inside moveto's goal (35 cm) to the far objects


def vr_activity(model, r, theta_deg, hue_deg) -> np.ndarray:
    """(*shape, N_VR) VR activity (Eq. 7) for one object on the broadcast grid (r, theta_deg, hue_deg)."""
    shape = np.broadcast_shapes(np.shape(r), np.shape(theta_deg), np.shape(hue_deg))
    vi = one_object_vi(r, theta_deg, hue_deg, model.config.visual_code).to(model.w_h_vi.dtype)
    with torch.no_grad():
        vr = model.sem_net(vi)
    return vr.numpy().astype(np.float64).reshape(*shape, -1)


def vr_hue_direction(
    model, hues_deg=HUES_40_DEG, directions_deg=DIRECTIONS_DEG, distance: float = MAP_DISTANCE
) -> np.ndarray:
    """Fig. 20: (n_hue, n_dir, N_VR) VR activity, 40 hues x 19 directions at 90 cm."""
    hh, th = np.meshgrid(np.asarray(hues_deg, float), np.asarray(directions_deg, float), indexing="ij")
    return vr_activity(model, np.full(hh.shape, float(distance)), th, hh)


def vr_distance_profiles(model, distances=DISTANCES, directions_deg=(0.0,), hues_deg=SIX_HUES_DEG) -> np.ndarray:
    """(n_dist, n_dir, n_hue, N_VR) VR activity against distance (Figs. 17-18)."""
    rr, th, hh = np.meshgrid(
        np.asarray(distances, float), np.asarray(directions_deg, float), np.asarray(hues_deg, float), indexing="ij"
    )
    return vr_activity(model, rr, th, hh)


NEAR_DIRECTIONS_DEG = (-12.0, 0.0, 12.0)  # where moveto's target lies in the final approach
TWELVE_HUES_DEG = np.arange(0.0, 360.0, 30.0)


@dataclass(frozen=True)
class DistanceThresholds:
    """When a VR node counts as a distance code (one object at NEAR_DIRECTIONS_DEG, twelve hues, 30-130 cm)."""

    min_share: float = 0.25  # distance alone (the direction- and hue-mean profile) explains >= a quarter
    # of the node's variance over the distance x direction x hue grid
    min_swing: float = 0.2  # and that mean profile changes by >= 0.2 (of tanh's range 2) from 30 to 130 cm


@dataclass
class DistanceCoding:
    distances: np.ndarray  # (n_dist,)
    profiles: np.ndarray  # (n_dist, n_dir, n_hue, N_VR) activity
    mean_profile: np.ndarray  # (n_dist, N_VR) mean over directions and hues
    share: np.ndarray  # (N_VR,) variance share of the mean profile (a main effect of distance)
    swing: np.ndarray  # (N_VR,) max - min of the mean profile
    steepest_at: np.ndarray  # (N_VR,) distance [cm] where the mean profile changes fastest
    nodes: list[int]  # the distance-coding nodes
    thresholds: DistanceThresholds


def classify_distance_nodes(
    model,
    distances=DISTANCES,
    directions_deg=NEAR_DIRECTIONS_DEG,
    hues_deg=TWELVE_HUES_DEG,
    thresholds: DistanceThresholds = DistanceThresholds(),
) -> DistanceCoding:
    """Which VR nodes code the distance of an object ahead, largely whatever its colour and direction."""
    d = np.asarray(distances, float)
    prof = vr_distance_profiles(model, d, directions_deg, hues_deg)  # (n_dist, n_dir, n_hue, N_VR)
    mean = prof.mean(axis=(1, 2))  # (n_dist, N_VR)
    total = prof.var(axis=(0, 1, 2))
    share = np.where(total > 1e-12, mean.var(axis=0) / np.maximum(total, 1e-12), 0.0)
    swing = mean.max(axis=0) - mean.min(axis=0)
    steepest = d[np.abs(np.gradient(mean, d, axis=0)).argmax(axis=0)]
    t = thresholds
    nodes = [int(k) for k in np.flatnonzero((share >= t.min_share) & (swing >= t.min_swing))]
    return DistanceCoding(d, prof, mean, share, swing, steepest, nodes, t)


def orientto_components(
    net,
    fits,
    colour: str,
    offset_deg: float,
    hues_deg=HUES_40_DEG,
    directions_deg=DIRECTIONS_DEG,
    distance: float = MAP_DISTANCE,
    wheel: int = 1,
) -> dict[str, np.ndarray]:
    """Fig. 19: the wheel speed of orientto-<colour><offset> split into the paper's three reusable parts.

    With Eq. (23), sC_wj = a_j sin(psi_tau - b_j) + A_j phi + B_j (a, b averaged over the five offsets
    as one complex amplitude a e^{ib}), so vR = sum_j sC_wj [1, VR]_j splits into
        common = sum_j B_j [1, VR]_j,   offset = phi sum_j A_j [1, VR]_j,
        target = sum_j a_j sin(psi_tau - b_j) [1, VR]_j,
    each (n_hue, n_dir) over the object's hue and direction at `distance`. Also returns their sum
    ('model') and the network's own output for the recognised concept vector ('network'), which
    may be an untrained combination; phi in degrees as in fits.A.
    """
    from ..interactions import HUES_DEG as _HUES
    from .behaviour import hue_direction_map

    vr = vr_hue_direction(net.model, hues_deg, directions_deg, distance)  # (n_hue, n_dir, N_VR)
    vrb = np.concatenate([np.ones(vr.shape[:-1] + (1,)), vr], axis=-1)  # with the bias unit
    z = (fits.a[:5, wheel] * np.exp(1j * fits.b[:5, wheel])).mean(axis=0)  # (1 + N_VR,) mean complex amplitude
    psi = np.radians(_HUES[colour])
    target_w = np.abs(z) * np.sin(psi - np.angle(z))
    parts = {"common": vrb @ fits.B[wheel], "offset": offset_deg * (vrb @ fits.A[wheel]), "target": vrb @ target_w}
    parts["model"] = parts["common"] + parts["offset"] + parts["target"]
    label = f"orientto-{colour}{int(offset_deg):+d}"
    parts["network"] = hue_direction_map(net, label, hues_deg, directions_deg, distance)[..., wheel]
    return parts
