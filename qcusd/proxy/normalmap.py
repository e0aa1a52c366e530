"""Mock-3D normal maps (Ch. 6.4, 7.2–7.3, 15.3): decoding, thickness, the shading position.

Encoding (DESIGN.md): n = 2·rgb − 1 in camera space (+X right, +Y up, +Z toward the viewer).
With ``qc:thicknessInBlue`` (the book's "extended normal maps", Ch. 7.3, Fig. 15.4) red and
green hold n_x, n_y, the normal's z is implied, n_z = √(1 − n_x² − n_y²) (it is always ≥ 0 for
a visible surface, Ch. 15.3), and blue holds the thickness c ∈ [0, 1] directly. Otherwise the
normal is 2·rgb − 1 renormalised and c = n_z (Ch. 7.3: "use the c component of N_S").

Position (Ch. 7.2: "choose p_S = (i, j, 0)"): the pixel ray meets the plane z = 0 of the
book's frame, i.e. the plane perpendicular to the camera axis through the world origin (or
through the proxy's ``to_world`` translation when it has one). For the default camera that is
exactly (x + 0.5 − W/2, H/2 − y − 0.5, 0).
"""

from __future__ import annotations

import numpy as np

from ..values import Camera
from ..algebra.vec import apply, dot, unit
from .rays import PlateRays

__all__ = ["decode_normal_map", "encode_normal_map", "camera_to_world_normals",
           "normal_map_positions"]


def _unit01(rgb: np.ndarray) -> np.ndarray:
    a = np.asarray(rgb)
    if np.issubdtype(a.dtype, np.integer):
        return a.astype(np.float64) / float(np.iinfo(a.dtype).max)
    return a.astype(np.float64)


