"""The robot's 9-sector retina and its hue and RGB encodings (book/choices.md, Vision).

Paper, "Robot and Environment" and "Three Network Training Setups": the 120 degree view is cut
into nine vertical strips; each strip reports how much of it is covered by coloured patches and
the dominant colour there. The basic network encodes a strip as (fraction, cos H, sin H), 27
values; the RGB variant as (fraction, R, G, B), 36 values.

The image is that of a pinhole-like camera at the robot's centre, `camera_height` above the floor.
An object at distance d spans bearings theta +- asin(R / d) and, vertically, from atan(h / d)
below the horizon to atan((H - h) / d) above it, so a nearer object is wider and taller. A
nearer object hides a farther one where they overlap horizontally. Everything is analytic and
vectorised over arenas: the bearing axis is cut at the strip edges and at every object's edges,
and each elementary piece is given to the nearest object covering it.

Sector order: sector 0 is the leftmost strip (bearings +46.7 to +60 degrees), sector 8 the
rightmost, so a retina drawn left to right looks like the robot's view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .world import FIELD_OF_VIEW, Scene, WorldConfig, relative_polar


@dataclass(frozen=True)
class RetinaConfig:
    """The camera. Angles in radians, lengths in cm."""

    field_of_view: float = FIELD_OF_VIEW  # horizontal field, 120 degrees centred on the heading (paper)
    n_sectors: int = 9  # vertical strips (paper)
    vertical_field: float = np.radians(
        90.0
    )  # vertical field of the camera (a prototype's value, book/choices.md, Vision)
    camera_height: float = 7.0  # camera above the floor: half the robot's 14 cm height (book/choices.md, Vision)
    coverage: str = "area"  # "area": strip area covered (book/choices.md, Vision); "angular": angular width only

    def __post_init__(self):
        if self.coverage not in ("area", "angular"):
            raise ValueError(f"coverage must be 'area' or 'angular', got {self.coverage!r}")

    @property
    def sector_width(self) -> float:
        return self.field_of_view / self.n_sectors

    def sector_centres(self) -> np.ndarray:
        """(n_sectors,) bearing of each strip's centre [rad], left (+) to right (-)."""
        half = self.field_of_view / 2
        return half - self.sector_width * (np.arange(self.n_sectors) + 0.5)


@dataclass
class Retina:
    """What N robots see. fraction (N, S) in [0, 1]; hue (N, S) [rad] of the dominant object
    (0 where a strip is empty); dominant (N, S) int index of that object, -1 where empty."""

    fraction: np.ndarray  # (N, S)
    hue: np.ndarray  # (N, S)
    dominant: np.ndarray  # (N, S)

    @property
    def empty(self) -> np.ndarray:
        return self.dominant < 0

    def encode(self, code: str = "hue") -> np.ndarray:
        """(N, 3S) hue code or (N, 4S) RGB code, sector-major: [f, cos H, sin H] or [f, R, G, B]."""
        if code == "hue":
            return hue_code(self.fraction, self.hue, self.empty)
        if code == "rgb":
            return rgb_code(self.fraction, self.hue, self.empty)
        raise ValueError(f"unknown visual code {code!r}; valid codes: 'hue', 'rgb'")


def vertical_extent(distance: np.ndarray, world: WorldConfig, retina: RetinaConfig) -> np.ndarray:
    """Angle an object at `distance` spans vertically [rad], clipped to the vertical field."""
    half = retina.vertical_field / 2
    d = np.maximum(distance, 1e-9)
    below = np.minimum(np.arctan(retina.camera_height / d), half)
    above = np.minimum(np.arctan((world.object_height - retina.camera_height) / d), half)
    return below + above


def see(
    pose: np.ndarray, scene: Scene, world: WorldConfig = WorldConfig(), retina: RetinaConfig = RetinaConfig()
) -> Retina:
    """The retina of N robots at pose (N, 3) [x, y, heading] looking at the scene's objects."""
    r, theta = relative_polar(pose, scene.positions)  # (N, K) each
    return see_polar(r, theta, scene.hues, scene.present, world, retina)


