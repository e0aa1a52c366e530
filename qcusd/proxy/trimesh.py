"""Ray intersection with a triangle mesh proxy (``kind == "mesh"``).

Two back ends give the same answer:

* ``"numpy"``: a vectorised Möller–Trumbore test of every ray against every triangle (rays that
  miss the mesh's bounding box are skipped first). Cost ∝ rays × triangles: for small meshes.
* ``"mitsuba"``: Mitsuba's BVH (``scene.ray_intersect_preliminary``, float32) finds the triangle
  each ray hits; t and the normal are then recomputed in float64 on that triangle, so the
  precision does not depend on the back end. Mitsuba is reached only through
  :func:`qcusd.backend.mitsuba`.

``"auto"`` picks numpy up to ``NUMPY_MAX_FACES`` triangles and Mitsuba above (numpy again if
Mitsuba cannot be loaded on this machine).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import QcusdError
from ..algebra.vec import cross, dot, unit

__all__ = ["intersect_triangles", "NUMPY_MAX_FACES"]

NUMPY_MAX_FACES = 48
_CHUNK = 1 << 22  # ray × triangle pairs per numpy batch


def _face_normals(v0, v1, v2):
    return unit(cross(v1 - v0, v2 - v0))


def _aabb_enter(o, d, lo, hi, t_min):
    """Ray parameter where each ray enters the box [lo, hi] (≥ t_min), NaN where it misses."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        ta, tb = (lo - o) * inv, (hi - o) * inv
    tlo = np.minimum(ta, tb)
    thi = np.maximum(ta, tb)
    tlo = np.where(np.isnan(tlo), -np.inf, tlo).max(axis=1)  # NaN: parallel ray on a slab face
    thi = np.where(np.isnan(thi), np.inf, thi).min(axis=1)
    hit = (tlo <= thi) & (thi > t_min)
    return np.where(hit, np.maximum(tlo, t_min), np.nan)


def _mt(o, d, v0, e1, e2, eps=1e-12):
    """Möller–Trumbore for rays (R, 1, 3) × triangles (1, F, 3): t (R, F), NaN where missed."""
    pvec = cross(d, e2)
    det = dot(e1, pvec)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tvec = o - v0
        u = dot(tvec, pvec) * inv
        qvec = cross(tvec, e1)
        v = dot(d, qvec) * inv
        t = dot(e2, qvec) * inv
        ok = (np.abs(det) > eps) & (u >= 0) & (v >= 0) & (u + v <= 1)
    return np.where(ok, t, np.nan)


