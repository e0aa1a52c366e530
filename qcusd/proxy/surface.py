"""One proxy's surface as plate-aligned images, before proxies compete for pixels.

:class:`ProxySurface` is an internal value of qcusd.proxy (not part of values.py): what
:func:`proxy_surface` computes for a single :class:`~qcusd.values.ProxySpec` and
:func:`qcusd.proxy.gbuffer.build_gbuffer` merges.

The mask decides where a proxy's edges are (Ch. 6.2–6.3, 15.2): with a mask, a plane is
unbounded (its width/length are ignored) and a closed gprim's nearest hit is used wherever the
mask covers; without a mask the geometry's own extent is used and coverage is 1 where it is
hit. Pixels the mask covers but the geometry does not reach (a sphere's mask drawn larger than
its silhouette) have no hit: the geometry cannot be invented there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ShotError
from ..values import ProxySpec
from ..algebra.vec import apply, dot, norm, unit
from .depthmap import depth_valid, normals_from_positions, unproject_depth
from .discontinuity import DEFAULT_MAX_SLOPE
from .gprims import GPRIM_KINDS, intersect_gprim
from .normalmap import camera_to_world_normals, normal_map_positions, poisson_height
from .rays import PlateRays, view_depth
from .trimesh import intersect_triangles

__all__ = ["NORMAL_POSITIONS", "ProxySurface", "proxy_surface", "PROXY_KINDS"]

PROXY_KINDS = GPRIM_KINDS + ("mesh", "depth", "normal")
from ..vocabulary import NORMAL_POSITIONS  # noqa: E402  (ProxySpec.normal_positions, qc:normalPositions)


@dataclass
class ProxySurface:
    """A proxy's surface on the plate grid (float64; H, W = the plate).

    ``hit`` (H, W) bool: the proxy is there (geometry or data, and mask > 0). Where it is:
    ``position`` world point, ``normal`` unit world normal facing the eye, ``depth`` view depth,
    ``coverage`` the mask value (1 without a mask), ``thickness`` c ∈ [0, 1]. Elsewhere
    position/normal are NaN, depth +inf, coverage and thickness 0.

    A normal map with ``normal_positions = "lightPath"`` (Ch. 7.1) also keeps what its per-light
    heights are made from: ``map_normals`` (H, W, 3) camera space, ``map_region`` (H, W) bool
    (the shape) and ``pixel_size`` (the world size of a pixel on its plane); ``position`` is
    then its plane (Ch. 7.2, what reflections and the ambient pass use).
    """

    hit: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    coverage: np.ndarray
    thickness: np.ndarray
    map_normals: np.ndarray | None = None
    map_region: np.ndarray | None = None
    pixel_size: float = 1.0


def _plate_image(spec: ProxySpec, name: str, a, shape, channels=None) -> np.ndarray:
    arr = np.asarray(a)
    want = shape if channels is None else shape + (channels,)
    if arr.shape != want:
        got = "x".join(map(str, arr.shape[1::-1])) + ("" if arr.ndim < 3 else f"x{arr.shape[2]}")
        exp = f"{shape[1]}x{shape[0]}" + ("" if channels is None else f"x{channels}")
        raise ShotError(f"proxy {spec.path}: {name} is {got}, the plate is {exp}")
    return arr


def _mask(spec: ProxySpec, shape) -> np.ndarray | None:
    if spec.mask is None:
        return None
    m = _plate_image(spec, "mask", spec.mask, shape).astype(np.float64)
    return np.clip(np.nan_to_num(m, nan=0.0), 0.0, 1.0)


def _face_eye(n: np.ndarray, eye: np.ndarray) -> np.ndarray:
    flip = dot(n, eye) < 0
    n[flip] = -n[flip]
    return n


def proxy_surface(rays: PlateRays, spec: ProxySpec, *,
                  max_slope: float = DEFAULT_MAX_SLOPE) -> ProxySurface:
    """The surface of ``spec`` seen through every pixel ray (see the module docstring)."""
    cam = rays.camera
    shape = rays.shape
    eye = rays.eye
    mask = _mask(spec, shape)
    kind = spec.kind
    c_from_normal = True
    map_normals = map_region = None
    map_pixel = 1.0
    if kind in GPRIM_KINDS or kind == "mesh":
        # only the rays the mask covers (all of them without a mask) are traced
        sel = (mask > 0) if mask is not None else np.ones(shape, bool)
        o, d = rays.origin[sel], rays.direction[sel]
        t_min = max(float(cam.near), 0.0) / rays.cos_axis[sel]
        if kind == "mesh":
            if spec.mesh_points is None or spec.mesh_faces is None:
                raise ShotError(f"proxy {spec.path}: a mesh proxy needs mesh_points and mesh_faces")
            m = np.asarray(spec.to_world, np.float64)
            pts = apply(m[:3, :3], np.asarray(spec.mesh_points, np.float64).reshape(-1, 3)) + m[:3, 3]
            ts, ns, _ = intersect_triangles(pts, spec.mesh_faces, o, d, t_min=t_min,
                                            method=str(spec.params.get("method", "auto")))
        else:
            ts, ns = intersect_gprim(kind, spec.params, spec.to_world, o, d,
                                     bounded=mask is None, t_min=t_min)
        t = np.full(shape, np.inf)
        n = np.full(shape + (3,), np.nan)
        t[sel], n[sel] = ts, ns
        hit = np.isfinite(t)
        position = rays.point_at(np.where(hit, t, np.nan))
        normal = _face_eye(n, eye)
    elif kind == "depth":
        if spec.map is None:
            raise ShotError(f"proxy {spec.path}: a depth proxy needs a map")
        depth_map = _plate_image(spec, "depth map", spec.map, shape)
        hit = depth_valid(depth_map)
        if mask is not None:
            hit &= mask > 0  # outside the mask is outside D: never differenced across
        position = unproject_depth(rays, np.where(hit, depth_map, np.nan))
        normal = normals_from_positions(position, eye, hit, max_slope)
    elif kind == "normal":
        if spec.map is None:
            raise ShotError(f"proxy {spec.path}: a normal proxy needs a map")
        n_cam = _plate_image(spec, "normal map", spec.map, shape, 3).astype(np.float64)
        with np.errstate(invalid="ignore"):
            hit = np.all(np.isfinite(n_cam), axis=-1) & (norm(n_cam) > 0)
        anchor = np.asarray(spec.to_world, np.float64)[:3, 3]
        position = normal_map_positions(rays, anchor)
        hit &= np.all(np.isfinite(position), axis=-1)
        mode = getattr(spec, "normal_positions", "plane")
        if mode not in NORMAL_POSITIONS:
            raise ShotError(f"proxy {spec.path}: normal_positions must be one of {NORMAL_POSITIONS}, got {mode!r}")
        if mode != "plane":
            # heights are in world units: the pixel size at the plane's depth
            region = hit & ((mask > 0.5) if mask is not None else True)
            depth0 = view_depth(cam, np.where(hit[..., None], position, 0.0))
            if cam.projection == "perspective":
                pix = float(np.median(depth0[region])) / float(cam.fx) if region.any() else 1.0
            else:
                pix = 1.0 / float(cam.fx)
        if mode == "poisson":
            # Ch. 6.5.3: p_S moved toward the viewer by the Poisson height of the normals (h = 0
            # at the mask's edge)
            height = poisson_height(n_cam, region, pixel_size=pix)
            t = rays.t_of_depth(depth0 - height)
            position = rays.point_at(np.where(hit, t, np.nan))
        elif mode == "lightPath":
            # Ch. 7.1: one height per light, made by qcusd.proxy.gbuffer from these
            map_normals, map_region, map_pixel = n_cam, region, pix
        normal = camera_to_world_normals(cam, n_cam)
        # a normal map's normal faces the viewer by construction (n_z ≥ 0); under a pinhole a
        # grazing one may lean slightly away from the per-pixel E: remove that component
        # (mirroring it would flip its lateral part).
        normal = unit(normal - np.minimum(dot(normal, eye), 0.0)[..., None] * eye)
        # c: the thickness map (blue of an extended normal map), else N·E with the per-pixel eye
        # vector (Ch. 7.3: zero at the silhouette, which under a pinhole camera is where N ⊥ E,
        # not where the camera-space n_z vanishes)
        if spec.thickness_map is not None:
            c_from_normal = False
            c = _plate_image(spec, "thickness map", spec.thickness_map, shape).astype(np.float64)
            thickness = np.clip(np.nan_to_num(c, nan=0.0), 0.0, 1.0)
        else:
            c_from_normal = True  # c = N·E below, as for depth maps and gprims
    else:
        raise ShotError(f"proxy {spec.path}: unknown proxy kind {kind!r} (expected one of {PROXY_KINDS})")

    if mask is not None:
        hit &= mask > 0
        coverage = np.where(hit, mask, 0.0)
    else:
        coverage = hit.astype(np.float64)
    depth = np.where(hit, view_depth(cam, np.where(hit[..., None], position, 0.0)), np.inf)
    position = np.where(hit[..., None], position, np.nan)
    normal = np.where(hit[..., None], normal, np.nan)
    if c_from_normal:
        # Ch. 7.3 / 15.3: the thickness of a depth map or gprim is the normal's z toward the
        # viewer, c = N·E
        thickness = np.clip(np.nan_to_num(dot(normal, eye)), 0.0, 1.0)
    thickness = np.where(hit, thickness, 0.0)
    return ProxySurface(hit, position, normal, depth, coverage, thickness, map_normals, map_region, map_pixel)
