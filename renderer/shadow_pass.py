"""Pass 1, ``shadow`` (Ch. 7.1, 10.3): the fraction of each light reaching the proxy point past
the CG object.

One kernel: a wavefront over the (candidate pixel, light) pairs that culling kept, ordered light by
light; a symbolic loop over the settings.shadow_samples samples of a pair: sample k jitters the
point over the pixel's footprint in stratum k of the √N×√N grid and samples the light in stratum
(a·k + b) mod N (b random per pair), and traces one shadow ray against the casters-only scene.
Every light goes through the same code (a per-lane light table), so pairs of all lights share the
wavefront and no lane is spent on a light that cannot be blocked.

Adaptive (``adaptive`` > 0, beyond the book): the samples are visited in a nested order whose
first 16 have one stratum in each cell of a 4×4 coarse grid over the pixel's footprint, and one
in each coarse cell of the light (renderer/stratify.nested_stratum, nested_partner). A pair whose first batch is unanimous — all 16 rays
blocked (umbra) or none (lit) — keeps that 0 or 1; only the others trace the remaining N − 16.
The continuing lanes replay their own counter-based stream (advanced past the batch), so a
pair's result does not depend on which other pairs continue.
"""

from __future__ import annotations

import numpy as np

from qcusd.backend import mitsuba
from qcusd.imageops import dilate

from .lights import ShotLights, sample_table
from .rng import lane_rng
from .stratify import grid_sample, nested_order, nested_partner, nested_stratum, permuted_stratum, random_offset

mi = mitsuba()
import drjit as dr  # noqa: E402


def _refine(first: np.ndarray, batch: int, pixels: np.ndarray, lights: np.ndarray, shape) -> np.ndarray:
    """Which pairs trace the rest: those whose first batch disagrees, and, per light, every pair
    within one pixel of one (a penumbra is a band: a pixel beside a mixed one whose 16 rays
    happened to agree is re-traced too) or of a pair with the opposite unanimous answer."""
    h, w = shape
    state = np.where(first >= batch, 1, np.where(first <= 0, 0, 2)).astype(np.int8)
    out = state == 2
    for li in np.unique(lights):
        sel = np.flatnonzero(lights == li)
        img = np.full(h * w, -1, np.int8)
        img[pixels[sel]] = state[sel]
        img = img.reshape(h, w)
        near = dilate(img == 2, 1)
        # an umbra pixel beside a lit one (or the reverse): the edge between them is a penumbra
        near |= dilate(img == 0, 1) & (img == 1)
        near |= dilate(img == 1, 1) & (img == 0)
        out[sel] |= near.reshape(-1)[pixels[sel]]
    return out


class ShadowKernel:
    """The light table of a shot, uploaded once."""

    def __init__(self, lights: ShotLights):
        rows = np.array([m.table_row() for m in lights.models], dtype=np.float32).reshape(-1, 6)
        self.table = [mi.Float(np.ascontiguousarray(rows[:, c])) for c in range(6)]
        dr.eval(*self.table)

    def trace(self, casters: "mi.Scene", n_samples: int, key: int, gb: dict,
              pixels: np.ndarray, lights: np.ndarray, adaptive: bool = False,
              shape: tuple[int, int] | None = None) -> tuple[np.ndarray, int]:
        """Visibility (P,) float32 of the pairs (pixels[j], lights[j]) (flat pixel indices of an
        image of ``shape``, needed when ``adaptive``), and the number of shadow rays traced."""
        batch = nested_order(n_samples) if adaptive else 0
        if not batch:
            return self._trace(casters, n_samples, key, gb, pixels, lights, 0, n_samples, False), \
                n_samples * len(pixels)
        first = self._trace(casters, n_samples, key, gb, pixels, lights, 0, batch, True) * batch
        mixed = np.flatnonzero(_refine(first, batch, pixels, lights, shape))
        vis = np.where(first >= batch, 1.0, 0.0).astype(np.float32)
        if len(mixed):
            rest = self._trace(casters, n_samples, key, gb, pixels[mixed], lights[mixed], batch, n_samples,
                               True) * (n_samples - batch)
            total = first[mixed] + rest
            vis[mixed] = np.where(total < n_samples, total / n_samples, 1.0)
        return vis, batch * len(pixels) + (n_samples - batch) * len(mixed)

    def _trace(self, casters, n_samples, key, gb, pixels, lights, k0: int, k1: int, nested: bool) -> np.ndarray:
        """The mean visibility over loop indices [k0, k1) of the pairs (``nested``: the strata in
        the adaptive order, else in their own)."""
        idx = mi.UInt32(np.ascontiguousarray(pixels, dtype=np.uint32))
        light = mi.UInt32(np.ascontiguousarray(lights, dtype=np.uint32))
        p = dr.gather(mi.Point3f, gb["position"], idx)
        if "light_slot" in gb:  # Ch. 7.1: each light's own heights on "lightPath" normal maps
            slot = dr.gather(mi.Int32, gb["light_slot"], idx)
            has = slot >= 0
            at = light * gb["light_count"] + mi.UInt32(dr.select(has, slot, 0))
            p = dr.select(has, dr.gather(mi.Point3f, gb["light_points"], at, has), p)
        dx = dr.gather(mi.Vector3f, gb["dpdx"], idx)
        dy = dr.gather(mi.Vector3f, gb["dpdy"], idx)

        # ------------------------------------------ the pair's stream and light permutation
        rng = lane_rng(key, idx, light)
        offset = random_offset(rng, n_samples)
        if k0:
            rng += 4 * k0  # PCG32 advance: past the first batch's four numbers per sample

        # ------------------------------------------ the sample loop
        def body(k, rng, acc):
            st = nested_stratum(k, n_samples) if nested else k
            u = grid_sample(st, n_samples, mi.Point2f(rng.next_float32(), rng.next_float32()))
            q = p + dx * (u.x - 0.5) + dy * (u.y - 0.5)
            sl = nested_partner(k, n_samples, offset) if nested else permuted_stratum(st, n_samples, offset)
            ul = grid_sample(sl, n_samples, mi.Point2f(rng.next_float32(), rng.next_float32()))
            d, maxt = sample_table(self.table, light, q, ul)
            ray = mi.Ray3f(q, d)
            ray.maxt = maxt
            return k + 1, rng, acc + dr.select(casters.ray_test(ray), 0.0, 1.0)

        _, _, acc = dr.while_loop((mi.UInt32(k0), rng, dr.zeros(mi.Float, len(pixels))),
                                  lambda k, *_: k < k1, body, labels=("k", "rng", "acc"),
                                  label="qc shadow samples")

        # ------------------------------------------ fraction unblocked (exactly 1 if none)
        count = k1 - k0
        vis = dr.select(acc < count, acc / count, 1.0)
        dr.eval(vis)
        return np.asarray(vis, dtype=np.float32)
