"""Ray intersection with the UsdGeom gprims used as masked-3D proxies (Ch. 6.3, 11.2, 15.2).

Object-space shapes follow the UsdGeom schemas (fallback values in brackets):

* Plane (width [2], length [2], axis [Z], doubleSided [true]): centred at the origin, normal
  along ``axis``; width/length lie along x/y for axis Z, z/y for axis X, x/z for axis Y.
* Cube (size [2]): the axis-aligned cube [−size/2, size/2]³.
* Sphere (radius [1]) at the origin.
* Cylinder (radius [1], height [2], axis [Z]): centred, spine along ``axis``, capped at
  ±height/2.
* Cone (radius [1], height [2], axis [Z]): centred, base disc of ``radius`` at −height/2, apex at
  +height/2 (pointing along +axis), capped at the base.

Rays are given in world space and taken to object space with the inverse of ``to_world``
(4x4, column vectors); the ray parameter t is unchanged by the affine map, so the hit point is
o + t·d in world space. Normals go back with the inverse transpose and are unit length; they
are not yet oriented toward the camera (the caller does that).

``bounded=False`` (a plane under a mask: the mask decides the edges) ignores the plane's
width/length. Closed gprims (cube, sphere, cylinder, cone) always use their own surface and
return its nearest hit in front of the ray start.
"""

from __future__ import annotations

import numpy as np

from ..algebra.vec import apply, unit

__all__ = ["GPRIM_KINDS", "intersect_gprim", "intersect_object_space", "axis_index"]

GPRIM_KINDS = ("plane", "cube", "sphere", "cylinder", "cone")

_AXES = {"X": 0, "Y": 1, "Z": 2}
# (width axis, length axis) for each plane axis (UsdGeomPlane)
_PLANE_WL = {0: (2, 1), 1: (0, 2), 2: (0, 1)}


def axis_index(axis) -> int:
    """The index 0/1/2 of a UsdGeom axis token "X"/"Y"/"Z" (or an int)."""
    if isinstance(axis, (int, np.integer)) and int(axis) in (0, 1, 2):
        return int(axis)
    try:
        return _AXES[str(axis).upper()]
    except KeyError:
        raise ValueError(f"gprim axis must be X, Y or Z, not {axis!r}") from None


def _nearest(cands, t_min, n):
    """The nearest candidate (t, normal) with t > t_min; t = inf where none."""
    best_t = np.full(n, np.inf)
    best_n = np.full((n, 3), np.nan)
    for t, nrm in cands:
        ok = np.isfinite(t) & (t > t_min) & (t < best_t)
        best_t = np.where(ok, t, best_t)
        best_n = np.where(ok[:, None], nrm, best_n)
    return best_t, best_n


