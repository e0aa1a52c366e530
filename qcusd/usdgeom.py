"""Geometry out of USD: world matrices, triangulated meshes, gprim sizes, plate cameras.

Small pure helpers for the shot reader; each takes a prim (and a time code) and returns numpy.
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Tf, Usd, UsdGeom

from .values import Camera


def matrix(m: Gf.Matrix4d) -> np.ndarray:
    """A Gf.Matrix4d (row-vector convention) as a 4x4 numpy matrix for column vectors."""
    return np.array(m, dtype=np.float64).T


def world_matrix(prim: Usd.Prim, time: Usd.TimeCode) -> np.ndarray:
    """The prim's local-to-world matrix; all NaN when USD cannot evaluate an xform op on the way
    (the shot reader reports the op; callers already refuse a non-finite transform)."""
    try:
        return matrix(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time))
    except Tf.ErrorException:
        return np.full((4, 4), np.nan)


def transform_points(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ m[:3, :3].T + m[:3, 3]


def transform_normals(m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    n = normals @ np.linalg.inv(m[:3, :3])  # inverse transpose, for column vectors
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)


def triangulate(counts: np.ndarray, indices: np.ndarray, left_handed: bool = False) -> np.ndarray:
    """Fan-triangulate UsdGeom faceVertexCounts/Indices into (F, 3) int32, keeping winding."""
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    keep = counts >= 3
    n_tris = counts[keep] - 2
    face_start = np.repeat(starts[keep], n_tris)
    # k-th triangle of a face: (v0, v_{k+1}, v_{k+2})
    k = np.arange(n_tris.sum()) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris)
    tris = np.stack([indices[face_start], indices[face_start + k + 1], indices[face_start + k + 2]], axis=1)
    if left_handed:
        tris = tris[:, [0, 2, 1]]
    return tris.astype(np.int32)


def triangle_faces(counts: np.ndarray) -> np.ndarray:
    """The face (index into faceVertexCounts) of each triangle :func:`triangulate` makes."""
    counts = np.asarray(counts, dtype=np.int64)
    keep = counts >= 3
    return np.repeat(np.nonzero(keep)[0], counts[keep] - 2)


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted smooth vertex normals (zero-area faces contribute nothing)."""
    p = points.astype(np.float64)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    n = np.zeros_like(p)
    for c in range(3):
        np.add.at(n, faces[:, c], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(length > 0, length, 1.0)).astype(np.float32)


#: Catmull–Clark levels applied to subdivision meshes (USD's fallback scheme) before triangulating.
SUBDIVISION_LEVELS = 2


def mesh_triangles(prim: Usd.Prim, time: Usd.TimeCode, *, subdivide: bool = True
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Object-space points (V, 3) float64 and triangles (F, 3) of a UsdGeom.Mesh at ``time``.

    A ``catmullClark`` (USD's fallback) or ``loop`` mesh describes a smooth limit surface, so it
    is refined by :data:`SUBDIVISION_LEVELS` Catmull–Clark steps first (``loop`` is refined with
    Catmull–Clark too: close to, not equal to, Loop's surface); ``bilinear``/``none`` are used as
    authored.
    """
    points, faces, _, _ = mesh_geometry(prim, time, subdivide=subdivide)
    return points, faces


def mesh_geometry(prim: Usd.Prim, time: Usd.TimeCode, *, subdivide: bool = True
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Points, triangles, per-vertex normals (object space; None = compute smooth ones) and the
    authored face (index into faceVertexCounts) each triangle comes from, for per-face data
    such as GeomSubset material bindings.

    Authored normals (``normals`` / ``primvars:normals``) are used for polygonal meshes
    (scheme ``none``/``bilinear``): vertex/varying as they are, faceVarying/uniform by giving
    each face corner its own vertex (hard edges stay hard). Subdivision surfaces compute their
    normals from the limit surface, as USD specifies, so authored ones are ignored there.
    """
    from .subdivision import refine

    mesh = UsdGeom.Mesh(prim)
    points = np.asarray(mesh.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(time) or [], dtype=np.int64)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time) or [], dtype=np.int64)
    left = mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded
    scheme = mesh.GetSubdivisionSchemeAttr().Get(time)
    if subdivide and scheme in (UsdGeom.Tokens.catmullClark, UsdGeom.Tokens.loop) and len(counts):
        points, sub_counts, indices, parent = refine(points, counts, indices, SUBDIVISION_LEVELS, with_faces=True)
        return points, triangulate(sub_counts, indices, left), None, parent[triangle_faces(sub_counts)]
    tri_face = triangle_faces(counts)
    normals, interp = _authored_normals(mesh, time)
    if normals is not None:
        n_corners = len(indices)
        if interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying) and len(normals) == len(points):
            return points, triangulate(counts, indices, left), normals, tri_face
        if interp in (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.uniform):
            per_corner = normals if interp == UsdGeom.Tokens.faceVarying else np.repeat(normals, counts, axis=0)
            if len(per_corner) == n_corners:
                # one vertex per face corner: positions repeat, normals may differ across an edge
                return points[indices], triangulate(counts, np.arange(n_corners), left), per_corner, tri_face
    return points, triangulate(counts, indices, left), None, tri_face


