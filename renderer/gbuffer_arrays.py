"""The G-buffer as the passes use it: the static per-pixel inputs, flattened to pixel index
y·W + x, uploaded to Dr.Jit once per shot (the kernels gather from them by candidate index)."""

from __future__ import annotations

import numpy as np

from qcusd.backend import mitsuba
from qcusd.values import GBuffer, Receives

from .footprint import footprint_axes, footprint_radius

mi = mitsuba()
import drjit as dr  # noqa: E402


class GBufferArrays:
    def __init__(self, gbuffer: GBuffer):
        h, w = gbuffer.shape
        self.height, self.width = h, w
        pos = np.asarray(gbuffer.position, dtype=np.float64).reshape(h, w, 3)
        nrm = np.asarray(gbuffer.normal, dtype=np.float64).reshape(h, w, 3)
        pid = np.asarray(gbuffer.proxy_id).reshape(h, w)
        valid = (pid >= 0) & np.all(np.isfinite(pos), axis=-1) & np.all(np.isfinite(nrm), axis=-1)
        self.valid = valid.ravel()
        dpdx, dpdy = footprint_axes(gbuffer)
        self.position = np.where(valid[..., None], pos, 0.0).reshape(-1, 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            nrm = nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)
        valid &= np.all(np.isfinite(nrm), axis=-1)
        self.normal = np.where(valid[..., None], nrm, np.array([0.0, 0.0, 1.0])).reshape(-1, 3)
        self.dpdx = dpdx.reshape(-1, 3)
        self.dpdy = dpdy.reshape(-1, 3)
        self.rho = footprint_radius(self.dpdx, self.dpdy)
        self.shadow_receivers = np.flatnonzero(self.valid & gbuffer.receives_mask(Receives.SHADOW).ravel())
        self.ambient_receivers = np.flatnonzero(self.valid & gbuffer.receives_mask(Receives.AMBIENT).ravel())
        depth = np.asarray(gbuffer.depth, dtype=np.float64).reshape(-1)
        hold = np.asarray(gbuffer.holdout).astype(bool).reshape(-1) & (pid.ravel() >= 0)
        # holdout depth: +inf where the proxy does not hold out (or there is none)
        self.holdout_depth = np.where(hold & np.isfinite(depth), depth, np.inf).astype(np.float32)
        cov = np.nan_to_num(np.asarray(gbuffer.coverage, dtype=np.float64).reshape(-1), nan=0.0)
        self.holdout_coverage = np.clip(cov, 0.0, 1.0).astype(np.float32)
        # Ch. 7.1 ("lightPath" normal maps): at the pixels with a slot, light k's shadow rays
        # start at light_points[k, slot] (sparse: only the maps' pixels differ per light)
        self.light_slot = self.light_points = None
        if gbuffer.light_pixels is not None and len(gbuffer.light_pixels):
            pts = np.asarray(gbuffer.light_points, dtype=np.float32)
            pixels = np.asarray(gbuffer.light_pixels, dtype=np.int64)
            ok = self.valid[pixels] & np.all(np.isfinite(pts), axis=(0, 2))
            self.light_slot = np.full(h * w, -1, np.int32)
            self.light_slot[pixels[ok]] = np.arange(int(ok.sum()), dtype=np.int32)
            self.light_points = pts[:, ok]
        self._dr = None

    def shadow_position(self, light: int, pixels: np.ndarray) -> np.ndarray:
        """(P, 3) float64: where light ``light``'s shadow rays start at flat ``pixels``
        (``position`` unless a Ch. 7.1 "lightPath" normal map gives that light its own height)."""
        p = self.position[pixels]
        if self.light_slot is not None:
            slot = self.light_slot[pixels]
            has = slot >= 0
            p = p.copy()
            p[has] = self.light_points[light, slot[has]]
        return p

    def dr(self) -> dict:
        """The Dr.Jit copies (flat Float buffers; gather with mi.Point3f / mi.Float)."""
        if self._dr is None:
            f = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32).ravel())  # noqa: E731
            self._dr = {
                "position": f(self.position),
                "normal": f(self.normal),
                "dpdx": f(self.dpdx),
                "dpdy": f(self.dpdy),
                "holdout_depth": f(self.holdout_depth),
                "holdout_coverage": f(self.holdout_coverage),
            }
            if self.light_slot is not None:  # gathered at light·S + slot where slot ≥ 0
                self._dr["light_slot"] = mi.Int32(self.light_slot)
                self._dr["light_points"] = f(self.light_points)
                self._dr["light_count"] = int(self.light_points.shape[1])
            dr.eval(*[v for v in self._dr.values() if not isinstance(v, int)])
        return self._dr
