"""``qcusd place``: a CG object standing on a proxy surface at a clicked pixel.

The pixel's camera ray meets the proxy's local plane (qcusd.authoring.surfaces.surface_at); the
object's up axis (the stage's) is turned onto the surface normal, its right axis toward the
camera's right turned by ``yaw``, and its anchor — the bottom centre of its bounding box, or its
origin — is put on the hit point. The transform is one ``xformOp:transform`` on the object prim,
relative to its parent.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from .. import schema as qc
from ..exceptions import AuthoringError
from ..usdgeom import matrix
from .plane_fit import plane_frame
from .plane_proxy import affine, gf_matrix
from .surfaces import SurfaceHit

ANCHORS = ("bottom", "origin")


def up_index(stage: Usd.Stage) -> int:
    return 2 if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else 1


def local_bound(prim: Usd.Prim) -> tuple[np.ndarray, np.ndarray]:
    """The object's bounding box (min, max) in its own space, without its own transform (render
    and default purposes, as rendered)."""
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render],
                              useExtentsHint=False)
    box = cache.ComputeUntransformedBound(prim).ComputeAlignedRange()
    if box.IsEmpty():
        raise AuthoringError(f"<{prim.GetPath()}>: no geometry under it (expected a CG object with meshes)")
    return np.array(box.GetMin(), np.float64), np.array(box.GetMax(), np.float64)


def anchor_point(lo: np.ndarray, hi: np.ndarray, up: int, anchor: str) -> np.ndarray:
    """The object-space point that lands on the surface: the bounding box's bottom centre (along
    the up axis ``up``) or the origin."""
    if anchor not in ANCHORS:
        raise AuthoringError(f"--anchor {anchor!r}: expected one of {', '.join(ANCHORS)}")
    if anchor == "origin":
        return np.zeros(3)
    p = 0.5 * (lo + hi)
    p[up] = lo[up]
    return p


def object_to_world(hit: SurfaceHit, right, *, up: int, anchor: np.ndarray, scale: float,
                    yaw_deg: float) -> np.ndarray:
    """The column-vector 4×4 putting object space's ``anchor`` on ``hit.point``, its up axis along
    ``hit.normal`` and its right axis (X) along ``right`` projected into the surface, turned by
    ``yaw_deg`` about the normal."""
    x, n, z = plane_frame(hit.normal, right, yaw_deg)
    # object axes -> world: X -> x, up -> n, and the third keeps the frame right-handed
    cols = (x, n, z) if up == 1 else (x, -z, n)
    rot = affine(cols, np.zeros(3), scale)
    m = rot.copy()
    m[:3, 3] = hit.point - rot[:3, :3] @ anchor
    return m


def current_scale(prim: Usd.Prim) -> float:
    """The uniform scale the object has now (1 when it has no transform): placing again moves it
    without resizing it."""
    m = matrix(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    s = float(np.cbrt(abs(np.linalg.det(m[:3, :3]))))
    return s if np.isfinite(s) and s > 0 else 1.0


def object_prim(stage: Usd.Stage, path: str, reference: str | None) -> Usd.Prim:
    """The object to place: an existing Xformable prim, or with ``reference`` a new Xform at
    ``path`` referencing that asset, with QcInsertAPI (casting shadows)."""
    if not path.startswith("/") or not Sdf.Path.IsValidPathString(path):
        raise AuthoringError(f"{path!r}: expected an absolute prim path for the object")
    prim = stage.GetPrimAtPath(path)
    if reference is not None:
        if prim:
            raise AuthoringError(f"<{path}> exists (expected a new prim for --reference; place the existing one "
                                 "without --reference)")
        prim = UsdGeom.Xform.Define(stage, path).GetPrim()
        prim.GetReferences().AddReference(reference)
        ins = qc.InsertAPI.Apply(prim)
        ins.CreateCastsShadowsAttr(True)
        if not UsdGeom.Imageable(prim).ComputeLocalBound(Usd.TimeCode.Default(), UsdGeom.Tokens.default_) \
                .ComputeAlignedRange().IsEmpty() or prim.GetChildren():
            return prim
        raise AuthoringError(f"--reference {reference}: nothing composed under <{path}> (expected a USD asset with a "
                             "default prim)")
    if not prim:
        raise AuthoringError(f"<{path}>: no such prim (expected the CG object, or --reference ASSET to add it)")
    if not prim.IsA(UsdGeom.Xformable):
        raise AuthoringError(f"<{path}> is a {prim.GetTypeName() or 'typeless prim'} (expected an Xformable CG object)")
    return prim


def set_world_transform(prim: Usd.Prim, to_world: np.ndarray) -> np.ndarray:
    """Replace the prim's transform ops with one ``xformOp:transform`` that gives it ``to_world``;
    returns that local matrix (column vectors)."""
    xf = UsdGeom.Xformable(prim)
    parent = prim.GetParent()
    parent_m = (matrix(UsdGeom.Xformable(parent).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
                if parent and parent.IsA(UsdGeom.Xformable) else np.eye(4))
    local = np.linalg.inv(parent_m) @ to_world
    old = [op.GetAttr() for op in xf.GetOrderedXformOps()]
    xf.ClearXformOpOrder()
    for attr in old:
        prim.RemoveProperty(attr.GetName())
    xf.SetResetXformStack(False)
    xf.AddTransformOp().Set(gf_matrix(local))
    return local


def placement_report(prim: Usd.Prim, hit: SurfaceHit, to_world: np.ndarray) -> dict:
    """Where the object ended up: its world bounding box and how far its lowest corner is from the
    surface's local plane (0 for the bottom anchor on a flat surface)."""
    lo, hi = local_bound(prim)
    local_corners = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1],
                               lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
    world = local_corners @ to_world[:3, :3].T + to_world[:3, 3]
    heights = hit.local.distance(world)
    return {"object": str(prim.GetPath()), "on": hit.proxy, "point": hit.point.tolist(), "normal": hit.normal.tolist(),
            "surface_rms": hit.local.rms, "lowest_corner_height": float(heights.min()),
            "top_height": float(heights.max()), "world_box": [world.min(0).tolist(), world.max(0).tolist()],
            "transform": to_world.tolist()}