def _authored_normals(mesh: UsdGeom.Mesh, time: Usd.TimeCode):
    """(normals, interpolation) from ``primvars:normals`` (preferred) or ``normals``, else (None, None)."""
    primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals")
    if primvar and primvar.HasAuthoredValue():
        value = primvar.ComputeFlattened(time)
        if value is not None and len(value):
            return np.asarray(value, dtype=np.float64).reshape(-1, 3), primvar.GetInterpolation()
    attr = mesh.GetNormalsAttr()
    if attr and attr.HasAuthoredValue():
        value = attr.Get(time)
        if value is not None and len(value):
            return np.asarray(value, dtype=np.float64).reshape(-1, 3), mesh.GetNormalsInterpolation()
    return None, None


def gprim_params(prim: Usd.Prim, time: Usd.TimeCode) -> tuple[str, dict]:
    """(kind, sizes) of a UsdGeom gprim proxy, in object space, as qcusd.proxy expects."""
    if prim.IsA(UsdGeom.Plane):
        g = UsdGeom.Plane(prim)
        return "plane", {"width": float(g.GetWidthAttr().Get(time)),
                         "length": float(g.GetLengthAttr().Get(time)),
                         "axis": str(g.GetAxisAttr().Get(time))}
    if prim.IsA(UsdGeom.Cube):
        return "cube", {"size": float(UsdGeom.Cube(prim).GetSizeAttr().Get(time))}
    if prim.IsA(UsdGeom.Sphere):
        return "sphere", {"radius": float(UsdGeom.Sphere(prim).GetRadiusAttr().Get(time))}
    if prim.IsA(UsdGeom.Cylinder):
        g = UsdGeom.Cylinder(prim)
        return "cylinder", {"radius": float(g.GetRadiusAttr().Get(time)),
                            "height": float(g.GetHeightAttr().Get(time)),
                            "axis": str(g.GetAxisAttr().Get(time))}
    if prim.IsA(UsdGeom.Cone):
        g = UsdGeom.Cone(prim)
        return "cone", {"radius": float(g.GetRadiusAttr().Get(time)),
                        "height": float(g.GetHeightAttr().Get(time)),
                        "axis": str(g.GetAxisAttr().Get(time))}
    if prim.IsA(UsdGeom.Mesh):
        return "mesh", {}
    return "", {}


def conformed_apertures(ha: float, va: float, width: int, height: int) -> tuple[float, float]:
    """The apertures after USD's default ``expandAperture`` conform policy: square pixels, the
    aperture grown along one axis until its aspect matches the plate's (UsdRender Settings)."""
    image_aspect = width / height
    if ha / va < image_aspect:
        return va * image_aspect, va
    return ha, ha / image_aspect


