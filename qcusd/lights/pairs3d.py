"""A directional light from shadow correspondences whose points lie on the shot's proxies (Ch. 8.2
in 3-D).

The book finds the light from the pairs' image lines (qcusd.lights.correspondences), which must
guess whether the lines are parallel or meet in a vanishing point. When both points of a pair
lie on measured geometry (a depth map, a fitted plane, a gprim proxy), the shadow ray itself is
known: from the shadow point S_k toward the occluder point O_k, toward the light. The light
direction is the length-weighted mean of those unit vectors (long pairs are better measured),
i.e. the normalised sum of O_k − S_k, and each pair's angle from it is its residual.

An occluder point usually sits on a silhouette, where a depth sensor has no data and the pixel
may see past the edge onto the background: :func:`probe_point` takes the front-most proxy
points within a few pixels of an occluder click (an occluding edge is the nearer surface), their
median; a shadow click takes its own pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qcusd.exceptions import QcusdError

#: pixels searched around a clicked point without proxy data, and the depth band (relative)
#: around the nearest point that counts as the front surface
PROBE_RADIUS = 4
FRONT_BAND = 0.03


def probe_point(position: np.ndarray, depth: np.ndarray, x: float, y: float, radius: int = 0):
    """The proxy point under plate position (x, y) from a G-buffer's ``position`` (H, W, 3) and
    view ``depth`` (H, W; inf/NaN where no proxy). ``radius`` 0: the pixel's own point; else (an
    occluder's silhouette, where the pixel may see past the edge) the median of the front-most
    points (within FRONT_BAND of the nearest depth) within ``radius`` pixels. None when there is
    none."""
    h, w = depth.shape
    ix, iy = int(np.floor(x)), int(np.floor(y))
    if not (0 <= ix < w and 0 <= iy < h):
        return None
    if radius <= 0:
        ok = np.isfinite(depth[iy, ix]) and np.all(np.isfinite(position[iy, ix]))
        return position[iy, ix].astype(np.float64) if ok else None
    ys, xs = slice(max(iy - radius, 0), min(iy + radius + 1, h)), slice(max(ix - radius, 0), min(ix + radius + 1, w))
    z = depth[ys, xs]
    ok = np.isfinite(z)
    if not ok.any():
        return None
    front = ok & (z <= np.min(z[ok]) * (1.0 + FRONT_BAND))
    return np.median(position[ys, xs][front].astype(np.float64), axis=0)


@dataclass(frozen=True)
class Fit3D:
    """The light direction (world, unit, toward the light) from 3-D pairs, each pair's angle from
    it and their RMS (degrees), and the pairs' occluder-to-shadow distances (world units)."""

    direction: np.ndarray
    deviations_deg: np.ndarray
    rms_deg: float
    distances: np.ndarray

    def as_dict(self) -> dict:
        return {"direction_world": [float(v) for v in self.direction],
                "deviations_deg": [float(v) for v in self.deviations_deg], "rms_deg": self.rms_deg,
                "occluder_to_shadow": [float(v) for v in self.distances]}


def light_from_3d_pairs(occluders, shadows) -> Fit3D:
    """The light from world occluder points O_k and their shadow points S_k (N, 3), N ≥ 2."""
    o = np.asarray(occluders, np.float64).reshape(-1, 3)
    s = np.asarray(shadows, np.float64).reshape(-1, 3)
    if o.shape != s.shape or len(o) < 2:
        raise QcusdError(f"{len(o)} 3-D correspondence(s): expected at least 2 occluder:shadow pairs")
    v = o - s
    dist = np.linalg.norm(v, axis=1)
    if np.any(dist < 1e-12):
        k = int(np.argmin(dist))
        raise QcusdError(f"correspondence {k}: occluder and shadow are the same 3-D point (expected the occluder "
                         "above its shadow)")
    total = v.sum(0)  # Σ |v_k| · v_k/|v_k|: the length-weighted mean direction
    if np.linalg.norm(total) < 1e-12 * dist.sum():
        raise QcusdError("3-D correspondences point in opposite directions (expected one light)")
    d = total / np.linalg.norm(total)
    dev = np.degrees(np.arccos(np.clip((v / dist[:, None]) @ d, -1.0, 1.0)))
    return Fit3D(d, dev, float(np.sqrt(np.mean(dev ** 2))), dist)
