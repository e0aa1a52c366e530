"""Shadows on normal maps: the height along the line to the light (Akleman, Ch. 7.1).

"Computing Shadows with Normal Maps: [...] we do not know height. Therefore, to compute shading
position we simply draw a line from shading point to light. By assuming we know the height in
boundary, we take the discrete integral by walking from the boundary point along the line pixel
by pixel [...]. This integral gives us a height value. Then, the shading position [...] is
p_S = (i, j, z′)."

So a normal-map proxy has one height per light: z′ at pixel p is the height at the mask's
boundary where the image line from p toward the light leaves the shape (0 — the shape stands on
its plane there), minus the slope of the normal field integrated from p to that point. For a
conservative field (a real shape) every line gives the same height; for a hand-painted,
non-conservative one each light sees its own consistent shape, which is the book's point (an
"impossible" shape still casts and receives believable shadows).

The slope comes from the 2-D vector field of Ch. 6.4: a height field z = h(x, y) (x right, y up,
z toward the viewer) has normals ∝ (−h_x, −h_y, 1), so ∇h = −(n0/n2, n1/n2).
"""

from __future__ import annotations

import numpy as np

from ..light_kinds import light as light_geometry
from ..values import Camera
from .normalmap import vector_field

__all__ = ["light_path_height", "light_image_directions"]


def light_path_height(normals: np.ndarray, region: np.ndarray, toward: np.ndarray, *,
                      pixel_size: float | np.ndarray = 1.0, boundary_height: float = 0.0,
                      step: float = 0.5) -> np.ndarray:
    """z′ (H, W) of every pixel of ``region`` for one light (Ch. 7.1); NaN outside it.

    ``normals`` (H, W, 3) camera-space unit normals of the map; ``region`` (H, W) bool, the shape
    (its mask); ``toward`` (H, W, 2) or (2,), the image-plane direction toward the light at each
    pixel, (x right, y up), any length (zero = the light straight along the view: the height is
    the boundary's); ``pixel_size`` the world size of a pixel (scalar or (H, W)), which turns
    the dimensionless slope into world height. The walk goes in steps of ``step`` px (midpoint
    rule: the slope is taken halfway along each step, at the nearest pixel) until it leaves the
    region. Pixels whose normal has n2 ≤ 0 have no slope: a walk reaching one stops there and
    takes ``boundary_height`` (the shape's outline, where N ⊥ view). A walk that leaves through
    the image's edge has not met the boundary (the shape is cropped there): such pixels walk
    away from the light instead, to the boundary on the other side, when that one is in the
    image (the same height for a real shape).
    """
    region = np.asarray(region, bool)
    h, w = region.shape
    n0, n1 = vector_field(normals)  # = −∇h
    inside = region & np.isfinite(n0) & np.isfinite(n1)
    out = np.full((h, w), np.nan)
    ys, xs = np.nonzero(region)
    if ys.size == 0:
        return out
    u = np.broadcast_to(np.asarray(toward, np.float64), (h, w, 2))[ys, xs]
    length = np.hypot(u[:, 0], u[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(length[:, None] > 1e-12, u / length[:, None], 0.0)
    pix = np.broadcast_to(np.asarray(pixel_size, np.float64), (h, w))[ys, xs]
    acc, cropped = _walk(n0, n1, inside, ys, xs, u, step)
    if cropped.any():
        back, back_cropped = _walk(n0, n1, inside, ys[cropped], xs[cropped], -u[cropped], step)
        idx = np.nonzero(cropped)[0][~back_cropped]
        acc[idx] = back[~back_cropped]
    out[ys, xs] = boundary_height + acc * pix
    return out


def _walk(n0, n1, inside, ys, xs, u, step):
    """Walk from pixels (ys, xs) along unit image directions u (x right, y up) while inside:
    Σ (N0 u_x + N1 u_y)·step over the steps (= h(p) − h(exit), since ∇h = −N), and whether
    the walk left through the image's edge.

    The walk of step k samples its midpoint p + (k + ½)·step·u at the nearest pixel and goes on
    while that and the step's end are inside. Vectorised over the walking pixels, which are
    compacted as they stop; the slope along each pixel's own direction is read from flat
    arrays."""
    h, w = inside.shape
    n = ys.size
    acc = np.zeros(n)
    cropped = np.zeros(n, bool)
    inside_f = inside.ravel()
    n0f, n1f = n0.ravel(), n1.ravel()
    live = np.nonzero((np.hypot(u[:, 0], u[:, 1]) > 0) & inside[ys, xs])[0]
    # current midpoint (x right, y down in pixel units) and the half-step/whole-step increments
    dx, dy = step * u[live, 0], -step * u[live, 1]
    mx, my = xs[live] + 0.5 + 0.5 * dx, ys[live] + 0.5 + 0.5 * dy
    ux, uy = u[live, 0], u[live, 1]
    max_steps = int(np.ceil((h + w) / step)) + 2
    for _ in range(max_steps):
        if live.size == 0:
            break
        mc, mr = np.floor(mx).astype(np.int64), np.floor(my).astype(np.int64)
        in_image = (mc >= 0) & (mc < w) & (mr >= 0) & (mr < h)
        flat = np.where(in_image, mr * w + mc, 0)
        ok = in_image & inside_f[flat]
        # h(p) = h(b) − ∫ ∇h·u dl = h(b) + ∫ (N0 u_x + N1 u_y) dl
        acc[live] += np.where(ok, (n0f[flat] * ux + n1f[flat] * uy) * step, 0.0)
        ex, ey = mx + 0.5 * dx, my + 0.5 * dy
        ec, er = np.floor(ex).astype(np.int64), np.floor(ey).astype(np.int64)
        end_in_image = (ec >= 0) & (ec < w) & (er >= 0) & (er < h)
        cropped[live] |= ~in_image | (ok & ~end_in_image)
        still = ok & end_in_image & inside_f[np.where(end_in_image, er * w + ec, 0)]
        if not still.all():
            live, dx, dy, mx, my, ux, uy = (a[still] for a in (live, dx, dy, mx, my, ux, uy))
        mx, my = mx + dx, my + dy
    return acc, cropped


def light_image_directions(camera: Camera, points: np.ndarray, light) -> np.ndarray:
    """(…, 2) image-plane directions (x right, y up) from each world point's image toward the
    image of the light, i.e. the image of the 3-D line from the point toward the light: a
    distant light's ``direction`` n_L, or a point light's ``position``. Zero where the line is
    seen end-on (or the point is not finite)."""
    p = np.asarray(points, np.float64)
    ell = light_geometry(light).directions(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        # a short step along the line, small against the view depth, projected: exact for the
        # line's image direction at p (the image of a 3-D line is a straight line)
        depth = np.abs((p - camera.position) @ camera.forward)
        eps = 1e-4 * np.where(np.isfinite(depth) & (depth > 0), depth, 1.0)
        x0, y0, _ = camera.project(p)
        x1, y1, _ = camera.project(p + eps[..., None] * ell)
        d = np.stack([x1 - x0, -(y1 - y0)], axis=-1)  # rows go down, y up
    return np.where(np.isfinite(d), d, 0.0)
