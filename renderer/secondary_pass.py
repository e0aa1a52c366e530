"""Passes 4 and 5: the CG object seen in real mirrors and through real glass (Ch. 7.2–7.5, 14–16).

For every receiver pixel with ``reflection`` (``refraction``) and each of its ``spp`` samples:

* the sample point q = p + (u − ½)·dP/dx + (v − ½)·dP/dy on the pixel's footprint (a jittered
  √spp×√spp grid, as the primary pass jitters the camera rays), E = the eye vector at q
  (per point for a pinhole camera, constant for the orthographic one), N the proxy normal;
* reflection (Ch. 7.2): the ray from q along R = −E + 2(N·E)N;
* refraction (Ch. 7.3): T from η = ``qc:proxy:ior``, p′ = q + c·T·``qc:proxy:thickness``, the
  ray from p′ along −E (c = 0 at silhouettes ⇒ the straight-through ray: no distortion);
* solid glass (beyond the book; receivers with ``qc:proxy:glass = "solid"``, :mod:`.solid_glass`):
  the camera ray through the lane's sub-pixel position is traced through both interfaces of the
  closed proxy and the ray leaves from the exit point; its transmitted weight w = Π(1 − f_e)
  weighs the lane. So that the compositor's (1 − f)·X_T — f the entry's f_e at the pixel —
  transmits exactly Σ w·(what the lane sees)/spp, the pixel's coverage and background fraction
  are Σ w·hit / (spp·(1 − f)) (at most 1) and its t_i / a are averaged with the weights w;
* glossy / translucent (Ch. 7.5, distributed ray tracing): where ``qc:proxy:roughness`` r > 0 the
  direction is jittered uniformly in the cone of half-angle r·45° about it (a reflected
  direction that ends up below the surface is mirrored back above it);
* the ray ends at the first proxy triangle it meets (the real scene occludes the object); from
  that proxy point one shadow ray per light tests the CG casters, so the compositor can darken
  the real scene seen in the mirror / through the glass by the object's new shadows;
* at the first CG hit ``qc_aov`` computes exactly what it computes at a camera hit — material,
  t_i (F × cone × visibility of every light) and a — and the pixel gets the coverage
  (fraction of its samples that hit) and weight-averaged t_i / a (:func:`.object_pass.reduce`).

Rays that cannot meet the object's bounding sphere are not traced (exact culling). Random
numbers are counter-based (pixel, sample, pass): results do not depend on which other pixels
are traced.
"""

from __future__ import annotations

import math

import numpy as np

from qcusd import aovs as table
from qcusd.algebra.optics import mixing_weight, reflect, refract
from qcusd.aovs import WEIGHT
from qcusd.backend import mitsuba
from qcusd.values import Camera, GBuffer, Receives, SecondaryHits

from .bounds import Sphere
from .gbuffer_arrays import GBufferArrays
from .object_pass import reduce_samples, sample_columns
from .rng import LaneSampler, lane_rng
from .scenes import ProxyScene
from .solid_glass import SolidGlass

mi = mitsuba()
import drjit as dr  # noqa: E402

