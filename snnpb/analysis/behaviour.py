"""Behaviour maps: one object at a given distance, direction and hue -> wheel speeds (Figs. 9-11).

The network sees the retina of a single object (`see_polar` with K = 1); its wheel speeds are
`SNNPB.wheel_speeds` (decoded, clipped to [-1, 1]). The teacher's are Eq. (1)-(6) with the true
distance and bearing. Directions are bearings in degrees, + = left (object to the robot's left).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..interactions import HUES_DEG, OFFSETS_DEG, as_interaction
from ..teacher import MOVETO_GOAL, teacher_speeds
from ..vision import RetinaConfig, see_polar
from ..world import WorldConfig

DIRECTIONS_DEG = np.linspace(-54.0, 54.0, 19)  # 19 directions, 6 deg apart, object fully in view (Fig. 10)
HUES_40_DEG = np.arange(40) * 9.0  # 40 hues, 9 deg apart (Fig. 10)
MAP_DISTANCE = 90.0  # cm: the object's distance in Figs. 10, 11 and 20


def one_object_vi(
    r,
    theta_deg,
    hue_deg,
    visual_code: str = "hue",
    world: WorldConfig = WorldConfig(),
    retina: RetinaConfig = RetinaConfig(),
) -> torch.Tensor:
    """(N, N_VI) encoded retina of one object; r [cm], theta_deg [deg, + = left], hue_deg broadcast to (N,)."""
    r, theta, hue = np.broadcast_arrays(np.asarray(r, float), np.radians(theta_deg), np.radians(hue_deg))
    r, theta, hue = (a.reshape(-1, 1) for a in (r, theta, hue))  # (N, 1): K = 1 object
    ret = see_polar(r, theta, hue, np.ones_like(r, dtype=bool), world, retina)
    return torch.as_tensor(ret.encode(visual_code), dtype=torch.float32)


def network_speeds(model, u, r, theta_deg, hue_deg) -> np.ndarray:
    """(*shape, 2) network (vL, vR) for one object at the broadcast grid (r, theta_deg, hue_deg)."""
    shape = np.broadcast_shapes(np.shape(r), np.shape(theta_deg), np.shape(hue_deg))
    vi = one_object_vi(r, theta_deg, hue_deg, model.config.visual_code).to(model.w_h_vi.dtype)
    speeds = model.wheel_speeds(vi, torch.as_tensor(u, dtype=model.w_h_vi.dtype))
    return speeds.numpy().astype(np.float64).reshape(*shape, 2)


def teacher_map(label: str, directions_deg, distances) -> np.ndarray:
    """(n_dir, n_dist, 2) teacher (vL, vR) of an interaction, Eq. (1)-(6), on a direction x distance grid."""
    it = as_interaction(label)
    theta, r = np.meshgrid(np.radians(directions_deg), np.asarray(distances, float), indexing="ij")
    return teacher_speeds(r.ravel(), theta.ravel(), np.full(r.size, it.is_moveto), it.offset).reshape(*r.shape, 2)


def moveto_extrapolation(directions_deg, r: float = MOVETO_GOAL) -> np.ndarray:
    """vR of the 'extrapolation' line of Fig. 9(a): Eq. (3)-(4) with r = 35 put into the r >= 36 branch."""
    theta = np.radians(np.asarray(directions_deg, float))
    return np.clip(0.25 * theta + 0.0045 * r + 0.158, -1.0, 1.0)


@dataclass
class BehaviourMap:
    """Wheel speeds on a direction x distance grid for one interaction and one object hue."""

    label: str
    hue_deg: float
    directions_deg: np.ndarray  # (n_dir,)
    distances: np.ndarray  # (n_dist,) [cm]
    network: np.ndarray  # (n_dir, n_dist, 2) (vL, vR)
    teacher: np.ndarray  # (n_dir, n_dist, 2) (vL, vR), Eq. (1)-(6)

    @property
    def error(self) -> np.ndarray:
        """(n_dir, n_dist, 2) network - teacher."""
        return self.network - self.teacher


def behaviour_map(
    net, label: str, directions_deg=DIRECTIONS_DEG, distances=(40, 60, 80, 100, 120), hue_deg: float | None = None
) -> BehaviourMap:
    """Fig. 9: network against teacher for interaction `label` (recognised concept vector of `net`,
    an AnalysedNetwork) with one object of hue `hue_deg` (default: the target's colour)."""
    it = as_interaction(label)
    hue = HUES_DEG[it.colour] if hue_deg is None else float(hue_deg)
    directions_deg, distances = np.asarray(directions_deg, float), np.asarray(distances, float)
    th, rr = np.meshgrid(directions_deg, distances, indexing="ij")
    return BehaviourMap(
        label=it.label,
        hue_deg=hue,
        directions_deg=directions_deg,
        distances=distances,
        network=network_speeds(net.model, net.u(it.label), rr, th, hue),
        teacher=teacher_map(it.label, directions_deg, distances),
    )


def hue_direction_map(
    net, label: str, hues_deg=HUES_40_DEG, directions_deg=DIRECTIONS_DEG, distance: float = MAP_DISTANCE
) -> np.ndarray:
    """Fig. 10: (n_hue, n_dir, 2) network (vL, vR) for one object of each hue at each direction."""
    hh, th = np.meshgrid(np.asarray(hues_deg, float), np.asarray(directions_deg, float), indexing="ij")
    return network_speeds(net.model, net.u(label), np.full(hh.shape, float(distance)), th, hh)


def offset_direction_maps(
    net, colour: str = "cyan", directions_deg=DIRECTIONS_DEG, distance: float = MAP_DISTANCE
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Fig. 11: {offset_deg: (network (n_dir, 2), teacher (n_dir, 2))} for orientto-<colour><offset>."""
    out = {}
    for off in OFFSETS_DEG:
        bm = behaviour_map(net, f"orientto-{colour}{off:+d}", directions_deg, [distance])
        out[off] = (bm.network[:, 0], bm.teacher[:, 0])
    return out


def turning_slopes(speeds: np.ndarray, directions_deg=DIRECTIONS_DEG, wheel: int = 1) -> np.ndarray:
    """(n_hue,) least-squares slope of a wheel's speed against direction [cm/step per rad] for each hue
    of a hue_direction_map (n_hue, n_dir, 2). Positive: the robot turns toward the object (the
    teacher's orientto slope is 0.5); negative: it turns away."""
    return np.polyfit(np.radians(np.asarray(directions_deg, float)), speeds[..., wheel].T, 1)[0]


def slope_peak_hue(slopes: np.ndarray, hues_deg=HUES_40_DEG) -> float:
    """Hue [deg, 0-360) where the slopes peak: the angle of their first circular Fourier component."""
    return float(np.degrees(np.angle((slopes * np.exp(1j * np.radians(np.asarray(hues_deg, float)))).sum())) % 360)


def settling_direction(directions_deg, v) -> float:
    """First direction [deg] where v crosses zero upward (linear interpolation); nan if it never does."""
    d, v = np.asarray(directions_deg, float), np.asarray(v, float)
    k = np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0))
    if len(k) == 0:
        return float("nan")
    k = k[0]
    return float(d[k] - v[k] * (d[k + 1] - d[k]) / (v[k + 1] - v[k]))


def hue_gap_deg(a, b):
    """Signed smallest difference a - b between hues [deg], in [-180, 180)."""
    return (np.asarray(a, float) - b + 180.0) % 360.0 - 180.0
