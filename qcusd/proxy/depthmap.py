"""Mock-3D depth maps (Ch. 6.4, 7.1, 7.3): decoding, unprojection, normals from the gradient.

A depth map's value is the view depth F(x, y) (DESIGN.md: positive distance along the camera's
viewing axis, world units, after ``depth × qc:depthScale + qc:depthOffset``); 0, negative or
NaN is "no data" (outside the domain D of Ch. 6.4).

Normals (Ch. 6.4). The book writes the normal of the height field as

    N = (∂F/∂x, ∂F/∂y, 1) / ‖(∂F/∂x, ∂F/∂y, 1)‖

in its parallel-projection frame (x right, y up, z toward the viewer, E = (0, 0, 1)). Here the
map is first unprojected through the plate camera to world points P(x, y) and the normal is
the unit cross product of the two image-space tangents ∂P/∂x × ∂P/∂y, oriented toward the
eye. For the orthographic camera with F = depth the surface is P = (x, y, e − F), so
∂P/∂x = (1, 0, −F_x), ∂P/∂y = (0, 1, −F_y) and ∂P/∂x × ∂P/∂y = (F_x, F_y, 1): exactly the
book's form (:func:`book_height_normal`); for a pinhole it is its correct generalisation
(the book's form would need the perspective undone first, as Ch. 7.3 notes for z/(1+z)).

Derivatives are central differences, falling back to the one-sided difference where one
neighbour is a hole, outside the mask, off the image, or across a depth discontinuity
(:mod:`qcusd.proxy.discontinuity`); the fallbacks never difference across any of those.
"""

from __future__ import annotations

import numpy as np

from ..algebra.vec import cross, dot, unit
from .discontinuity import DEFAULT_MAX_SLOPE, continuous_edges
from .rays import PlateRays

__all__ = ["decode_depth", "encode_perspective_depth", "depth_valid", "unproject_depth",
           "normals_from_positions", "book_height_normal"]


def decode_depth(raw: np.ndarray, scale: float = 1.0, offset: float = 0.0,
                 perspective: bool = False) -> np.ndarray:
    """View depth from a depth map's stored values: (H, W) float32, NaN where there is no data.

    ``perspective`` (``qc:perspectiveDepth``): the map stores z′ = z/(1 + z) (Ch. 7.1, 7.3), so
    z = z′/(1 − z′) first (z′ ≥ 1 is infinitely far: no data). Then depth = z·scale + offset.
    No data: NaN, or a decoded depth ≤ 0 (as DESIGN.md says, the test is on the decoded value).
    """
    z = np.asarray(raw, dtype=np.float64)
    if perspective:
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(z < 1.0, z / (1.0 - z), np.nan)
    depth = z * float(scale) + float(offset)
    with np.errstate(invalid="ignore"):
        depth = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)
    return depth.astype(np.float32)


def encode_perspective_depth(z: np.ndarray) -> np.ndarray:
    """z′ = z/(1 + z), the inverse of :func:`decode_depth`'s perspective step (z ≥ 0)."""
    z = np.asarray(z, dtype=np.float64)
    return z / (1.0 + z)


def depth_valid(depth: np.ndarray) -> np.ndarray:
    """Bool (H, W): the depth is finite and positive (inside D)."""
    d = np.asarray(depth)
    with np.errstate(invalid="ignore"):
        return np.isfinite(d) & (d > 0)


def unproject_depth(rays: PlateRays, depth: np.ndarray) -> np.ndarray:
    """World points of a view-depth map: origin + dir · depth / dot(dir, forward) (perspective;
    for the orthographic camera dir = forward, so origin + forward · depth). NaN where invalid."""
    d = np.asarray(depth, dtype=np.float64)
    d = np.where(depth_valid(d), d, np.nan)
    return rays.point_at(rays.t_of_depth(d))


def _tangent(p: np.ndarray, cont: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """∂P along ``axis`` (1 = columns, 0 = rows) by central / one-sided differences; ok mask."""
    h, w = p.shape[:2]
    fwd = np.zeros((h, w), bool)
    bwd = np.zeros((h, w), bool)
    df = np.zeros_like(p)
    db = np.zeros_like(p)
    if axis == 1:
        fwd[:, :-1], bwd[:, 1:] = cont, cont
        df[:, :-1] = p[:, 1:] - p[:, :-1]
        db[:, 1:] = df[:, :-1]
    else:
        fwd[:-1, :], bwd[1:, :] = cont, cont
        df[:-1, :] = p[1:, :] - p[:-1, :]
        db[1:, :] = df[:-1, :]
    both = (fwd & bwd)[..., None]
    t = np.where(both, 0.5 * (df + db), np.where(fwd[..., None], df, db))
    return t, fwd | bwd


def normals_from_positions(position: np.ndarray, eye: np.ndarray, valid: np.ndarray,
                           max_slope: float = DEFAULT_MAX_SLOPE) -> np.ndarray:
    """Unit world normals (H, W, 3) of a gridded surface, facing the eye; NaN where not valid.

    N = ∂P/∂x × ∂P/∂y (central differences, one-sided at holes/edges/discontinuities). Where
    only one tangent T exists the normal is the eye vector made perpendicular to it,
    E − (E·T̂)T̂; where neither does (an isolated sample), N = E.
    """
    p = np.where(valid[..., None], np.asarray(position, np.float64), np.nan)
    e = np.asarray(eye, np.float64)
    cx, cy = continuous_edges(p, e, valid, max_slope)
    tx, okx = _tangent(p, cx, 1)
    ty, oky = _tangent(p, cy, 0)
    n = unit(cross(tx, ty))
    n = np.where((okx & oky & valid)[..., None], n, np.nan)
    # fallbacks, only where a tangent is missing (few pixels)
    for ok_this, ok_other, tan in ((okx, oky, tx), (oky, okx, ty)):
        sel = valid & ok_this & ~ok_other
        if sel.any():
            tu = unit(tan[sel])
            n[sel] = unit(e[sel] - dot(e[sel], tu)[:, None] * tu)
    sel = valid & ~okx & ~oky
    n[sel] = e[sel]
    flip = dot(n, e) < 0
    n[flip] = -n[flip]
    return n


def book_height_normal(f: np.ndarray, spacing: float = 1.0) -> np.ndarray:
    """The book's height-field normal (∂F/∂x, ∂F/∂y, 1)/‖·‖ (Ch. 6.4, 7.2) of an (H, W) map F.

    x is the column axis (right), y the row axis flipped to point up (the book's and the
    default camera's frame), both with ``spacing`` world units per pixel; derivatives are
    numpy central differences (one-sided at the image border). For F = view depth under the
    orthographic camera this is the normal :func:`normals_from_positions` computes.
    """
    f = np.asarray(f, np.float64)
    d_row, d_col = np.gradient(f, spacing)
    n = np.stack([d_col, -d_row, np.ones_like(f)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)