#: roughness 1 ↔ a lobe of this half-angle (radians)
MAX_LOBE = math.radians(45.0)
MAX_LANES = 1 << 20

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _hash_uniform(key: int, pixel: np.ndarray, k: np.ndarray, dim: int) -> np.ndarray:
    """Counter-based uniforms in [0, 1) (splitmix64 of key, pixel, sample, dimension)."""
    with np.errstate(over="ignore"):
        x = (np.uint64(key & 0xFFFFFFFFFFFFFFFF) ^ (pixel.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15))
             ^ (k.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)) ^ np.uint64(dim * 0x165667B19E3779F9))
        for _ in range(2):
            x = x + np.uint64(0x9E3779B97F4A7C15)
            x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            x = x ^ (x >> np.uint64(31))
    return (x >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def _grid(k: np.ndarray, spp: int, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nx = max(1, math.isqrt(spp))
    ny = -(-spp // nx)
    return ((k % nx) + u) / nx, ((k // nx) + v) / ny


def _cone_jitter(d: np.ndarray, half: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """Uniform directions in the cone of half-angle ``half`` about unit ``d``."""
    cos_max = np.cos(half)
    cos_t = 1.0 - u1 * (1.0 - cos_max)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * math.pi * u2
    a = np.where(np.abs(d[:, 0:1]) > 0.9, np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(d, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(d, t1)
    out = (t1 * (sin_t * np.cos(phi))[:, None] + t2 * (sin_t * np.sin(phi))[:, None] + d * cos_t[:, None])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _rays_meet_sphere(o: np.ndarray, d: np.ndarray, sphere: Sphere, maxt: np.ndarray) -> np.ndarray:
    oc = o - sphere.center
    b = np.einsum("ij,ij->i", oc, d)
    c = np.einsum("ij,ij->i", oc, oc) - (sphere.radius * (1 + 1e-4) + 1e-6) ** 2
    disc = b * b - c
    t_far = -b + np.sqrt(np.maximum(disc, 0.0))
    t_near = -b - np.sqrt(np.maximum(disc, 0.0))
    return (disc >= 0) & (t_far > 0) & (t_near < maxt)


class SecondaryPass:
    """Static per-shot inputs of the reflection and refraction passes (numpy, float64)."""

    def __init__(self, camera: Camera, gbuffer: GBuffer, g: GBufferArrays):
        self.camera = camera
        h, w = gbuffer.shape
        self.g = g
        valid = g.valid
        rec = np.asarray(gbuffer.receives).reshape(-1)
        self.refl_pixels = np.flatnonzero(valid & ((rec & int(Receives.REFLECTION)) != 0))
        self.refr_pixels = np.flatnonzero(valid & ((rec & int(Receives.REFRACTION)) != 0))
        flat = lambda a: np.nan_to_num(np.asarray(a, np.float64).reshape(-1), nan=0.0)  # noqa: E731
        self.ior = np.where(flat(gbuffer.ior) > 0, flat(gbuffer.ior), 1.0)
        self.c = np.clip(flat(gbuffer.thickness), 0.0, 1.0)
        self.thickness_scale = flat(gbuffer.thickness_scale)
        self.roughness = np.clip(flat(gbuffer.roughness), 0.0, 1.0)
        refr = valid & ((rec & int(Receives.REFRACTION)) != 0)
        # per-pixel mixing weight f (Ch. 7.4, 14): the proxy stage's, once per shot
        # (qcusd.algebra.optics.mixing_weight; computed here only for a G-buffer built without it)
        f = gbuffer.fresnel
        if f is None:
            f = mixing_weight(gbuffer.normal, gbuffer.view, gbuffer.ior, gbuffer.reflectance,
                              (np.asarray(gbuffer.receives) & int(Receives.REFRACTION)) != 0,
                              (np.asarray(gbuffer.receives) & int(Receives.REFLECTION)) != 0,
                              valid.reshape(h, w))
        f = np.asarray(f, np.float64).reshape(-1)
        self.fresnel = f.reshape(h, w).astype(np.float32)
        # the real scene behind the glass (for refracted rays): the proxies the refraction
        # receivers hide, meshed near those receivers only (8 px around them)
        self.behind_scene = None
        if gbuffer.behind_mesh is not None and len(self.refr_pixels):  # built by the proxy stage
            self.behind_scene = ProxyScene(gbuffer.behind_mesh).scene
        self.thickness = np.where(valid, self.c, 0.0).reshape(h, w).astype(np.float32)
        # solid glass (beyond the book): the refraction receivers traced through both interfaces
        self.solid = None
        self.proxy_id = np.asarray(gbuffer.proxy_id, np.int64).reshape(-1)
        if gbuffer.solids and len(self.refr_pixels):
            self.solid = SolidGlass(gbuffer.solids)
            self.solid_pixel = np.isin(self.proxy_id, self.solid.proxy_ids) & refr
            # 1 − f at the pixel: the compositor's weight on the refracted image
            self.transmit = (1.0 - f).astype(np.float64)

    # ------------------------------------------------------------------ lanes

    def lanes(self, kind: str, pixels: np.ndarray, spp: int, key: int):
        """Ray origins/directions (float64) of every (pixel, sample) lane, lane-major, and the
        lanes' transmitted weights (None unless some lane is on solid glass)."""
        g = self.g
        pix = np.repeat(pixels, spp)
        k = np.tile(np.arange(spp, dtype=np.int64), len(pixels))
        u, v = _grid(k, spp, _hash_uniform(key, pix, k, 0), _hash_uniform(key, pix, k, 1))
        q = g.position[pix] + (u - 0.5)[:, None] * g.dpdx[pix] + (v - 0.5)[:, None] * g.dpdy[pix]
        n = g.normal[pix]
        e = self.camera.view_vectors(q)
        e = np.broadcast_to(e, q.shape).copy()
        # self-intersection offset, relative to the float32 precision of the point
        scale = 2e-5 * (1.0 + np.abs(q).max(axis=1))
        if kind == "reflection":
            d = reflect(n, e)
            o = q
        else:
            t = refract(n, e, self.ior[pix])
            o = q + (self.c[pix] * self.thickness_scale[pix])[:, None] * t
            d = -e
        weight = None
        if kind == "refraction" and self.solid is not None:
            sel = np.flatnonzero(self.solid_pixel[pix])
            if len(sel):
                w_img = self.g.width
                co, cd = self.camera.pixel_rays((pix[sel] % w_img) + u[sel], (pix[sel] // w_img) + v[sel])
                entered, xo, xd, xw = self.solid.trace(self.proxy_id[pix[sel]], co, cd)
                sel = sel[entered]
                o, d = o.copy(), d.copy()
                o[sel], d[sel] = xo[entered], xd[entered]
                weight = np.ones(len(pix))
                weight[sel] = xw[entered]
        rough = self.roughness[pix]
        if np.any(rough > 0):
            sel = rough > 0
            dj = _cone_jitter(d[sel], rough[sel] * MAX_LOBE, _hash_uniform(key, pix[sel], k[sel], 2),
                              _hash_uniform(key, pix[sel], k[sel], 3))
            if kind == "reflection":
                below = np.einsum("ij,ij->i", dj, n[sel]) < 0
                dj[below] -= 2.0 * np.einsum("ij,ij->i", dj[below], n[sel][below])[:, None] * n[sel][below]
            d = d.copy()
            d[sel] = dj
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        o = o + scale[:, None] * (n if kind == "reflection" else d)
        centre = (u - 0.5) ** 2 + (v - 0.5) ** 2
        return pix, k, o, d, centre, weight

    # ------------------------------------------------------------------ one frame

    def trace(self, kind: str, integrator, scene, proxy_scene, bounds: Sphere, spp: int, key: int,
              n_lights: int) -> tuple[SecondaryHits | None, dict]:
        h, w = self.g.height, self.g.width
        size = h * w
        pixels = self.refl_pixels if kind == "reflection" else self.refr_pixels
        stats = {"pixels": 0, "rays": 0}
        if kind == "refraction" and self.behind_scene is not None:
            proxy_scene = [s for s in (proxy_scene, self.behind_scene) if s is not None]
        if scene is None or len(pixels) == 0 or bounds.empty:
            return None, stats
        alpha = np.zeros(size, np.float32)
        material = np.full(size, -1, np.int32)
        objlight = np.zeros((n_lights, size), np.float32)
        obj_a = np.zeros(size, np.float32)
        gathered = np.zeros((size, 3), np.float32) if getattr(integrator, "bounce", None) is not None else None
        bg_frac = np.zeros(size, np.float32)
        bg_vis = np.ones((n_lights, size), np.float32)
        per_chunk = max(1, MAX_LANES // spp)
        rays_total = 0
        traced_pixels = 0
        for s in range(0, len(pixels), per_chunk):
            chunk = pixels[s:s + per_chunk]
            pix, k, o, d, centre, weight = self.lanes(kind, chunk, spp, key)
            maxt = np.full(len(pix), np.inf)
            may = _rays_meet_sphere(o, d, bounds, maxt)
            # the pixels with at least one lane that may hit: trace all their lanes through qc_aov
            # (the reduction is per pixel over its spp lanes); the others only meet the real
            # scene, where the object's new shadows are traced
            pix_may = np.zeros(len(chunk), bool)
            pix_may[np.flatnonzero(may) // spp] = True
            lane_sel = np.repeat(pix_may, spp)
            rays = 0
            if pix_may.any():
                sub = chunk[pix_may]
                cols, r1, bg_hit, vis = self._trace_lanes(integrator, scene, proxy_scene, pix[lane_sel], k[lane_sel],
                                                          o[lane_sel], d[lane_sel], key)
                rays += r1
                cols = sample_columns(integrator, [c.reshape(len(sub), spp) for c in cols])
                lw = None if weight is None else weight[lane_sel].reshape(len(sub), spp)
                if lw is not None:  # solid glass: each lane weighs its transmitted weight
                    cols[WEIGHT] = (cols[WEIGHT] * lw).astype(np.float32)
                res = reduce_samples(cols, centre[lane_sel].reshape(len(sub), spp).astype(np.float32), spp, n_lights)
                alpha[sub] = res["alpha"] if lw is None else self._per_transmit(sub, res["alpha"])
                material[sub] = res["material"]
                obj_a[sub] = res["objlight_a"]
                if gathered is not None:
                    gathered[sub] = res["bounce"]
                for i in range(n_lights):
                    objlight[i, sub] = res["objlight"][i]
                self._store_background(sub, spp, bg_hit, vis, bg_frac, bg_vis, lw)
                traced_pixels += len(sub)
            rest = ~lane_sel
            if rest.any() and proxy_scene and n_lights:
                sub = chunk[~pix_may]
                t_proxy, r2 = self._proxy_t(proxy_scene, o[rest], d[rest])
                bg_hit = np.isfinite(t_proxy)
                vis, r3 = self._shadow_vis(integrator, scene, pix[rest], k[rest], o[rest], d[rest], t_proxy, bg_hit, key)
                rays += r2 + r3
                lw = None if weight is None else weight[rest].reshape(len(sub), spp)
                self._store_background(sub, spp, bg_hit, vis, bg_frac, bg_vis, lw)
            rays_total += rays
        stats.update(pixels=traced_pixels, rays=rays_total)
        hits = SecondaryHits(alpha=alpha.reshape(h, w), material=material.reshape(h, w),
                             objlight=objlight.reshape(n_lights, h, w), objlight_a=obj_a.reshape(h, w),
                             background_fraction=bg_frac.reshape(h, w),
                             background_visibility=bg_vis.reshape(n_lights, h, w),
                             bounce=None if gathered is None else gathered.reshape(h, w, 3))
        return hits, stats

    def _per_transmit(self, sub: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Σ w·(…)/spp on solid-glass pixels divided by their 1 − f (at most 1); as is elsewhere."""
        solid = self.solid_pixel[sub]
        t = self.transmit[sub]
        with np.errstate(invalid="ignore", divide="ignore"):
            y = np.where(t > 0, np.minimum(x / np.where(t > 0, t, 1.0), 1.0), 0.0)
        return np.where(solid, y, x).astype(np.float32)

    def _store_background(self, sub, spp, bg_hit, vis, bg_frac, bg_vis, weight=None):
        bh = bg_hit.reshape(len(sub), spp).astype(np.float32)
        if weight is not None:  # solid glass: the lanes' transmitted weights
            bh = (bh * weight).astype(np.float32)
            nb = bh.sum(axis=1)
            bg_frac[sub] = self._per_transmit(sub, nb / spp)
            for i in range(vis.shape[0]):
                vi = vis[i].reshape(len(sub), spp)
                bg_vis[i, sub] = np.where(nb > 0, (vi * bh).sum(axis=1) / np.where(nb > 0, nb, 1), 1.0)
            return
        nb = bh.sum(axis=1)
        bg_frac[sub] = nb / spp
        for i in range(vis.shape[0]):
            vi = vis[i].reshape(len(sub), spp)
            bg_vis[i, sub] = np.where(nb > 0, (vi * bh).sum(axis=1) / np.maximum(nb, 1), 1.0)

    @staticmethod
    def _proxy_t(proxy_scene, o, d):
        """Distance to the first proxy triangle (+inf for none) of one scene or a list."""
        f = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32))  # noqa: E731
        scenes = proxy_scene if isinstance(proxy_scene, list) else [proxy_scene]
        ray = mi.Ray3f(mi.Point3f(f(o[:, 0]), f(o[:, 1]), f(o[:, 2])), mi.Vector3f(f(d[:, 0]), f(d[:, 1]), f(d[:, 2])))
        t = np.full(len(o), np.inf)
        for sc in scenes:
            if sc is None:
                continue
            pi = sc.ray_intersect_preliminary(ray, coherent=False)
            ti = dr.select(pi.is_valid(), pi.t, dr.inf)
            dr.eval(ti)
            t = np.minimum(t, np.asarray(ti, np.float64))
        return t, len(o) * len(scenes)

    @staticmethod
    def _shadow_vis(integrator, scene, pix, k, o, d, t_proxy, bg_hit, key):
        """Visibility of every light past the CG casters from the proxy points the lanes met."""
        f = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32))  # noqa: E731
        models = integrator.lights.models
        n = len(pix)
        vis = np.ones((len(models), n), np.float32)
        casters = integrator.casters if integrator.casters_set else scene
        sel = np.flatnonzero(bg_hit)
        rays = 0
        if len(sel) and len(models) and casters is not None:
            q = o[sel] + t_proxy[sel, None] * d[sel]
            qp = mi.Point3f(*(f(q[:, c]) for c in range(3)))
            eps = f(2e-4 * (1.0 + np.abs(q).max(axis=1)))
            for i, light in enumerate(models):
                u = mi.Point2f(f(_hash_uniform(key, pix[sel], k[sel], 8 + 2 * i)),
                               f(_hash_uniform(key, pix[sel], k[sel], 9 + 2 * i)))
                dl, maxt = light.sample(qp, u)
                sray = mi.Ray3f(qp + dl * eps, dl)   # a hair off the proxy surface, toward the light
                sray.maxt = maxt
                blocked = casters.ray_test(sray)
                dr.eval(blocked)
                vis[i, sel] = 1.0 - np.asarray(blocked, np.float32)
                rays += len(sel)
        return vis, rays

    @staticmethod
    def _trace_lanes(integrator, scene, proxy_scene, pix, k, o, d, key):
        n = len(pix)
        f = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32))  # noqa: E731
        ray = mi.Ray3f(mi.Point3f(f(o[:, 0]), f(o[:, 1]), f(o[:, 2])),
                       mi.Vector3f(f(d[:, 0]), f(d[:, 1]), f(d[:, 2])))
        rays = 0
        t_proxy = np.full(n, np.inf)
        if proxy_scene:
            t_proxy, rays = SecondaryPass._proxy_t(proxy_scene, o, d)
            ray.maxt = mi.Float(np.ascontiguousarray(np.where(np.isfinite(t_proxy), t_proxy, np.inf), dtype=np.float32))
        rng = lane_rng(key, mi.UInt32(np.ascontiguousarray(pix, dtype=np.uint32)),
                       mi.UInt32(np.ascontiguousarray(k, dtype=np.uint32)))
        _, _, aovs = integrator.sample(scene, LaneSampler(rng), ray, None, dr.full(mi.Bool, True, n))
        dr.eval(*aovs)
        cols = [np.asarray(a, dtype=np.float32) for a in aovs]
        named = sample_columns(integrator, cols)
        rays += int(named[table.RAYS].sum(dtype=np.float64))
        # the proxy point each lane met instead of the object: the new shadows there
        bg_hit = np.isfinite(t_proxy) & (named[table.WEIGHT] <= 0)
        vis, r = SecondaryPass._shadow_vis(integrator, scene, pix, k, o, d, t_proxy, bg_hit, key)
        rays += r
        return cols, rays, bg_hit, vis