def _quadratic(a, b, c):
    """Both real roots of a t² + b t + c = 0 (NaN where none); linear where a == 0."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        q = -0.5 * (b + np.copysign(sq, b))
        lin = np.abs(a) < 1e-300
        t1 = np.where(lin, -c / b, q / a)
        t2 = np.where(lin, np.nan, c / q)
    return t1, t2


def _axis_unit(ax: int, n: int, sign) -> np.ndarray:
    v = np.zeros((n, 3))
    v[:, ax] = sign
    return v


def _plane(o, d, params, bounded, t_min):
    ax = axis_index(params.get("axis", "Z"))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[:, ax] / d[:, ax]
    t = np.where(np.isfinite(t), t, np.nan)
    if bounded:
        wi, li = _PLANE_WL[ax]
        p = o + d * t[:, None]
        w = float(params.get("width", 2.0))
        ln = float(params.get("length", 2.0))
        inside = (np.abs(p[:, wi]) <= 0.5 * w) & (np.abs(p[:, li]) <= 0.5 * ln)
        t = np.where(inside, t, np.nan)
    nrm = _axis_unit(ax, len(t), 1.0)
    if not bool(params.get("doubleSided", True)):
        t = np.where(d[:, ax] < 0, t, np.nan)  # seen from the +axis side only
    return _nearest([(t, nrm)], t_min, len(t))


def _cube(o, d, params, t_min):
    h = 0.5 * float(params.get("size", 2.0))
    n = len(o)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        ta = (-h - o) * inv
        tb = (h - o) * inv
    tlo, thi = np.minimum(ta, tb), np.maximum(ta, tb)
    tlo = np.where(np.isnan(tlo), -np.inf, tlo)  # ray parallel to a slab, inside it
    thi = np.where(np.isnan(thi), np.inf, thi)
    t_enter = tlo.max(axis=1)
    t_exit = thi.min(axis=1)
    hit = t_enter <= t_exit
    cands = []
    for t, face in ((t_enter, tlo.argmax(axis=1)), (t_exit, thi.argmin(axis=1))):
        p = o + d * t[:, None]
        nrm = np.zeros((n, 3))
        nrm[np.arange(n), face] = np.sign(p[np.arange(n), face])
        cands.append((np.where(hit, t, np.nan), nrm))
    return _nearest(cands, t_min, n)


def _sphere(o, d, params, t_min):
    r = float(params.get("radius", 1.0))
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - r * r
    cands = []
    for t in _quadratic(a, b, c):
        p = o + d * t[:, None]
        cands.append((t, p / r))
    return _nearest(cands, t_min, len(o))


def _cylinder_or_cone(o, d, params, t_min, cone: bool):
    r = float(params.get("radius", 1.0))
    hh = 0.5 * float(params.get("height", 2.0))
    ax = axis_index(params.get("axis", "Z"))
    u, v = [i for i in range(3) if i != ax]
    n = len(o)
    ou, ov, oa = o[:, u], o[:, v], o[:, ax]
    du, dv, da = d[:, u], d[:, v], d[:, ax]
    a = du * du + dv * dv
    b = 2.0 * (ou * du + ov * dv)
    c = ou * ou + ov * ov
    if cone:
        k2 = (r / (2.0 * hh)) ** 2 if hh > 0 else np.inf
        # x² + y² = k² (h/2 − s)²,  s = oa + t da
        w0 = hh - oa
        a = a - k2 * da * da
        b = b + 2.0 * k2 * w0 * da
        c = c - k2 * w0 * w0
    else:
        c = c - r * r
    cands = []
    for t in _quadratic(a, b, c):
        p = o + d * t[:, None]
        s = p[:, ax]
        ok = (s >= -hh) & (s <= hh)
        nrm = np.zeros((n, 3))
        nrm[:, u], nrm[:, v] = p[:, u], p[:, v]
        if cone:
            nrm[:, ax] = k2 * (hh - s)
        cands.append((np.where(ok, t, np.nan), nrm))
    caps = ((-hh, -1.0),) if cone else ((-hh, -1.0), (hh, 1.0))
    for s_cap, sgn in caps:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (s_cap - oa) / da
        pu, pv = ou + t * du, ov + t * dv
        ok = np.isfinite(t) & (pu * pu + pv * pv <= r * r)
        cands.append((np.where(ok, t, np.nan), _axis_unit(ax, n, sgn)))
    return _nearest(cands, t_min, n)


def intersect_object_space(kind: str, params: dict, o: np.ndarray, d: np.ndarray, *,
                           bounded: bool = True, t_min=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit (t (N,), object-space normal (N, 3), not unit) of rays o + t·d, t > t_min."""
    o = np.asarray(o, np.float64).reshape(-1, 3)
    d = np.asarray(d, np.float64).reshape(-1, 3)
    t_min = np.broadcast_to(np.asarray(t_min, np.float64), (len(o),))
    # misses are carried as NaN/inf through the candidate arithmetic
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if kind == "plane":
            return _plane(o, d, params, bounded, t_min)
        if kind == "cube":
            return _cube(o, d, params, t_min)
        if kind == "sphere":
            return _sphere(o, d, params, t_min)
        if kind in ("cylinder", "cone"):
            return _cylinder_or_cone(o, d, params, t_min, kind == "cone")
    raise ValueError(f"not a gprim kind: {kind!r} (expected one of {GPRIM_KINDS})")


def intersect_gprim(kind: str, params: dict, to_world: np.ndarray, origin: np.ndarray,
                    direction: np.ndarray, *, bounded: bool = True,
                    t_min=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit of world rays with a placed gprim: (t (...,), unit world normal (..., 3)).

    ``origin``/``direction`` (..., 3) world space; t = inf and normal NaN where the ray misses.
    """
    shape = np.shape(origin)[:-1]
    m = np.asarray(to_world, np.float64)
    minv = np.linalg.inv(m)
    lin = minv[:3, :3]
    o = apply(lin, np.asarray(origin, np.float64).reshape(-1, 3)) + minv[:3, 3]
    d = apply(lin, np.asarray(direction, np.float64).reshape(-1, 3))
    t_min = np.broadcast_to(np.asarray(t_min, np.float64), shape).reshape(-1)
    t, n_obj = intersect_object_space(kind, params, o, d, bounded=bounded, t_min=t_min)
    n = unit(apply(lin.T, n_obj))  # inverse transpose: n_world = M^{-T} n_obj
    return t.reshape(shape), n.reshape(shape + (3,))
