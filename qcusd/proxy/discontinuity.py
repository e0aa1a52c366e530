"""Where neighbouring G-buffer samples belong to one continuous surface (Ch. 6.2, 10.1).

The book's proxies are only as good as their discontinuities, so two neighbouring samples must
never be differenced (for normals) or joined (by a proxy-mesh triangle) across a depth step.

The test, between samples P_a, P_b with eye vectors E_a, E_b (E toward the camera): split
ΔP = P_b − P_a into its part along the mean eye ray, |ΔP·E|, and its part across it. A
continuous surface inclined at angle θ from facing the camera gives along/across = tan θ; a
depth step gives a jump along the ray over a lateral spacing of one pixel footprint. The pair
is continuous iff

    |ΔP·E| ≤ max_slope · |ΔP − (ΔP·E) E|,

i.e. the surface the pair implies is inclined less than atan(max_slope) from the view (the
default 10 is 84.3°). It uses only positions and eye vectors, so it is the same for both
projections: for the orthographic camera it is |Δdepth| ≤ max_slope · (pixel spacing in world
units); for a pinhole of focal length f pixels it is, near the axis, a *relative* depth jump
|Δz| / z ≤ max_slope / f (a 1 % step at f = 1000 px is 10 and is the limit by default).
"""

from __future__ import annotations

import numpy as np

from ..algebra.vec import dot

__all__ = ["DEFAULT_MAX_SLOPE", "continuous_pair", "continuous_edges"]

DEFAULT_MAX_SLOPE = 10.0


def continuous_pair(pa: np.ndarray, pb: np.ndarray, ea: np.ndarray, eb: np.ndarray,
                    max_slope: float = DEFAULT_MAX_SLOPE) -> np.ndarray:
    """Bool (...) whether samples a and b (positions, eye vectors (..., 3)) are continuous.

    NaN positions are never continuous.
    """
    dp = pb - pa
    e = ea + eb  # twice the mean eye vector; |ΔP|² = along² + across² with ê = e/|e|
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        along2 = dot(dp, e) ** 2 / dot(e, e)
        across2 = np.maximum(dot(dp, dp) - along2, 0.0)
        return along2 <= (max_slope * max_slope) * across2


def continuous_edges(position: np.ndarray, eye: np.ndarray, valid: np.ndarray,
                     max_slope: float = DEFAULT_MAX_SLOPE) -> tuple[np.ndarray, np.ndarray]:
    """Continuity of every horizontal (H, W−1) and vertical (H−1, W) pixel-neighbour pair.

    ``cx[y, x]`` joins (x, y)–(x+1, y), ``cy[y, x]`` joins (x, y)–(x, y+1); both ends must be
    ``valid`` and pass :func:`continuous_pair`.
    """
    p = np.asarray(position, np.float64)
    e = np.asarray(eye, np.float64)
    cx = valid[:, :-1] & valid[:, 1:] & continuous_pair(p[:, :-1], p[:, 1:], e[:, :-1], e[:, 1:], max_slope)
    cy = valid[:-1, :] & valid[1:, :] & continuous_pair(p[:-1, :], p[1:, :], e[:-1, :], e[1:, :], max_slope)
    return cx, cy