def see_polar(
    r, theta, hues, present, world: WorldConfig = WorldConfig(), retina: RetinaConfig = RetinaConfig()
) -> Retina:
    """The retina from objects given by distance r (N, K) [cm] and bearing theta (N, K) [rad]."""
    r, theta, hues = (np.asarray(a, dtype=np.float64) for a in (r, theta, hues))
    present = np.asarray(present, dtype=bool)
    n, k = r.shape
    s = retina.n_sectors
    half_fov = retina.field_of_view / 2
    half_width = np.arcsin(np.clip(world.object_radius / np.maximum(r, 1e-9), 0.0, 1.0))  # (N, K)
    lo = np.clip(theta - half_width, -half_fov, half_fov)  # (N, K)
    hi = np.clip(theta + half_width, -half_fov, half_fov)
    if retina.coverage == "area":
        extent = vertical_extent(r, world, retina)  # (N, K)
    else:
        extent = np.full_like(r, retina.vertical_field)

    # Cut the bearing axis at strip edges and object edges; pieces between cuts are elementary.
    edges = np.linspace(-half_fov, half_fov, s + 1)  # (S+1,) ascending
    cuts = np.sort(np.concatenate([np.broadcast_to(edges, (n, s + 1)), lo, hi], axis=1), axis=1)  # (N, C)
    width = np.diff(cuts, axis=1)  # (N, C-1)
    mid = 0.5 * (cuts[:, 1:] + cuts[:, :-1])  # (N, C-1)
    covers = present[:, None, :] & (lo[:, None, :] < mid[..., None]) & (mid[..., None] < hi[:, None, :])  # (N, C-1, K)
    nearest = np.argmin(np.where(covers, r[:, None, :], np.inf), axis=2)  # (N, C-1)
    visible = covers.any(axis=2) & (width > 0)  # (N, C-1)
    piece_extent = np.take_along_axis(extent, nearest, axis=1)  # (N, C-1)
    area = np.where(visible, width * piece_extent, 0.0)  # (N, C-1) solid-angle-like area
    ascending = np.clip(((mid + half_fov) / retina.sector_width).astype(int), 0, s - 1)
    sector = s - 1 - ascending  # (N, C-1): sector 0 is the leftmost strip
    flat = (np.arange(n)[:, None] * s + sector) * k + nearest  # (N, C-1)
    per_object = np.bincount(flat.ravel(), weights=area.ravel(), minlength=n * s * k).reshape(n, s, k)  # (N, S, K)

    total = per_object.sum(axis=2)  # (N, S)
    fraction = np.minimum(total / (retina.sector_width * retina.vertical_field), 1.0)
    dominant = np.where(total > 0, np.argmax(per_object, axis=2), -1)  # (N, S)
    hue = np.where(dominant >= 0, np.take_along_axis(hues, np.maximum(dominant, 0), axis=1), 0.0)  # (N, S)
    return Retina(fraction=fraction, hue=hue, dominant=dominant)


def hue_to_rgb(hue: np.ndarray) -> np.ndarray:
    """(..., 3) RGB in [0, 1] of hues [rad] at full saturation and value (HSV -> RGB)."""
    h = np.degrees(np.asarray(hue, dtype=np.float64)) % 360.0
    channel = []
    for n in (5.0, 3.0, 1.0):  # R, G, B of the standard HSV formula with S = V = 1
        kk = (n + h / 60.0) % 6.0
        channel.append(1.0 - np.maximum(0.0, np.minimum(np.minimum(kk, 4.0 - kk), 1.0)))
    return np.stack(channel, axis=-1)


def hue_code(fraction: np.ndarray, hue: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """(N, 3S): per sector [fraction, cos H, sin H]; an empty sector gives zeros for the colour."""
    colour = np.stack([np.cos(hue), np.sin(hue)], axis=-1) * ~empty[..., None]  # (N, S, 2)
    return np.concatenate([fraction[..., None], colour], axis=-1).reshape(fraction.shape[0], -1)


def rgb_code(fraction: np.ndarray, hue: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """(N, 4S): per sector [fraction, R, G, B]; an empty sector gives zeros for the colour."""
    colour = hue_to_rgb(hue) * ~empty[..., None]  # (N, S, 3)
    return np.concatenate([fraction[..., None], colour], axis=-1).reshape(fraction.shape[0], -1)


VISUAL_SIZES = {"hue": 27, "rgb": 36}  # length of each encoding for nine sectors