def decode_normal_map(rgb: np.ndarray, thickness_in_blue: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(normals (H, W, 3) float32 unit camera-space, c (H, W) float32 in [0, 1]) from an RGB map.

    ``rgb`` (H, W, ≥3) in [0, 1] (integer images are divided by their type's maximum). Pixels
    whose normal has zero length or is not finite decode to NaN normals and c = 0.
    """
    a = _unit01(rgb)
    if a.ndim != 3 or a.shape[-1] < 3:
        raise ValueError(f"decode_normal_map: expected an (H, W, 3) image, got shape {a.shape}")
    v = 2.0 * a[..., :3] - 1.0
    if thickness_in_blue:
        xy = v[..., :2]
        r2 = np.sum(xy * xy, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            xy = np.where((r2 > 1.0)[..., None], xy / np.sqrt(r2)[..., None], xy)
        nz = np.sqrt(np.clip(1.0 - np.sum(xy * xy, axis=-1), 0.0, None))
        n = np.concatenate([xy, nz[..., None]], axis=-1)
        c = np.clip(a[..., 2], 0.0, 1.0)
    else:
        n = unit(v)
        c = np.clip(n[..., 2], 0.0, 1.0)
    bad = ~np.all(np.isfinite(n), axis=-1)
    n = np.where(bad[..., None], np.nan, n)
    c = np.where(bad | ~np.isfinite(c), 0.0, c)
    return n.astype(np.float32), c.astype(np.float32)


def encode_normal_map(normals: np.ndarray, thickness: np.ndarray | None = None) -> np.ndarray:
    """The inverse of :func:`decode_normal_map`: rgb = (n + 1)/2, or (n_x, n_y) in red/green and
    ``thickness`` c in blue when it is given. float32 in [0, 1]."""
    n = np.asarray(normals, np.float64)
    rgb = 0.5 * (n + 1.0)
    if thickness is not None:
        rgb = rgb.copy()
        rgb[..., 2] = np.asarray(thickness, np.float64)
    return np.clip(rgb, 0.0, 1.0).astype(np.float32)


def camera_to_world_normals(camera: Camera, normals_cam: np.ndarray) -> np.ndarray:
    """Camera-space normals (+X right, +Y up, +Z toward the viewer, USD camera space) to unit
    world normals (inverse transpose of the camera's linear part)."""
    lin = np.linalg.inv(np.asarray(camera.cam_to_world, np.float64)[:3, :3])
    n = apply(lin.T, np.asarray(normals_cam, np.float64))  # M^{-T} n
    return unit(n)


def normal_map_positions(rays: PlateRays, anchor: np.ndarray | None = None) -> np.ndarray:
    """p_S of every pixel: where its ray meets the plane through ``anchor`` (default the world
    origin) perpendicular to the camera axis. (H, W, 3); NaN where that plane is behind the ray
    start."""
    a = np.zeros(3) if anchor is None else np.asarray(anchor, np.float64)
    f = rays.camera.forward
    depth_plane = float((a - rays.camera.position) @ f)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (depth_plane - dot(rays.origin - rays.camera.position, f)) / rays.cos_axis
    t = np.where(t > 0, t, np.nan)
    return rays.point_at(t)


# --------------------------------------------------------------------------------------------
# Ch. 6.4: the 2-D vector field; Ch. 6.5.3: a height field from normals by a Poisson solve
# --------------------------------------------------------------------------------------------


def vector_field(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """N0 = n0/n2 and N1 = n1/n2 (Ch. 6.4) of camera-space normals (H, W, 3); NaN where n2 ≤ 0.

    For a height field z = h(x, y) (x right, y up, z toward the viewer) the normal is
    ∝ (−h_x, −h_y, 1), so (N0, N1) = −∇h.
    """
    n = np.asarray(normals, np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        n2 = np.where(n[..., 2] > 0, n[..., 2], np.nan)
        return n[..., 0] / n2, n[..., 1] / n2


class _Equations:
    """Least-squares rows ``x[plus] − x[minus] = rhs`` (index −1 = absent), solved by Jacobi-
    preconditioned conjugate gradients on the normal equations (numpy only, matrix-free)."""

    def __init__(self, n: int):
        self.n = n
        self.plus, self.minus, self.rhs = [], [], []

    def add(self, plus, minus, rhs):
        k = len(rhs)
        self.plus.append(np.broadcast_to(np.asarray(plus, np.int64), (k,)))
        self.minus.append(np.broadcast_to(np.asarray(minus, np.int64), (k,)))
        self.rhs.append(np.asarray(rhs, np.float64))

    def solve(self, tol: float = 1e-10, max_iter: int = 20000) -> np.ndarray:
        n = self.n
        ip, im, b = (np.concatenate(a) for a in (self.plus, self.minus, self.rhs))
        hp, hm = ip >= 0, im >= 0
        ipc, imc = np.where(hp, ip, 0), np.where(hm, im, 0)

        def a_mul(x):
            return np.where(hp, x[ipc], 0.0) - np.where(hm, x[imc], 0.0)

        def at_mul(r):
            return (np.bincount(ipc, np.where(hp, r, 0.0), n) - np.bincount(imc, np.where(hm, r, 0.0), n))

        diag = np.bincount(ipc, hp.astype(np.float64), n) + np.bincount(imc, hm.astype(np.float64), n)
        inv_d = 1.0 / np.maximum(diag, 1e-12)
        x = np.zeros(n)
        r = at_mul(b)
        z = r * inv_d
        p = z.copy()
        rz = r @ z
        norm0 = np.sqrt(r @ r) or 1.0
        for _ in range(max_iter):
            ap = at_mul(a_mul(p))
            alpha = rz / (p @ ap)
            x += alpha * p
            r -= alpha * ap
            if np.sqrt(r @ r) < tol * norm0:
                break
            z = r * inv_d
            rz_new = r @ z
            p = z + (rz_new / rz) * p
            rz = rz_new
        return x


def _neighbour_pairs(inside: np.ndarray, idx: np.ndarray):
    """For each axis (1 = columns, 0 = rows): slices a/b of the pixel pairs (p, p + 1)."""
    for axis in (1, 0):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        yield axis, tuple(a), tuple(b)


def poisson_height(normals: np.ndarray, mask: np.ndarray, *, pixel_size: float = 1.0,
                   boundary: str = "dirichlet") -> np.ndarray:
    """A height field h (H, W) toward the viewer whose gradient best fits the normals' vector
    field inside ``mask`` (Ch. 6.5.3: least squares = the Poisson equation ∇²h = ∇·g).

    ``normals`` (H, W, 3) camera space; ``mask`` (H, W) bool (or coverage > 0.5); ``pixel_size``
    = world units per pixel (h comes out in world units). The gradient g = −(N0, N1) is taken per
    pixel and averaged on each pair of 4-neighbours. ``boundary``: "dirichlet" — the book's
    "height known at the boundary": h = 0 on the mask's edge; or "neumann" — only differences
    inside the mask, the constant fixed by mean(h) = 0. The mask edge is taken halfway between
    the last inside and the first outside pixel centre. Non-conservative (hand-drawn) fields give
    the least-squares approximation. 0 outside the mask.
    """
    if boundary not in ("dirichlet", "neumann"):
        raise ValueError(f"poisson_height: boundary must be 'dirichlet' or 'neumann', got {boundary!r}")
    m = np.asarray(mask)
    m = (m > 0.5) if m.dtype != bool else m
    n0, n1 = vector_field(normals)
    inside = m & np.isfinite(n0) & np.isfinite(n1)
    h, w = inside.shape
    count = int(inside.sum())
    if count == 0:
        return np.zeros((h, w))
    idx = np.full((h, w), -1, np.int64)
    idx[inside] = np.arange(count)
    # in pixel coordinates (column right, row down): dh/dcol = −N0, dh/drow = +N1 (y is up)
    grads = {1: np.where(inside, -n0, 0.0) * pixel_size, 0: np.where(inside, n1, 0.0) * pixel_size}
    eq = _Equations(count)
    for axis, a, b in _neighbour_pairs(inside, idx):
        g = grads[axis]
        ip, iq = inside[a], inside[b]
        both = ip & iq
        eq.add(idx[b][both], idx[a][both], 0.5 * (g[a][both] + g[b][both]))     # h_q − h_p = ḡ
        if boundary == "dirichlet":
            # h = 0 on the edge halfway between an inside and an outside pixel centre
            one = ip & ~iq
            eq.add(-1, idx[a][one], 0.5 * g[a][one])                               # 0 − h_p = g/2
            one = ~ip & iq
            eq.add(idx[b][one], -1, 0.5 * g[b][one])                               # h_q − 0 = g/2
    if boundary == "neumann":
        eq.add([0], [-1], [0.0])  # pins the constant; the mean is removed below
    sol = eq.solve()
    if boundary == "neumann":
        sol = sol - sol.mean()
    out = np.zeros((h, w))
    out[inside] = sol
    return out


def inflate_mask(mask: np.ndarray, *, pixel_size: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A Lumo-style mock-3D shape from a silhouette (Ch. 6.5.2, 16.1): the Poisson inflation.

    Solve ∇²u = −1 inside the mask with u = 0 on its edge (the mask edge halfway between pixel
    centres, as :func:`poisson_height`), and take h = √(2u): across a strip of half-width R this
    is exactly the circle √(R² − x²) (a cylinder, a bottle's body), over a disc of radius R it is
    √(R² − r²)/√2 (a flattened sphere). Its slope is infinite on the edge, so the normals
    n ∝ (−h_x, −h_y, 1) have n_z → 0 at the silhouette (c = 0: no distortion there, Ch. 7.3).

    Returns (normals (H, W, 3) camera space, unit, NaN outside; c = n_z (H, W); h (H, W) in
    ``pixel_size`` units).
    """
    m = np.asarray(mask)
    m = (m > 0.5) if m.dtype != bool else m
    hgt, wid = m.shape
    count = int(m.sum())
    normals = np.full((hgt, wid, 3), np.nan)
    if count == 0:
        return normals.astype(np.float32), np.zeros((hgt, wid), np.float32), np.zeros((hgt, wid))
    idx = np.full((hgt, wid), -1, np.int64)
    idx[m] = np.arange(count)
    # discrete ∇²u = −1: per pixel Σ_neighbours (u_q − u_p) = −1, with u = 0 across the edge at
    # half a pixel (the ghost value at the outside neighbour is −u_p)
    pad = np.pad(idx, 1, constant_values=-1)
    acc_q = []
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        q = pad[1 + dy:1 + dy + hgt, 1 + dx:1 + dx + wid][m]
        acc_q.append(q)
    # assemble the (symmetric negative definite) Laplacian as a dense-free operator and solve by
    # CG directly (the system is square: Σ (u_q − u_p) − [outside] 2 u_p = −1 → L u = −1)
    qs = np.stack(acc_q, 0)  # (4, N)
    inside_q = qs >= 0
    qc = np.where(inside_q, qs, 0)
    diag = inside_q.sum(0) + 2.0 * (~inside_q).sum(0)

    def lmul(x):  # −L x (positive definite)
        return diag * x - np.where(inside_q, x[qc], 0.0).sum(0)

    b = np.ones(count)
    x = np.zeros(count)
    r = b.copy()
    z = r / diag
    p = z.copy()
    rz = r @ z
    n0 = np.sqrt(r @ r)
    for _ in range(20000):
        ap = lmul(p)
        alpha = rz / (p @ ap)
        x += alpha * p
        r -= alpha * ap
        if np.sqrt(r @ r) < 1e-10 * n0:
            break
        z = r / diag
        rz_new = r @ z
        p = z + (rz_new / rz) * p
        rz = rz_new
    u = np.zeros((hgt, wid))
    u[m] = np.maximum(x, 0.0)
    hh = np.sqrt(2.0 * u)
    # gradient of h: central differences over the two neighbours; a neighbour outside the mask
    # is replaced by the edge itself (h = 0 half a pixel away), so the slope steepens toward it
    hp = np.pad(hh, 1)
    mp = np.pad(m, 1)

    def deriv(axis):
        def nb(s):
            sl = [slice(1, 1 + hgt), slice(1, 1 + wid)]
            sl[axis] = slice(1 + s, 1 + s + (hgt if axis == 0 else wid))
            return hp[tuple(sl)], mp[tuple(sl)]

        hf, inf_ = nb(1)
        hb, inb = nb(-1)
        df = np.where(inf_, 1.0, 0.5)
        db = np.where(inb, 1.0, 0.5)
        return np.where(m, (np.where(inf_, hf, 0.0) - np.where(inb, hb, 0.0)) / (df + db), 0.0)

    h_col = deriv(1)          # dh/dcol (x right)
    h_row = deriv(0)          # dh/drow (y down)
    nx, ny = -h_col, h_row    # n ∝ (−h_x, −h_y, 1) with y up = −row
    nz = np.ones_like(nx)
    nn = np.sqrt(nx * nx + ny * ny + nz * nz)
    normals = np.where(m[..., None], np.stack([nx, ny, nz], -1) / nn[..., None], np.nan)
    c = np.where(m, nz / nn, 0.0)
    return normals.astype(np.float32), c.astype(np.float32), hh * pixel_size
