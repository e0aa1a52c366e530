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
    """``img`` (H, W, 3) averaged, at each ``valid`` pixel, over the valid neighbours of its (2r+1)²
    window with the same ``label`` whose ``depth`` is within ``depth_tolerance`` of its own
    (relative): a cross-bilateral box filter for light that is smooth across a surface but
    estimated with noise. Other pixels keep their value; a NaN pixel stays and is skipped by its
    neighbours."""
    b = np.asarray(img, np.float32)
    z = np.asarray(depth, np.float64)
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
    h, w = oc.shape
    pad = lambda x, v: np.pad(x, [(radius, radius), (radius, radius)] + [(0, 0)] * (x.ndim - 2),  # noqa: E731
                              constant_values=v)
    bp, zp, mp, op = pad(np.where(oc[..., None], bc, 0.0), 0.0), pad(zc, np.inf), pad(mc, -1), pad(oc, False)
    acc = np.zeros((h, w, 3), np.float64)
    count = np.zeros((h, w), np.float64)
    tol = depth_tolerance * np.abs(zc)
    for dy in range(2 * radius + 1):
        for dx in range(2 * radius + 1):
            zq = zp[dy:dy + h, dx:dx + w]
            with np.errstate(invalid="ignore"):  # inf − inf outside the object: no neighbour
                near = np.abs(zq - zc) <= tol
            ok = op[dy:dy + h, dx:dx + w] & (mp[dy:dy + h, dx:dx + w] == mc) & near
            acc += np.where(ok[..., None], bp[dy:dy + h, dx:dx + w], 0.0)
            count += ok
    sel = oc & (count > 0)
    region = out[y0:y1, x0:x1]
    region[sel] = (acc[sel] / count[sel][:, None]).astype(np.float32)
    return out
