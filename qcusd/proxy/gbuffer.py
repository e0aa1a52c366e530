"""The proxies' G-buffer: one winning proxy per plate pixel (Ch. 6–7, 11.2; DESIGN.md).

Winner: among the proxies with a hit and mask coverage > 0 at a pixel, the one with the
highest ``layer`` ("higher wins where masks overlap"); among equal layers the nearest (least
view depth); exact ties go to the earlier proxy in the list.

Fields where no proxy wins (proxy_id −1): position/normal NaN, depth +inf, coverage 0,
receives 0, ior 1, thickness 0, thickness_scale 0, reflectance 0, roughness 0, holdout False.
``view`` is the unit eye vector E of every pixel's ray (Camera.view_vectors on that ray).
``light_pixels``/``light_points`` (only with a "lightPath" normal map and the lights given):
the normal map's pixels and, per shadow-casting light, their points at that light's Ch. 7.1
height.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..algebra.optics import mixing_weight
from ..imageops import dilate
from ..values import Camera, GBuffer, ProxyMesh, ProxySpec, Receives
from .discontinuity import DEFAULT_MAX_SLOPE
from .lightpath import light_image_directions, light_path_height
from .proxymesh import build_proxy_mesh
from .rays import plate_rays, view_depth
from .solid import glass_solids
from .surface import proxy_surface

__all__ = ["build_gbuffer"]


def build_gbuffer(camera: Camera, proxies: list[ProxySpec], *, lights=None,
                  max_slope: float = DEFAULT_MAX_SLOPE) -> GBuffer:
    """The plate-aligned G-buffer of ``proxies`` seen by ``camera`` (float32 images).

    ``max_slope`` is the depth-discontinuity threshold used for depth-map normals
    (:mod:`qcusd.proxy.discontinuity`). When some proxy receives refraction, ``behind`` is the
    G-buffer of the others (what the glass hides; the refracted rays continue into it).
    ``lights``: the shadow-casting LightSpecs in index order; with a "lightPath" normal map
    among the proxies, ``light_pixels``/``light_points`` hold each light's shading positions
    there (Ch. 7.1).

    ``under`` is the G-buffer of what the winner partly covers, for its anti-aliased mask edges
    (coverage below 1): per pixel the best of the other proxies, everywhere (so that its
    positions and footprints are those of a whole surface), but receiving nothing outside
    those edge pixels — the edge pixel's uncovered part gets its own shadow.

    ``solids``: the refraction receivers with ``qc:proxy:glass`` "solid" (by default the closed
    ones) as world-space closed surfaces (:func:`qcusd.proxy.solid.glass_solids`).
    """
    rays = plate_rays(camera)
    surfaces = [proxy_surface(rays, spec, max_slope=max_slope) for spec in proxies]
    g = _merge(camera, rays, proxies, surfaces, lights=lights)
    partial = (g.proxy_id >= 0) & (g.coverage < 1.0)
    if partial.any():
        under = _merge(camera, rays, proxies, surfaces, exclude=np.where(g.proxy_id >= 0, g.proxy_id, -2),
                       lights=lights)
        band = partial & (under.proxy_id >= 0)
        if band.any():
            under.receives = np.where(band, under.receives, 0).astype(under.receives.dtype)
            under.coverage = np.where(band, under.coverage, 0.0).astype(np.float32)  # > 0: the band
            g.under = under
    if any(int(p.receives) & int(Receives.REFRACTION) for p in proxies):
        g.behind = _merge(camera, rays, proxies, surfaces, skip_refraction=True)
        g.behind_mesh = behind_glass_mesh(g)
        g.solids = glass_solids(proxies)  # the closed receivers traced as solid glass (beyond the book)
    return g


def behind_glass_mesh(g: GBuffer, margin: int = 8) -> ProxyMesh | None:
    """Ch. 15: the real scene behind the refraction receivers, for the refracted rays — the
    ``behind`` G-buffer's proxies meshed within ``margin`` px (an L1 diamond, stopping at the
    border) of the valid refraction receivers only; None without either."""
    if g.behind is None:
        return None
    h, w = g.shape
    pos = np.asarray(g.position, dtype=np.float64).reshape(h, w, 3)
    nrm = np.asarray(g.normal, dtype=np.float64).reshape(h, w, 3)
    valid = (np.asarray(g.proxy_id).reshape(h, w) >= 0) & np.all(np.isfinite(pos), axis=-1) \
        & np.all(np.isfinite(nrm), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        valid &= np.all(np.isfinite(nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)), axis=-1)
    receivers = valid & ((np.asarray(g.receives).reshape(h, w) & int(Receives.REFRACTION)) != 0)
    if not receivers.any():
        return None
    near = dilate(receivers, margin, footprint="diamond")
    b = dataclasses.replace(g.behind, proxy_id=np.where(near, g.behind.proxy_id, -1), behind=None)
    return build_proxy_mesh(b)


def _merge(camera: Camera, rays, proxies: list[ProxySpec], surfaces, *, skip_refraction: bool = False,
           exclude: np.ndarray | None = None, lights=None) -> GBuffer:
    """Merge the proxies' surfaces: per pixel the winner. ``exclude`` (H, W) int: a proxy id
    that may not win at each pixel, −2 = the pixel takes no proxy at all (the ``under`` layer)."""
    h, w = rays.shape
    position = np.full((h, w, 3), np.nan, np.float32)
    normal = np.full((h, w, 3), np.nan, np.float32)
    depth = np.full((h, w), np.inf, np.float64)
    coverage = np.zeros((h, w), np.float32)
    thickness = np.zeros((h, w), np.float32)
    proxy_id = np.full((h, w), -1, np.int32)
    best_layer = np.full((h, w), np.iinfo(np.int64).min, np.int64)

    light_path = {}  # proxy index → its surface, for the per-light heights
    for i, spec in enumerate(proxies):
        if skip_refraction and int(spec.receives) & int(Receives.REFRACTION):
            continue
        s = surfaces[i]
        if s.map_region is not None:
            light_path[i] = s
        layer = int(spec.layer)
        win = s.hit & (s.coverage > 0) & ((layer > best_layer) | ((layer == best_layer) & (s.depth < depth)))
        if exclude is not None:
            win &= (exclude != i) & (exclude != -2)
        if not win.any():
            continue
        win3 = win[..., None]
        best_layer[win] = layer
        proxy_id[win] = i
        np.copyto(depth, s.depth, where=win)
        np.copyto(position, s.position, where=win3, casting="same_kind")
        np.copyto(normal, s.normal, where=win3, casting="same_kind")
        np.copyto(coverage, s.coverage, where=win, casting="same_kind")
        np.copyto(thickness, s.thickness, where=win, casting="same_kind")

    def per_proxy(values, none, dtype):
        table = np.asarray([none] + list(values), dtype=dtype)
        return table[proxy_id + 1]

    light_pixels = light_points = None
    if light_path and lights:
        won = np.isin(proxy_id, list(light_path))
        light_pixels = np.flatnonzero(won)
        flat_id = proxy_id.ravel()[light_pixels]
        light_points = np.repeat(position.reshape(-1, 3)[light_pixels][None], len(lights), axis=0)
        for i, s in light_path.items():
            mine = flat_id == i
            for k, light in enumerate(lights):
                toward = light_image_directions(camera, s.position, light)
                z = light_path_height(s.map_normals, s.map_region, toward, pixel_size=s.pixel_size)
                # p_S moved toward the viewer by z′ along its pixel ray (as the Poisson heights)
                t = rays.t_of_depth(view_depth(camera, np.where(s.hit[..., None], s.position, 0.0)) - z)
                p = rays.point_at(np.where(s.hit & np.isfinite(z), t, np.nan))
                q = p.reshape(-1, 3)[light_pixels]
                sel = mine & np.all(np.isfinite(q), axis=-1)
                light_points[k][sel] = q[sel]

    receives = per_proxy([int(p.receives) for p in proxies], 0, np.uint8)
    ior = per_proxy([p.ior for p in proxies], 1.0, np.float32)
    reflectance = per_proxy([p.reflectance for p in proxies], 0.0, np.float32)
    # Ch. 7.4's mixing weight, once per shot (the renderer's fresnel.F and the compositor read it)
    valid = (proxy_id >= 0) & np.all(np.isfinite(position), axis=-1) & np.all(np.isfinite(normal), axis=-1)
    fresnel = mixing_weight(normal, rays.eye.astype(np.float32), ior, reflectance,
                            (receives & int(Receives.REFRACTION)) != 0, (receives & int(Receives.REFLECTION)) != 0,
                            valid)
    return GBuffer(
        position=position,
        normal=normal,
        depth=depth.astype(np.float32),
        coverage=coverage,
        proxy_id=proxy_id,
        receives=receives,
        view=rays.eye.astype(np.float32),
        ior=ior,
        thickness=thickness,
        thickness_scale=per_proxy([p.thickness for p in proxies], 0.0, np.float32),
        reflectance=reflectance,
        fresnel=fresnel,
        roughness=per_proxy([p.roughness for p in proxies], 0.0, np.float32),
        holdout=per_proxy([bool(p.holdout) for p in proxies], False, bool),
        light_pixels=light_pixels,
        light_points=None if light_points is None else light_points.astype(np.float32),
    )
