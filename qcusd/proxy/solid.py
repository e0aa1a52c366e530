"""Solid glass: the closed refraction receivers whose both interfaces are traced (beyond the book).

``qc:proxy:glass`` picks, per proxy, how refraction through it is traced: "solid" — the ray is
refracted into the proxy's surface, intersected with the proxy from inside and refracted out
(Snell at both interfaces, total internal reflection, the Fresnel weight of each;
:func:`qcusd.algebra.optics.solid_path`) — or "shell", the book's thickness model (Ch. 7.3,
15–16: p′ = p + c·T·thickness, then −E), which stays for mock-3D proxies and thin shells.
Unset, :func:`glass_model` gives "solid" for closed proxies (Sphere, Cube, Cylinder, Cone and a
closed Mesh: every edge shared by exactly two faces) and "shell" for the others.

The proxy stage computes the geometry (:func:`glass_solids`: each solid receiver as a world-space
closed surface, a :class:`~qcusd.values.GlassSolid`); the renderer intersects it and traces.
:func:`solid_intersector` is the same surface intersected exactly in numpy (float64), for
checking the renderer against.
"""

from __future__ import annotations

import numpy as np

from ..algebra.vec import apply, unit
from ..exceptions import ShotError
from ..values import GlassSolid, ProxySpec, Receives
from ..vocabulary import GLASS_MODELS, GLASS_SHELL, GLASS_SOLID
from .gprims import axis_index, intersect_gprim
from .trimesh import intersect_triangles

__all__ = ["CLOSED_GPRIMS", "glass_model", "is_closed_mesh", "glass_solids", "solid_intersector",
           "TESSELLATION"]

#: the gprim kinds that bound a volume (a Plane does not)
CLOSED_GPRIMS = ("cube", "sphere", "cylinder", "cone")
#: segments around (and half of them along) a tessellated curved gprim: a sphere under a
#: non-similarity transform (an ellipsoid), cylinders and cones. Vertex normals are the exact
#: surface normals, so the refracted directions do not facet.
TESSELLATION = 192


def is_closed_mesh(faces) -> bool:
    """True when every (undirected) edge of the triangles ``faces`` (F, 3) is shared by exactly
    two faces: the mesh bounds a volume (watertight, no boundary edge, no fin)."""
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(f) < 4:
        return False
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.sort(e, axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def glass_model(spec: ProxySpec) -> str:
    """"solid" or "shell" for ``spec``: its ``glass`` when set, else solid for a closed proxy
    (a closed gprim, or a mesh whose every edge two faces share), shell for any other."""
    if spec.glass is not None:
        if spec.glass not in GLASS_MODELS:
            raise ShotError(f"proxy {spec.path}: glass must be one of {GLASS_MODELS}, not {spec.glass!r}")
        return spec.glass
    return GLASS_SOLID if is_closed(spec) else GLASS_SHELL


def is_closed(spec: ProxySpec) -> bool:
    """Whether ``spec``'s geometry bounds a volume (what "solid" needs)."""
    if spec.kind in CLOSED_GPRIMS:
        return True
    return spec.kind == "mesh" and spec.mesh_faces is not None and is_closed_mesh(spec.mesh_faces)


def _similarity(m: np.ndarray) -> float | None:
    """The uniform scale s of a linear map m = s·R (R a rotation or reflection), else None."""
    g = m.T @ m
    s2 = float(np.trace(g)) / 3.0
    if s2 <= 0 or not np.allclose(g, s2 * np.eye(3), rtol=1e-6, atol=1e-9 * s2):
        return None
    return float(np.sqrt(s2))


def _grid(n_u: int, n_v: int):
    """Triangles of an (n_v + 1) × n_u vertex grid closed around u (rows along v)."""
    i = np.arange(n_v)[:, None] * n_u
    j = np.arange(n_u)[None, :]
    a, b = i + j, i + (j + 1) % n_u
    c, d = a + n_u, b + n_u
    return np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])


def _disc(n_u: int, ring: np.ndarray, centre_index: int, flip: bool):
    j = np.arange(n_u)
    tri = np.stack([np.full(n_u, centre_index), ring[j], ring[(j + 1) % n_u]], -1)
    return tri[:, [0, 2, 1]] if flip else tri


