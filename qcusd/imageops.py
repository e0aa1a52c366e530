"""Neighbourhood operations on plate-sized images, one of each: binary dilation and erosion
(square or diamond footprint, never wrapping around the border) and box sums and means (summed
areas). Pure numpy; used by the report, eval, sampling and the renderer's mesh culling."""

from __future__ import annotations

import numpy as np


def dilate(mask: np.ndarray, radius: int, *, footprint: str = "square") -> np.ndarray:
    """Binary dilation of an (H, W) mask by a (2r+1)² square or, with ``footprint="diamond"``,
    the L1 ball of radius r (r steps of the 4-neighbourhood). Pixels beyond the border are off:
    nothing wraps around."""
    m = np.asarray(mask, dtype=bool)
    if radius <= 0:
        return m.copy()
    if footprint == "diamond":
        out = m.copy()
        for _ in range(int(radius)):
            grown = out.copy()
            grown[1:, :] |= out[:-1, :]
            grown[:-1, :] |= out[1:, :]
            grown[:, 1:] |= out[:, :-1]
            grown[:, :-1] |= out[:, 1:]
            out = grown
        return out
    if footprint != "square":
        raise ValueError(f"footprint {footprint!r}: expected 'square' or 'diamond'")
    out = m.copy()
    h, w = m.shape
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            out[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)] |= \
                m[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)]
    return out


def erode(mask: np.ndarray, radius: int) -> np.ndarray:
    """Binary erosion by a (2r+1)² square (the dual of :func:`dilate`; beyond the border is on)."""
    m = np.asarray(mask, dtype=bool)
    return ~dilate(~m, radius) if radius > 0 else m


def _summed_area(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    c = np.zeros((h + 1, w + 1) + img.shape[2:])
    c[1:, 1:] = img.cumsum(0).cumsum(1)
    return c


def box_sum(img: np.ndarray, r: int) -> np.ndarray:
    """Sum over the (2r+1)² window at every pixel of an (H, W) or (H, W, C) image, the window
    clipped at the image border (float64). NaN spreads to every window that holds it."""
    img = np.asarray(img)
    h, w = img.shape[:2]
    c = _summed_area(img)
    y0 = np.clip(np.arange(h) - r, 0, h)[:, None]
    y1 = np.clip(np.arange(h) + r + 1, 0, h)[:, None]
    x0 = np.clip(np.arange(w) - r, 0, w)[None, :]
    x1 = np.clip(np.arange(w) + r + 1, 0, w)[None, :]
    return c[y1, x1] - c[y0, x1] - c[y1, x0] + c[y0, x0]


def box_mean(img: np.ndarray, k: int) -> np.ndarray:
    """The k×k box mean (k odd) at every pixel whose window fits inside the image, NaN where it
    does not (float64, same shape as ``img``)."""
    img = np.asarray(img, dtype=np.float64)
    h, w = img.shape[:2]
    out = np.full(img.shape, np.nan)
    if h < k or w < k:
        return out
    c = _summed_area(img)
    s = c[k:, k:] - c[:-k, k:] - c[k:, :-k] + c[:-k, :-k]
    r = k // 2
    out[r:r + s.shape[0], r:r + s.shape[1]] = s / (k * k)
    return out


def surface_mean(img: np.ndarray, valid: np.ndarray, depth: np.ndarray, label: np.ndarray, radius: int,
                 depth_tolerance: float) -> np.ndarray:
    """``img`` (H, W, 3) averaged, at each ``valid`` pixel, over the valid neighbours within
    ``radius`` px with the same ``label`` whose ``depth`` is within ``depth_tolerance`` of its own
    (relative): a cross-bilateral box filter for light that is smooth across a surface but
    estimated with noise, run as a row pass then a column pass (2·(2r+1) shifts, not (2r+1)²).
    Other pixels keep their value; a NaN pixel stays and is skipped by its neighbours."""
    b = np.asarray(img, np.float32)
    z = np.asarray(depth, np.float32)
    m = np.asarray(label)
    out = b.copy()
    obj = np.asarray(valid, bool) & np.isfinite(z)
    if radius <= 0 or not obj.any():
        return out
    ys, xs = np.nonzero(obj)
    y0, y1 = max(ys.min() - radius, 0), min(ys.max() + radius + 1, obj.shape[0])
    x0, x1 = max(xs.min() - radius, 0), min(xs.max() + radius + 1, obj.shape[1])
    bc, zc, mc, oc = b[y0:y1, x0:x1], z[y0:y1, x0:x1], m[y0:y1, x0:x1], obj[y0:y1, x0:x1]
    oc = oc & np.all(np.isfinite(bc), axis=-1)
    tol = np.float32(depth_tolerance) * np.abs(zc)
    cur = np.where(oc[..., None], bc, np.float32(0.0)).astype(np.float32)
    for axis in (1, 0):  # rows, then columns of the row means
        acc = np.zeros_like(cur)
        count = np.zeros(oc.shape, np.float32)
        for d in range(-radius, radius + 1):
            src = _shifted(cur, d, axis, 0.0)
            ok = _shifted(oc, d, axis, False) & (_shifted(mc, d, axis, -1) == mc)
            with np.errstate(invalid="ignore"):  # inf − inf where there is no neighbour
                ok &= np.abs(_shifted(zc, d, axis, np.inf) - zc) <= tol
            acc += np.where(ok[..., None], src, np.float32(0.0))
            count += ok
        cur = np.where((oc & (count > 0))[..., None], acc / np.maximum(count, 1)[..., None], cur)
    sel = oc
    region = out[y0:y1, x0:x1]
    region[sel] = cur[sel]
    return out


def _shifted(a: np.ndarray, d: int, axis: int, fill) -> np.ndarray:
    """``a`` moved so that out[i] = a[i + d] along ``axis`` (rows 0 / columns 1), ``fill`` outside."""
    out = np.full_like(a, fill)
    n = a.shape[axis]
    if abs(d) >= n:
        return out
    src = [slice(None)] * a.ndim
    dst = [slice(None)] * a.ndim
    src[axis] = slice(max(d, 0), n + min(d, 0))
    dst[axis] = slice(max(-d, 0), n - max(d, 0))
    out[tuple(dst)] = a[tuple(src)]
    return out