def _numpy(o, d, v0, v1, v2, t_min):
    n = len(o)
    t_out = np.full(n, np.inf)
    f_out = np.full(n, -1, np.int64)
    pts = np.concatenate([v0, v1, v2])
    cand = np.nonzero(np.isfinite(_aabb_enter(o, d, pts.min(axis=0), pts.max(axis=0), t_min)))[0]
    e1, e2 = v1 - v0, v2 - v0
    step = max(1, _CHUNK // max(1, len(v0)))
    for s in range(0, len(cand), step):
        idx = cand[s:s + step]
        t = _mt(o[idx, None, :], d[idx, None, :], v0[None], e1[None], e2[None])
        t = np.where(t > t_min[idx, None], t, np.inf)
        f = np.argmin(t, axis=1)
        tb = t[np.arange(len(idx)), f]
        t_out[idx] = tb
        f_out[idx] = np.where(np.isfinite(tb), f, -1)
    return t_out, f_out


def _mitsuba(o, d, points, faces, t_min):
    """The face each ray hits first (−1 = none), from Mitsuba's BVH."""
    from ..backend import mitsuba

    f = np.full(len(o), -1, np.int64)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 1e-6 * max(float(np.abs(np.concatenate([lo, hi])).max()), 1.0)
    t0 = _aabb_enter(o, d, lo - pad, hi + pad, t_min)
    cand = np.nonzero(np.isfinite(t0))[0]
    if len(cand) == 0:
        return f
    mi = mitsuba()
    mesh = mi.Mesh("qcusd_proxy", len(points), len(faces), has_vertex_normals=False,
                   has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(np.ascontiguousarray(points, np.float32).ravel())
    params["faces"] = mi.UInt32(np.ascontiguousarray(faces, np.uint32).ravel())
    params.update()
    scene = mi.load_dict({"type": "scene", "proxy": mesh})
    # start each ray where it enters the mesh's box (never before t_min): float32 origins stay
    # close to the geometry, and hits behind the near limit are not returned
    o0 = o[cand] + d[cand] * t0[cand, None]
    ray = mi.Ray3f(mi.Point3f(*np.ascontiguousarray(o0.T, np.float32)),
                   mi.Vector3f(*np.ascontiguousarray(d[cand].T, np.float32)))
    pi = scene.ray_intersect_preliminary(ray)
    valid = np.asarray(pi.is_valid(), bool)
    f[cand] = np.where(valid, np.asarray(pi.prim_index, np.int64), -1)
    return f


def intersect_triangles(points: np.ndarray, faces: np.ndarray, origin: np.ndarray,
                        direction: np.ndarray, *, t_min=0.0,
                        method: str = "auto") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest hit of rays with triangles: (t (...,), unit face normal (..., 3), face (...,)).

    ``points`` (V, 3) and ``faces`` (F, 3) in the rays' space; t = inf, normal NaN, face −1
    where a ray misses. The normal follows the face winding (right-handed), not yet oriented
    toward the camera.
    """
    shape = np.shape(origin)[:-1]
    o = np.asarray(origin, np.float64).reshape(-1, 3)
    d = np.asarray(direction, np.float64).reshape(-1, 3)
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    fc = np.asarray(faces, np.int64).reshape(-1, 3)
    t_min = np.broadcast_to(np.asarray(t_min, np.float64), shape).reshape(-1)
    if len(fc) == 0 or len(o) == 0:
        return (np.full(shape, np.inf), np.full(shape + (3,), np.nan), np.full(shape, -1, np.int64))
    if fc.min() < 0 or fc.max() >= len(pts):
        raise ValueError(f"mesh faces index {fc.min()}..{fc.max()} but there are {len(pts)} points")
    v0, v1, v2 = pts[fc[:, 0]], pts[fc[:, 1]], pts[fc[:, 2]]
    if method not in ("auto", "numpy", "mitsuba"):
        raise ValueError(f"intersect_triangles: method must be auto, numpy or mitsuba, not {method!r}")
    f = None
    if method == "mitsuba" or (method == "auto" and len(fc) > NUMPY_MAX_FACES):
        try:
            f = _mitsuba(o, d, pts, fc, t_min)
        except (ImportError, QcusdError):
            if method == "mitsuba":
                raise
            f = None  # "auto" without a usable Mitsuba: the numpy test gives the same answer
    if f is None:
        t, f = _numpy(o, d, v0, v1, v2, t_min)
    else:
        t = np.full(len(o), np.inf)
        hit = f >= 0
        fi = f[hit]
        # exact float64 t on the triangle's plane (no edge test: Mitsuba already decided)
        nrm = cross(v1[fi] - v0[fi], v2[fi] - v0[fi])
        with np.errstate(divide="ignore", invalid="ignore"):
            th = dot(v0[fi] - o[hit], nrm) / dot(d[hit], nrm)
        t[hit] = np.where(np.isfinite(th) & (th > t_min[hit]), th, np.inf)
        f = np.where(np.isfinite(t), f, -1)
    n = np.full((len(o), 3), np.nan)
    hit = f >= 0
    n[hit] = _face_normals(v0[f[hit]], v1[f[hit]], v2[f[hit]])
    return t.reshape(shape), n.reshape(shape + (3,)), f.reshape(shape)