def _tessellate(kind: str, params: dict, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Object-space closed surface of a curved gprim: points, faces, exact (unnormalised) normals."""
    u = 2.0 * np.pi * np.arange(n) / n
    cu, su = np.cos(u), np.sin(u)
    if kind == "sphere":
        r = float(params.get("radius", 1.0))
        m = n // 2
        v = np.pi * np.arange(m + 1) / m
        nrm = np.stack([np.sin(v)[:, None] * cu, np.sin(v)[:, None] * su, np.cos(v)[:, None] * np.ones(n)], -1)
        nrm = nrm.reshape(-1, 3)
        return r * nrm, _grid(n, m), nrm
    r = float(params.get("radius", 1.0))
    hh = 0.5 * float(params.get("height", 2.0))
    ax = axis_index(params.get("axis", "Z"))
    a1, a2 = [i for i in range(3) if i != ax]

    def place(x, y, z):
        p = np.zeros((len(x), 3))
        p[:, a1], p[:, a2], p[:, ax] = x, y, z
        return p

    ones = np.ones(n)
    if kind == "cylinder":
        side = np.concatenate([place(r * cu, r * su, -hh * ones), place(r * cu, r * su, hh * ones)])
        side_n = np.concatenate([place(cu, su, 0 * ones)] * 2)
        top_r = place(r * cu, r * su, hh * ones)
    else:  # cone: apex at +h/2, base radius r at −h/2; normal ∝ (cos u, sin u, r / h)
        k = r / (2.0 * hh)
        side = np.concatenate([place(r * cu, r * su, -hh * ones), place(0 * cu, 0 * su, hh * ones)])
        side_n = np.concatenate([place(cu, su, k * ones)] * 2)
        top_r = None
    faces = [_grid(n, 1)]
    pts, nrms = [side], [side_n]
    base = len(side)
    bot = place(r * cu, r * su, -hh * ones)
    pts += [bot, place(np.zeros(1), np.zeros(1), -hh * np.ones(1))]
    nrms += [place(0 * cu, 0 * su, -ones), place(np.zeros(1), np.zeros(1), -np.ones(1))]
    faces.append(_disc(n, base + np.arange(n), base + n, flip=True))
    base += n + 1
    if top_r is not None:
        pts += [top_r, place(np.zeros(1), np.zeros(1), hh * np.ones(1))]
        nrms += [place(0 * cu, 0 * su, ones), place(np.zeros(1), np.zeros(1), np.ones(1))]
        faces.append(_disc(n, base + np.arange(n), base + n, flip=False))
    return np.concatenate(pts), np.concatenate(faces), np.concatenate(nrms)


_CUBE_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                        [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])


def _solid(i: int, spec: ProxySpec, n: int) -> GlassSolid:
    m = np.asarray(spec.to_world, np.float64)
    lin, off = m[:3, :3], m[:3, 3]
    if spec.kind == "sphere" and _similarity(lin) is not None:
        r = float(spec.params.get("radius", 1.0)) * _similarity(lin)
        return GlassSolid(i, float(spec.ior), np.zeros((0, 3)), np.zeros((0, 3), np.int32),
                          sphere_center=off.copy(), sphere_radius=r)
    if spec.kind == "cube":
        h = 0.5 * float(spec.params.get("size", 2.0))
        corners = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], np.float64)
        return GlassSolid(i, float(spec.ior), apply(lin, corners) + off, _CUBE_FACES.astype(np.int32))
    if spec.kind == "mesh":
        pts = apply(lin, np.asarray(spec.mesh_points, np.float64).reshape(-1, 3)) + off
        return GlassSolid(i, float(spec.ior), pts, np.asarray(spec.mesh_faces, np.int32).reshape(-1, 3))
    pts, faces, nrm = _tessellate(spec.kind, spec.params, n)
    normals = unit(apply(np.linalg.inv(lin).T, nrm))  # normals go with the inverse transpose
    return GlassSolid(i, float(spec.ior), apply(lin, pts) + off, faces.astype(np.int32), normals)


def glass_solids(proxies: list[ProxySpec], *, tessellation: int = TESSELLATION) -> list[GlassSolid]:
    """The refraction receivers traced as solid glass, as world-space closed surfaces."""
    out = []
    for i, spec in enumerate(proxies):
        if not int(spec.receives) & int(Receives.REFRACTION) or glass_model(spec) != GLASS_SOLID:
            continue
        if not is_closed(spec):
            raise ShotError(f"proxy {spec.path}: glass 'solid' needs a closed proxy (a sphere, cube, cylinder, "
                             f"cone or closed mesh), not a {'open ' if spec.kind == 'mesh' else ''}{spec.kind}")
        out.append(_solid(i, spec, tessellation))
    return out


def solid_intersector(spec: ProxySpec):
    """``intersect(o, d) -> (t, n)`` of world rays with ``spec``'s exact closed surface (float64
    numpy; t > 0, inf where none; n unit world normal) — for :func:`~qcusd.algebra.optics.solid_path`."""
    if spec.kind == "mesh":
        pts = apply(np.asarray(spec.to_world, np.float64)[:3, :3], np.asarray(spec.mesh_points, np.float64)) \
            + np.asarray(spec.to_world, np.float64)[:3, 3]

        def intersect(o, d):
            t, n, _ = intersect_triangles(pts, spec.mesh_faces, o, d, method="numpy")
            return t, n
        return intersect
    if spec.kind not in CLOSED_GPRIMS:
        raise ShotError(f"proxy {spec.path}: a {spec.kind} is not a closed gprim")
    return lambda o, d: intersect_gprim(spec.kind, spec.params, spec.to_world, o, d, bounded=True)
