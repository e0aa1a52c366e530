"""A light direction from a chrome (gazing) ball (Akleman, Ch. 11.3, Fig. 11.6b).

A mirror ball photographed from far away (orthographic view, E = (0, 0, 1) toward the viewer)
shows a light source as its brightest highlight. At the highlight the ball's normal n bisects
the view E and the light: the light direction is the view reflected about the normal,

    n_L = 2 (n·E) n − E,

with n = ((x − cx)/r, −(y − cy)/r, √(1 − …)) from the crop's circle (cx, cy, r) in pixels
(x right, y down; camera space +X right, +Y up, +Z toward the viewer). The highlight is the
luminance-weighted centroid of the pixels within ``fraction`` of the brightest one inside the
circle (a saturated highlight is a blob, its centre is steadier than its first pixel).

A ball in a plate seen through a perspective camera is not seen head-on unless it sits on the
optical axis: off-axis, E at the highlight is the ray back to the camera and the normal is
where that ray meets the sphere. Given the camera's pinhole intrinsics and where the crop sits
in the plate, ``light_from_chrome_ball`` does that (``perspective_ball_normal``; the sphere
recovered from its outline's tangent cone by ``ball_cone``); the orthographic form above is its limit for a
distant, centred ball.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qcusd.exceptions import QcusdError

__all__ = ["ChromeBallLight", "Pinhole", "ball_cone", "light_from_chrome_ball", "perspective_ball_normal",
           "reflect_view"]


@dataclass(frozen=True)
class ChromeBallLight:
    direction: np.ndarray  # unit n_L in camera space (toward the light)
    highlight: tuple[float, float]  # (x, y) crop pixels
    normal: np.ndarray  # the ball's unit normal at the highlight (camera space)
    peak: float  # the brightest luminance in the circle
    projection: str = "orthographic"  # or "perspective" (the plate camera's rays)


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics in plate pixels (top-left origin, y down; camera looks down −Z)."""

    fx: float
    fy: float
    cx: float
    cy: float

    def ray(self, x, y) -> np.ndarray:
        """Unit camera-space ray(s) through plate position(s) (x, y); shape (..., 3)."""
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        d = np.stack([(x - self.cx) / self.fx, -(y - self.cy) / self.fy, -np.ones_like(x)], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _outline(theta: float, alpha: float) -> tuple[float, float]:
    """Centre offset and mean semi-axis (normalised image units, focal 1) of the ellipse that a
    sphere's tangent cone — axis θ off the optical axis, half-angle α — cuts from the image plane:
    centre (tan(θ+α) + tan(θ−α))/2, semi-axes sin α cos α/(cos²θ − sin²α) along the line to
    the principal point and sin α/√(cos²θ − sin²α) across it."""
    q = np.cos(theta) ** 2 - np.sin(alpha) ** 2
    centre = (np.tan(theta + alpha) + np.tan(theta - alpha)) / 2
    a = np.sin(alpha) * np.cos(alpha) / q
    b = np.sin(alpha) / np.sqrt(q)
    return centre, (a + b) / 2


def ball_cone(circle, camera: "Pinhole") -> tuple[np.ndarray, float]:
    """The sphere behind a marked outline circle (cx, cy, r) in plate pixels: the unit direction
    of its centre (camera space) and the angular radius α of its outline.

    Off the optical axis a sphere's outline is an ellipse stretched toward the principal point,
    whose centre is not the projection of the sphere's centre. A marked circle is taken as that
    ellipse's centre and mean semi-axis; θ and α are solved from them (Newton's method on
    ``_outline``). Raises QcusdError when no sphere in front of the camera has that outline.
    """
    cx, cy, r = (float(v) for v in circle)
    f = float(np.sqrt(camera.fx * camera.fy))
    u, v = (cx - camera.cx) / camera.fx, (cy - camera.cy) / camera.fy
    rho, rad = float(np.hypot(u, v)), r / f
    # start inside the domain θ + α < π/2 (the whole cone in front of the camera): off-axis the
    # outline's semi-axes grow like 1/cos²θ, so the marked radius overstates α there
    theta = float(np.arctan(rho))
    alpha = float(min(np.arctan(rad * np.cos(theta) ** 2), 0.9 * (np.pi / 2 - theta)))
    res = np.array([np.inf, np.inf])
    for _ in range(50):
        c0, m0 = _outline(theta, alpha)
        res = np.array([c0 - rho, m0 - rad])
        if np.max(np.abs(res)) < 1e-12:
            break
        h = 1e-7
        ct, mt = _outline(theta + h, alpha)
        ca, ma = _outline(theta, alpha + h)
        jac = np.array([[ct - c0, ca - c0], [mt - m0, ma - m0]]) / h
        try:
            step = np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            break
        theta = float(np.clip(theta - step[0], 0.0, np.pi / 2 - 1e-6))
        alpha = float(np.clip(alpha - step[1], 1e-9, 0.999 * (np.pi / 2 - theta)))
    scale = max(1.0, rho, rad)
    if not (np.all(np.isfinite(res)) and np.max(np.abs(res)) < 1e-9 * scale):
        raise QcusdError(f"ball circle {cx:g},{cy:g},{r:g}: no sphere in front of the camera has this outline "
                         f"(expected the ball's outline in plate pixels, for fx = {camera.fx:g} px)")
    eu, ev = (u / rho, v / rho) if rho > 1e-12 else (1.0, 0.0)
    axis = np.array([np.sin(theta) * eu, -np.sin(theta) * ev, -np.cos(theta)])
    return axis / np.linalg.norm(axis), alpha


def perspective_ball_normal(highlight, circle, camera: "Pinhole") -> tuple[np.ndarray, np.ndarray]:
    """The sphere's unit normal where the ray through plate pixel ``highlight`` meets it, and
    the eye vector E there (camera space). The sphere (``ball_cone``) is put at unit distance,
    radius sin α — the light direction does not depend on the scale. A ray that misses (a
    highlight marked just outside the outline) takes the silhouette point."""
    c_dir, alpha = ball_cone(circle, camera)
    radius = np.sin(alpha)
    d = camera.ray(*highlight)
    b = float(np.dot(d, c_dir))  # |C| = 1
    disc = b * b - 1.0 + radius * radius
    t = b - np.sqrt(disc) if disc > 0 else b
    n = t * d - c_dir
    return n / np.linalg.norm(n), -d


def reflect_view(normal, view=(0.0, 0.0, 1.0)) -> np.ndarray:
    """2 (n·E) n − E: the mirror direction of the view about the normal (unit)."""
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    e = np.asarray(view, np.float64)
    e = e / np.linalg.norm(e)
    r = 2.0 * np.dot(n, e) * n - e
    return r / np.linalg.norm(r)


def light_from_chrome_ball(image: np.ndarray, circle: tuple[float, float, float], *,
                           fraction: float = 0.97, inner: float = 0.98, camera: Pinhole | None = None,
                           origin: tuple[float, float] = (0.0, 0.0)) -> ChromeBallLight:
    """The brightest highlight of a chrome-ball crop → the light direction (camera space).

    ``image`` (H, W[, C]) in any scale; ``circle`` = (cx, cy, r) in crop pixels (pixel centres
    at +0.5); only pixels within ``inner``·r of the centre count (the rim's normals are
    unreliable). With ``camera`` (the plate's pinhole) and ``origin`` (the crop's top-left
    corner in plate pixels) the view is the camera's perspective and "inside" means within
    ``inner``·α of the sphere's direction (its outline is an ellipse); without, orthographic.
    """
    img = np.asarray(image, np.float64)
    lum = img if img.ndim == 2 else img[..., :3] @ np.array([0.2126, 0.7152, 0.0722])[: min(3, img.shape[-1])]
    cx, cy, r = (float(v) for v in circle)
    if not (r > 0 and np.isfinite([cx, cy, r]).all()):
        raise QcusdError(f"ball circle {cx:g},{cy:g},{r:g}: expected a finite centre and a radius > 0")
    h, w = lum.shape
    ys, xs = np.mgrid[0:h, 0:w]
    u = (xs + 0.5 - cx) / r
    v = -(ys + 0.5 - cy) / r
    if camera is None:
        inside = u * u + v * v <= inner * inner
    else:  # the outline is the ellipse of the sphere's tangent cone: inside = within inner·α of its axis
        ox, oy = (float(c) for c in origin)
        if not np.all(np.isfinite([ox, oy])):
            raise QcusdError(f"crop origin {ox:g},{oy:g}: expected finite plate pixel coordinates")
        axis, alpha = ball_cone((cx + ox, cy + oy, r), camera)
        cosines = camera.ray(xs + 0.5 + ox, ys + 0.5 + oy) @ axis
        inside = cosines >= np.cos(inner * alpha)
    if not inside.any():
        raise QcusdError(f"ball circle {cx:g},{cy:g},{r:g}: no pixel of the {w}x{h} crop inside it")
    vals = np.where(inside, np.nan_to_num(lum, nan=-np.inf), -np.inf)
    peak = float(vals.max())
    if not np.isfinite(peak) or peak <= 0:
        raise QcusdError("chrome ball: no highlight (the crop is black inside the circle)")
    sel = inside & (vals >= fraction * peak)
    wgt = np.where(sel, vals, 0.0)
    hx = float((wgt * (xs + 0.5)).sum() / wgt.sum())
    hy = float((wgt * (ys + 0.5)).sum() / wgt.sum())
    nu, nv = (hx - cx) / r, -(hy - cy) / r
    rr = nu * nu + nv * nv
    if rr > 1.0:
        nu, nv, rr = nu / np.sqrt(rr), nv / np.sqrt(rr), 1.0
    if camera is not None:
        n, e = perspective_ball_normal((hx + ox, hy + oy), (cx + ox, cy + oy, r), camera)
        return ChromeBallLight(reflect_view(n, e), (hx, hy), n, peak, "perspective")
    n = np.array([nu, nv, np.sqrt(max(0.0, 1.0 - rr))])
    return ChromeBallLight(reflect_view(n), (hx, hy), n, peak)
