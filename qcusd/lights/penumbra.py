"""A light's angular size from the penumbra at a marked shadow edge (its softness; UsdLux
DistantLight ``angle``).

A light of angular diameter θ seen past an occluder edge at distance D casts a penumbra whose
width, across the shadow ray, is D·θ. For a uniform disc the visible fraction of the disc as the
edge sweeps across it is the circular-segment area f(t) = (acos t − t√(1 − t²))/π (t in disc
radii from the centre), so the 10–90 % rise covers 2·0.68705 radii: 0.68705·θ·D. The width is
measured on the receiver between the profile's 10 % and 90 % points and projected perpendicular
to the light direction (the receiver cuts the penumbra wedge obliquely). The plate's own blur
widens every edge: ``blur_px`` (the 10–90 % width of a sharp edge in the plate, e.g. a printed
line) is removed in quadrature; without it the angle is an upper bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qcusd.exceptions import QcusdError

#: the 10–90 % rise of a uniform disc's occlusion, as a fraction of the disc's diameter
DISC_10_90 = 0.6870488261325405
#: profile sampling: step (px), parallel lines averaged (offsets in px across the profile)
STEP_PX = 0.25
OFFSETS_PX = (-1.5, -0.75, 0.0, 0.75, 1.5)
#: each end's plateau: this fraction of the profile
PLATEAU = 0.2


def _bilinear(img: np.ndarray, q: np.ndarray) -> np.ndarray:
    h, w = img.shape
    q = q - 0.5  # pixel centres at +0.5
    x = np.clip(q[:, 0], 0.0, w - 1.000001)
    y = np.clip(q[:, 1], 0.0, h - 1.000001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    return ((1 - fx) * (1 - fy) * img[y0, x0] + fx * (1 - fy) * img[y0, x0 + 1]
            + (1 - fx) * fy * img[y0 + 1, x0] + fx * fy * img[y0 + 1, x0 + 1])


@dataclass(frozen=True)
class EdgeProfile:
    """The 10–90 % rise of a profile from the dark side to the lit side: its width in pixels along
    the marked segment and the plate positions of the 10 % and 90 % points."""

    width_px: float
    p10: np.ndarray
    p90: np.ndarray
    dark: float
    lit: float


def edge_profile(luminance: np.ndarray, a, b) -> EdgeProfile:
    """The edge crossed by the segment a → b (plate pixels, either end in the shadow) in a
    luminance image (H, W): plateaus are the medians of each end's PLATEAU fraction, the level is
    made monotone from the dark end, averaged over parallel lines OFFSETS_PX apart."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    length = float(np.linalg.norm(b - a))
    if not length >= 8.0:
        raise QcusdError(f"--penumbra: a segment of {length:.3g} px (expected at least 8 px across the edge)")
    u = (b - a) / length
    perp = np.array([-u[1], u[0]])
    t = np.arange(0.0, length + 1e-9, STEP_PX)
    vals = np.mean([_bilinear(luminance, a[None] + t[:, None] * u[None] + o * perp[None]) for o in OFFSETS_PX], 0)
    k = max(int(len(t) * PLATEAU), 1)
    first, last = float(np.median(vals[:k])), float(np.median(vals[-k:]))
    if first > last:  # walk from the dark end
        vals, t, a, u = vals[::-1], t[::-1], b, -u
        t = length - t
        first, last = last, first
    if not last > first * 1.05 + 1e-6:
        raise QcusdError(f"--penumbra: no shadow edge along the segment (the ends' levels {first:.3g} and "
                         f"{last:.3g} differ by less than 5 %)")
    level = np.maximum.accumulate((vals - first) / (last - first))
    t10, t90 = float(np.interp(0.1, level, t)), float(np.interp(0.9, level, t))
    return EdgeProfile(t90 - t10, a + t10 * u, a + t90 * u, first, last)


def angular_diameter(p10_world, p90_world, direction, distance: float, *, width_px: float = 0.0,
                     blur_px: float = 0.0) -> float:
    """The light's angular diameter (degrees) from the 10 % and 90 % points of its penumbra on the
    receiver (world), the light ``direction`` and the occluder-to-shadow ``distance``; with the
    plate's ``blur_px`` removed in quadrature from the profile's ``width_px``."""
    if not (np.isfinite(distance) and distance > 0):
        raise QcusdError(f"penumbra: occluder-to-shadow distance {distance} (expected > 0)")
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    delta = np.asarray(p90_world, np.float64) - np.asarray(p10_world, np.float64)
    across = float(np.linalg.norm(delta - (delta @ d) * d))
    if blur_px > 0 and width_px > 0:
        across *= math.sqrt(max(width_px ** 2 - blur_px ** 2, 0.0)) / width_px
    return math.degrees(across / (DISC_10_90 * distance))
