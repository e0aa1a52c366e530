"""Pass 6, ``bleed`` (beyond the book; the other direction of Ch. 8.3's hemispherical light): the
light the CG object sends to the real scene's ambient receivers.

One kernel over the ambient pass's candidate pixels: stratified cosine-weighted rays about the
proxy normal (jittered over the footprint, like the ambient pass), of length ao_radius, against
the CG casters. A ray that meets the object gathers the object's own colour at the hit: where
the camera sees that point (the hit projects to a pixel of the object whose view depth agrees
within :data:`DEPTH_TOLERANCE`), the object's shaded colour at that pixel; where it does not
(the object's far or under side), the mean colour of the object's visible pixels that no light
reaches, or of those lit, by whether the hit's normal faces a light.
The mean over the rays is E/π of the light arriving from the object, in the plate's linear
values (cosine-weighted estimator); the compositor multiplies it by the real surface's
reflectance (qcusd.composite.bleed).
"""

from __future__ import annotations

import numpy as np

from qcusd.backend import mitsuba
from qcusd.exceptions import RendererParameterError

from .plate_pixel import plate_pixel
from .ao_pass import ReceiverRays

mi = mitsuba()
import drjit as dr  # noqa: E402

#: a hit is the object's visible point when its view depth is within this fraction of the pixel's
DEPTH_TOLERANCE = 0.02


def trace_bleed(casters: "mi.Scene", n_samples: int, radius: float, key: int, gb: dict, pixels: np.ndarray,
                colour: np.ndarray, depth: np.ndarray, hidden, projection, depth_plane, lights=()) -> np.ndarray:
    """Gathered light (P, 3) float32 from the object at the candidate ``pixels``.

    ``colour`` (H, W, 3) the object's straight linear colour, ``depth`` (H, W) its view depth (+inf
    where there is none), ``hidden`` the colour of points the camera does not see: (3,), or
    ((3,) unlit, (3,) lit) with ``lights`` (the shot's LightModels): a hidden point whose normal
    faces one of them takes the lit colour (its own shadowing is not traced),
    ``projection`` :func:`.mirror_lights.camera_projection`, ``depth_plane`` ((a0, a1, a2), b) with
    view depth = a·p + b (None: the distance along the ray is not a view depth — every hit counts
    as hidden).
    """
    _, _, _, _, _, _, width, height = projection
    colour = np.ascontiguousarray(np.nan_to_num(colour, nan=0.0, posinf=0.0, neginf=0.0), dtype=np.float32)
    if colour.shape != (height, width, 3) or np.shape(depth) != (height, width):
        raise RendererParameterError(f"bleed: 'colour' must be ({height}, {width}, 3) and 'depth' ({height}, {width})")
    img = mi.Float(colour.ravel())
    zbuf = mi.Float(np.ascontiguousarray(depth, dtype=np.float32).ravel())
    hidden = np.asarray(hidden, np.float64).reshape(-1, 3)
    hidden_unlit = mi.Color3f(*[float(v) for v in hidden[0]])
    hidden_lit = mi.Color3f(*[float(v) for v in hidden[-1]])
    lights = list(lights) if len(hidden) > 1 else []

    rays = ReceiverRays(gb, pixels, key, n_samples, radius)
    rng = rays.rng

    def body(k, rng, acc):
        ray = rays.ray(k, rng)
        pi = casters.ray_intersect_preliminary(ray, coherent=False)
        hit = pi.is_valid()
        x = ray(dr.select(hit, pi.t, 0.0))
        inside, ix, iy = plate_pixel(projection, x)
        seen = hit & inside
        if depth_plane is not None:
            (a0, a1, a2), b = depth_plane
            z = dr.fma(a0, x.x, dr.fma(a1, x.y, dr.fma(a2, x.z, b)))
            pix = iy * width + ix
            zc = dr.gather(mi.Float, zbuf, pix, seen)
            seen &= dr.isfinite(zc) & (dr.abs(zc - z) <= DEPTH_TOLERANCE * dr.abs(z))
            light = dr.gather(mi.Color3f, img, pix, seen)
        else:
            seen = mi.Bool(False)
            light = mi.Color3f(0.0)
        far_side = hidden_unlit
        if lights:
            si = pi.compute_surface_interaction(ray, mi.RayFlags.ShadingFrame, hit & ~seen)
            n = dr.select(dr.dot(si.sh_frame.n, ray.d) > 0, -si.sh_frame.n, si.sh_frame.n)
            facing = mi.Bool(False)
            for model in lights:
                facing |= dr.dot(n, model.toward(x)) > 0
            far_side = dr.select(facing, hidden_lit, hidden_unlit)
        return k + 1, rng, acc + dr.select(seen, light, dr.select(hit, far_side, 0.0))

    _, _, acc = dr.while_loop((mi.UInt32(0), rng, dr.zeros(mi.Color3f, len(pixels))),
                              lambda k, *_: k < n_samples, body,
                              labels=("k", "rng", "acc"), label="qc bleed samples")
    out = acc / float(n_samples)
    dr.eval(out)
    return np.stack([np.asarray(out.x), np.asarray(out.y), np.asarray(out.z)], axis=-1).astype(np.float32)