def plate_camera(prim: Usd.Prim | None, width: int, height: int, time: Usd.TimeCode) -> Camera:
    """The plate camera from a UsdGeom.Camera, or the book's default orthographic camera.

    As USD projects (Gf.Camera.frustum): the apertures are first conformed to the plate's
    aspect (expandAperture, square pixels), the film back is shifted by the aperture offsets,
    so the optical axis lands at cx = W/2 − offsetH/aperH·W, cy = H/2 + offsetV/aperV·H.
    Perspective: fx = fy = focalLength / aperH · W. Orthographic: the apertures are in tenths
    of a world unit (Gf.Camera.APERTURE_UNIT), so pixels per unit is W / (aperH · 0.1).
    """
    if prim is None:
        return Camera.default(width, height)
    gf = UsdGeom.Camera(prim).GetCamera(time)
    m = matrix(gf.transform)
    # Remove scale from the camera matrix: only its frame matters.
    for c in range(3):
        m[:3, c] /= np.linalg.norm(m[:3, c])
    ha, va = conformed_apertures(gf.horizontalAperture, gf.verticalAperture, width, height)
    cx = width / 2.0 - gf.horizontalApertureOffset / ha * width
    cy = height / 2.0 + gf.verticalApertureOffset / va * height
    near, far = gf.clippingRange.min, gf.clippingRange.max
    if gf.projection == Gf.Camera.Orthographic:
        fx = width / (ha * Gf.Camera.APERTURE_UNIT)
        fy = height / (va * Gf.Camera.APERTURE_UNIT)
        return Camera(width, height, "orthographic", m, fx, fy, cx, cy, near, far)
    fx = gf.focalLength / ha * width
    fy = gf.focalLength / va * height
    return Camera(width, height, "perspective", m, fx, fy, cx, cy, near, far)


def define_camera(stage: Usd.Stage, path: str, width: int, height: int, fx: float, fy: float, cx: float,
                  cy: float, *, horizontal_aperture: float = 20.955,
                  clipping: tuple[float, float] = (0.01, 100.0)) -> UsdGeom.Camera:
    """Author a perspective UsdGeom.Camera from pinhole intrinsics (pixels), the inverse of
    :func:`plate_camera`: focalLength = fx/W·aperH, apertures of the plate's aspect (square
    pixels, so fx must equal fy), and the film-back offsets that put the optical axis at
    (cx, cy): offH = −(cx − W/2)/W·aperH, offV = (cy − H/2)/H·aperV. The transform is left to
    the caller (identity = camera space is world space)."""
    if not np.isclose(fx, fy, rtol=1e-6):
        raise ValueError(f"define_camera: fx = {fx} and fy = {fy} differ (expected square pixels)")
    ha = float(horizontal_aperture)
    va = ha * height / width
    camera = UsdGeom.Camera.Define(stage, path)
    camera.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    camera.CreateHorizontalApertureAttr(ha)
    camera.CreateVerticalApertureAttr(va)
    camera.CreateFocalLengthAttr(fx / width * ha)
    camera.CreateHorizontalApertureOffsetAttr(-(cx - width / 2.0) / width * ha)
    camera.CreateVerticalApertureOffsetAttr((cy - height / 2.0) / height * va)
    camera.CreateClippingRangeAttr(Gf.Vec2f(*clipping))
    return camera


def new_shot_stage(path: str, documentation: str, *, root: str = "/World", up_axis: str = "Y",
                   meters_per_unit: float | None = 1.0, frames: tuple[float, float] = (1.0, 1.0),
                   fps: float | None = None) -> tuple[Usd.Stage, UsdGeom.Xform]:
    """A new stage for a shot at ``path`` (an existing file is replaced): its documentation, up
    axis, metres per unit, frame range (and time codes per second when given) and a root Xform
    that is the default prim. Returns (stage, root Xform)."""
    import os

    if os.path.exists(path):
        os.remove(path)
    stage = Usd.Stage.CreateNew(path)
    stage.GetRootLayer().documentation = documentation
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis.upper() == "Y" else UsdGeom.Tokens.z)
    if meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetStartTimeCode(frames[0])
    stage.SetEndTimeCode(frames[1])
    if fps is not None:
        stage.SetTimeCodesPerSecond(fps)
    world = UsdGeom.Xform.Define(stage, root)
    stage.SetDefaultPrim(world.GetPrim())
    return stage, world
