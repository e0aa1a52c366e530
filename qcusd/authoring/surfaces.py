"""What the shot's proxies put under a pixel, for the authoring commands: the G-buffer the
renderer uses (qcusd.proxy.build_gbuffer, so a click lands where the render's shadows land),
its 3-D points in a region, and the surface point and normal under a clicked pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..exceptions import AuthoringError
from ..proxy.gbuffer import build_gbuffer
from ..values import Camera, GBuffer
from .plane_fit import PlaneFit, fit_plane

#: half-size (pixels) of the window whose points give a clicked surface's local plane
PROBE_RADIUS = 7
#: the local plane's inlier distance, relative to the view depth (1 cm at 1 m)
PROBE_THRESHOLD = 0.01


@dataclass(frozen=True)
class ShotSurfaces:
    """The proxies' G-buffer of a shot: ``paths[i]`` is the prim of ``gbuffer.proxy_id == i``."""

    camera: Camera
    gbuffer: GBuffer
    paths: tuple[str, ...]
    kinds: tuple[str, ...]

    def ids(self, prims: list[str] | None) -> list[int]:
        """Proxy ids of ``prims`` (all when None); AuthoringError naming one that is no proxy."""
        if not prims:
            return list(range(len(self.paths)))
        out = []
        for p in prims:
            if p not in self.paths:
                raise AuthoringError(f"<{p}>: not a proxy of the shot (expected one of "
                                     f"{', '.join(self.paths) or 'none'})")
            out.append(self.paths.index(p))
        return out


def shot_surfaces(shot, only: list[str] | None = None, *, unmasked: bool = False) -> ShotSurfaces:
    """The G-buffer of a read shot's proxies, or of only the prims ``only`` (then each is seen
    where it is, even behind another proxy); ``unmasked``: everywhere the proxies have geometry,
    ignoring their qc:mask (a depth map masked to the objects still measures the table around
    them). AuthoringError when there is no camera or proxy."""
    if shot.camera is None:
        raise AuthoringError(f"{shot.path}: no readable QcPlate and camera (expected both, to cast the plate's rays)")
    proxies = list(shot.proxies)
    if only:
        paths = [p.path for p in proxies]
        for name in only:
            if name not in paths:
                raise AuthoringError(f"<{name}>: not a proxy of the shot (expected one of {', '.join(paths) or 'none'})")
        proxies = [p for p in proxies if p.path in only]
    if unmasked:
        proxies = [replace(p, mask=None) for p in proxies]
    if not proxies:
        raise AuthoringError(f"{shot.path}: no proxies (expected a QcMock3D depth map or a QcProxyAPI gprim)")
    g = build_gbuffer(shot.camera, proxies)
    return ShotSurfaces(shot.camera, g, tuple(p.path for p in proxies), tuple(p.kind for p in proxies))


def _pixel(surfaces: ShotSurfaces, x: float, y: float, what: str) -> tuple[int, int]:
    h, w = surfaces.gbuffer.shape
    if not (np.isfinite(x) and np.isfinite(y) and 0 <= x < w and 0 <= y < h):
        raise AuthoringError(f"{what} {x:g},{y:g}: outside the {w}x{h} plate")
    return int(x), int(y)


def region_points(surfaces: ShotSurfaces, region: tuple[int, int, int, int] | None,
                  prims: list[str] | None = None) -> np.ndarray:
    """World points (N, 3) of the proxies ``prims`` (all when None) in the pixel rectangle
    ``region`` = (x0, y0, x1, y1), x1/y1 exclusive (the whole plate when None)."""
    g = surfaces.gbuffer
    h, w = g.shape
    x0, y0, x1, y1 = region if region is not None else (0, 0, w, h)
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise AuthoringError(f"--region {x0},{y0},{x1},{y1}: expected 0 <= x0 < x1 <= {w} and 0 <= y0 < y1 <= {h}")
    ids = surfaces.ids(prims)
    sel = np.isin(g.proxy_id[y0:y1, x0:x1], ids)
    pts = g.position[y0:y1, x0:x1][sel]
    return pts[np.all(np.isfinite(pts), axis=1)].astype(np.float64)


def points_at_pixels(surfaces: ShotSurfaces, pixels, prims: list[str] | None = None) -> np.ndarray:
    """The proxy point (3,) under each pixel (x, y) of ``pixels``; AuthoringError for a pixel no
    proxy covers."""
    g = surfaces.gbuffer
    ids = surfaces.ids(prims)
    out = []
    for x, y in pixels:
        ix, iy = _pixel(surfaces, x, y, "--points")
        if g.proxy_id[iy, ix] not in ids or not np.all(np.isfinite(g.position[iy, ix])):
            raise AuthoringError(f"--points {x:g},{y:g}: no proxy point there (expected a pixel the depth map "
                                 "or a proxy covers)")
        out.append(g.position[iy, ix].astype(np.float64))
    return np.array(out)


@dataclass(frozen=True)
class SurfaceHit:
    """Where the camera ray through a pixel meets a proxy: ``point`` and unit ``normal`` (toward
    the camera) in world space, the proxy's prim, and the local plane fitted there."""

    point: np.ndarray
    normal: np.ndarray
    proxy: str
    local: PlaneFit


def surface_at(surfaces: ShotSurfaces, x: float, y: float, *, radius: int = PROBE_RADIUS) -> SurfaceHit:
    """The surface under plate position (x, y): the local plane of the winning proxy's points in a
    (2·radius + 1)² window (robust, :func:`fit_plane`; exact on a planar proxy, and it averages a
    depth sensor's noise), intersected with the pixel's camera ray."""
    g = surfaces.gbuffer
    ix, iy = _pixel(surfaces, x, y, "--at")
    pid = int(g.proxy_id[iy, ix])
    if pid < 0:
        raise AuthoringError(f"--at {x:g},{y:g}: no proxy there (expected a pixel on a proxy surface)")
    h, w = g.shape
    ys, xs = slice(max(iy - radius, 0), min(iy + radius + 1, h)), slice(max(ix - radius, 0), min(ix + radius + 1, w))
    win = g.position[ys, xs][g.proxy_id[ys, xs] == pid]
    win = win[np.all(np.isfinite(win), axis=1)].astype(np.float64)
    if len(win) < 3:
        raise AuthoringError(f"--at {x:g},{y:g}: <{surfaces.paths[pid]}> has {len(win)} points within {radius} px "
                             "(expected a pixel on that proxy's surface)")
    cam = surfaces.camera
    depth = float(np.median(cam.project(win)[2]))
    local = fit_plane(win, threshold=max(PROBE_THRESHOLD * depth, 1e-9), iterations=100, seed=ix * 7919 + iy,
                      toward=cam.position if cam.projection == "perspective" else cam.position - 1e9 * cam.forward)
    o, d = cam.pixel_rays(np.array([x]), np.array([y]))
    o, d = o[0], d[0]
    denom = float(local.normal @ d)
    if abs(denom) < 1e-9:
        raise AuthoringError(f"--at {x:g},{y:g}: the camera ray grazes <{surfaces.paths[pid]}> (expected a surface "
                             "the camera sees)")
    t = -(local.normal @ o + local.offset) / denom
    if t <= 0:
        raise AuthoringError(f"--at {x:g},{y:g}: <{surfaces.paths[pid]}> is behind the camera there")
    return SurfaceHit(o + t * d, local.normal, surfaces.paths[pid], local)
