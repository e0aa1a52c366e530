"""Pass 2, ``ao`` (Ch. 10.3, the hemispherical light's shadow): ambient visibility of the proxy
point past the CG object. One kernel over the candidate pixels, a symbolic loop over
settings.ao_samples stratified cosine-weighted directions about the proxy normal (each sample
also jitters the point over the footprint), rays of length ao_radius against the casters.
"""

from __future__ import annotations

import numpy as np

from qcusd.backend import mitsuba

from .rng import lane_rng
from .stratify import grid_sample, permuted_stratum, random_offset

mi = mitsuba()
import drjit as dr  # noqa: E402


class ReceiverRays:
    """The stratified cosine-weighted rays of the candidate ``pixels``' proxy points (each ray also
    jitters its origin over the pixel's footprint), shared by the ambient and bleed passes."""

    def __init__(self, gb: dict, pixels: np.ndarray, key: int, n_samples: int, radius: float):
        self.idx = idx = mi.UInt32(np.ascontiguousarray(pixels, dtype=np.uint32))
        self.p = dr.gather(mi.Point3f, gb["position"], idx)
        n = dr.gather(mi.Vector3f, gb["normal"], idx)
        self.dx = dr.gather(mi.Vector3f, gb["dpdx"], idx)
        self.dy = dr.gather(mi.Vector3f, gb["dpdy"], idx)
        self.frame = mi.Frame3f(n)
        self.maxt = dr.opaque(mi.Float, float(radius))
        self.n_samples = n_samples
        self.rng = lane_rng(key, idx)
        self.offset = random_offset(self.rng, n_samples)

    def ray(self, k, rng) -> "mi.Ray3f":
        """Ray ``k`` of every lane (inside a symbolic loop carrying ``rng``)."""
        n = self.n_samples
        u = grid_sample(k, n, mi.Point2f(rng.next_float32(), rng.next_float32()))
        up = grid_sample(permuted_stratum(k, n, self.offset), n, mi.Point2f(rng.next_float32(), rng.next_float32()))
        q = self.p + self.dx * (up.x - 0.5) + self.dy * (up.y - 0.5)
        ray = mi.Ray3f(q, self.frame.to_world(mi.warp.square_to_cosine_hemisphere(u)))
        ray.maxt = self.maxt
        return ray


def trace_ao(casters: "mi.Scene", n_samples: int, radius: float, key: int, gb: dict,
             pixels: np.ndarray) -> np.ndarray:
    """Ambient visibility (P,) float32 of the candidate ``pixels``."""
    rays = ReceiverRays(gb, pixels, key, n_samples, radius)
    rng = rays.rng

    def body(k, rng, acc):
        ray = rays.ray(k, rng)
        blocked = casters.ray_test(ray)
        return k + 1, rng, acc + dr.select(blocked, 0.0, 1.0)

    _, _, acc = dr.while_loop((mi.UInt32(0), rng, dr.zeros(mi.Float, len(pixels))),
                              lambda k, *_: k < n_samples, body,
                              labels=("k", "rng", "acc"), label="qc ao samples")
    vis = dr.select(acc < n_samples, acc / n_samples, 1.0)
    dr.eval(vis)
    return np.asarray(vis, dtype=np.float32)
