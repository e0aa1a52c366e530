"""Refraction through solid glass: both interfaces of a closed proxy traced (beyond the book).

The proxy stage gives each refraction receiver with ``qc:proxy:glass = "solid"`` as a closed
world-space surface (:class:`~qcusd.values.GlassSolid`: an exact sphere, or a closed triangle
mesh with shading normals). Here each becomes a Mitsuba scene of its own, and a refraction lane
of one of its pixels is traced by :func:`qcusd.algebra.optics.solid_path`: the plate camera's ray
through the lane's sub-pixel position meets the solid (entry point and normal), is refracted in
(Snell, Ch. 7.3), intersected with the solid from inside, refracted out — or internally
reflected, up to ``MAX_INTERNAL_BOUNCES`` times, after which it carries no light — and leaves
from the exit point. Its weight is Π(1 − f_e) over the entry and the exit (Ch. 7.4's f_e at each).
A lane whose camera ray misses the solid (a pixel on the silhouette) passes by it: straight on,
weight 1. What is behind the glass is then met by the exit ray as by any refracted ray
(the proxies and the behind-glass mesh, then the CG object).
"""

from __future__ import annotations

import numpy as np

from qcusd.algebra.optics import PATH_LEFT, solid_path
from qcusd.backend import mitsuba
from qcusd.exceptions import RendererParameterError
from qcusd.values import GlassSolid

from .scenes import _check_mesh, build_mesh

mi = mitsuba()
import drjit as dr  # noqa: E402

__all__ = ["SolidGlass"]


def _solid_scene(i: int, s: GlassSolid) -> "mi.Scene":
    if s.sphere_radius > 0:
        c = np.asarray(s.sphere_center, np.float64).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or not np.isfinite(s.sphere_radius):
            raise RendererParameterError(f"GlassSolid[{i}].sphere_center must be a finite 3-vector, got {c}")
        return mi.load_dict({"type": "scene", "solid": {"type": "sphere", "center": c.tolist(),
                                                        "radius": float(s.sphere_radius)}})
    pts, faces, nrm = _check_mesh(f"GlassSolid[{i}]", s.points, s.faces, s.normals)
    if len(faces) == 0:
        raise RendererParameterError(f"GlassSolid[{i}].faces is empty and sphere_radius is {s.sphere_radius} "
                                     "(expected a closed mesh or a sphere)")
    return mi.load_dict({"type": "scene", "solid": build_mesh("solid", pts, faces, nrm)})


class SolidGlass:
    """The solid-glass receivers of a shot, ready to trace."""

    def __init__(self, solids: list[GlassSolid]):
        self.scenes: dict[int, "mi.Scene"] = {}
        self.ior: dict[int, float] = {}
        self.bounds: dict[int, tuple[np.ndarray, float]] = {}  # a sphere around each solid
        for i, s in enumerate(solids):
            if not np.isfinite(s.ior) or s.ior <= 0:
                raise RendererParameterError(f"GlassSolid[{i}].ior must be finite and > 0, got {s.ior}")
            self.scenes[int(s.proxy_id)] = _solid_scene(i, s)
            self.ior[int(s.proxy_id)] = float(s.ior)
            if s.sphere_radius > 0:
                self.bounds[int(s.proxy_id)] = (np.asarray(s.sphere_center, np.float64), float(s.sphere_radius))
            else:
                pts = np.asarray(s.points, np.float64)
                c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
                self.bounds[int(s.proxy_id)] = (c, float(np.linalg.norm(pts - c, axis=1).max()))

    @property
    def proxy_ids(self) -> np.ndarray:
        return np.asarray(sorted(self.scenes), np.int64)

    @staticmethod
    def intersect(scene, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit (t > 0, inf where none; the shading normal) of rays with one solid."""
        f = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32))  # noqa: E731
        ray = mi.Ray3f(mi.Point3f(f(o[:, 0]), f(o[:, 1]), f(o[:, 2])), mi.Vector3f(f(d[:, 0]), f(d[:, 1]), f(d[:, 2])))
        si = scene.ray_intersect(ray)
        n = si.sh_frame.n
        dr.eval(si.t, n)
        valid = np.asarray(si.is_valid(), bool)
        t = np.where(valid, np.asarray(si.t, np.float64), np.inf)
        return t, np.stack([np.asarray(c, np.float64) for c in n], -1)

    def trace(self, proxy_id: np.ndarray, origin: np.ndarray, direction: np.ndarray):
        """Camera rays (N, 3) of lanes on the solids' pixels (``proxy_id`` (N,)) through the solid.

        Returns ``(entered, exit_point, exit_direction, weight)``: ``entered`` (N,) where the ray
        met its solid, and for those the ray leaving it and its transmitted weight (0 for a ray
        trapped by total internal reflection); elsewhere the inputs, weight 1."""
        o = np.array(origin, np.float64).reshape(-1, 3)
        d = np.array(direction, np.float64).reshape(-1, 3)
        pid = np.asarray(proxy_id, np.int64).reshape(-1)
        entered = np.zeros(len(o), bool)
        w = np.ones(len(o))
        for p, scene in self.scenes.items():
            sel = np.flatnonzero(pid == p)
            if len(sel) == 0:
                continue
            # start each camera ray just before the solid's bounding sphere: Mitsuba intersects in
            # float32, and an origin far away (the book's orthographic camera is 10⁴ units off)
            # would cost the entry point its precision
            c, r = self.bounds[p]
            t0 = np.maximum(np.einsum("ij,ij->i", c - o[sel], d[sel]) - 1.01 * r - 1e-6, 0.0)
            start = o[sel] + t0[:, None] * d[sel]
            t, n = self.intersect(scene, start, d[sel])
            hit = np.isfinite(t)
            sel = sel[hit]
            if len(sel) == 0:
                continue
            entry = start[hit] + t[hit, None] * d[sel]
            xo, xd, xw, status = solid_path(entry, d[sel], n[hit], self.ior[p],
                                            lambda a, b, sc=scene: self.intersect(sc, a, b))
            entered[sel] = True
            o[sel], d[sel] = xo, xd
            w[sel] = np.where(status == PATH_LEFT, xw, 0.0)
        return entered, o, d, w
