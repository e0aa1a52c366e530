"""``qcusd proxy plane``: a ground/table plane proxy fitted to the shot's depth (Ch. 6.3's masked
3-D shape, its geometry measured instead of guessed).

The points come from the proxies' G-buffer (qcusd.authoring.surfaces): a region of the depth
map (robust fit, qcusd.authoring.plane_fit) or three clicked pixels (the plane through them).
The result is a UsdGeom.Plane (axis Y, double-sided, purpose guide) placed by one transform at
the fit's centroid, with QcProxyAPI receiving shadow and ambient.
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from .. import schema as qc
from ..exceptions import AuthoringError
from .plane_fit import PlaneFit, plane_frame


def gf_matrix(m: np.ndarray) -> Gf.Matrix4d:
    """A column-vector 4×4 as USD's row-vector Gf.Matrix4d."""
    return Gf.Matrix4d(np.asarray(m, dtype=float).T.tolist())


def affine(cols, t, scale: float = 1.0) -> np.ndarray:
    """The column-vector 4×4 with basis ``cols`` (x, y, z) × ``scale`` and translation ``t``."""
    m = np.eye(4)
    for i, c in enumerate(cols):
        m[:3, i] = scale * np.asarray(c, np.float64)
    m[:3, 3] = t
    return m


def new_prim_path(stage: Usd.Stage, name: str, group: str) -> Sdf.Path:
    """``name`` if it is an absolute path, else ``/<defaultPrim>/<group>/<name>`` (the group a Scope
    created when missing)."""
    if name.startswith("/"):
        if not Sdf.Path.IsValidPathString(name):
            raise AuthoringError(f"{name!r}: not a valid prim path")
        return Sdf.Path(name)
    if not Sdf.Path.IsValidIdentifier(name):
        raise AuthoringError(f"{name!r}: expected a prim name (letters, digits, _) or an absolute prim path")
    root = stage.GetDefaultPrim()
    parent = (root.GetPath() if root else Sdf.Path.absoluteRootPath).AppendChild(group)
    if not stage.GetPrimAtPath(parent):
        UsdGeom.Scope.Define(stage, parent)
    return parent.AppendChild(name)


def plane_size(fit: PlaneFit, points: np.ndarray) -> float:
    """A square side that covers the fitted points twice over (the mask, not the plane, should
    decide where a proxy ends; an unmasked plane this size reaches well past the region)."""
    inl = np.abs(fit.distance(points)) <= max(3.0 * fit.sigma, fit.threshold)
    p = points[inl] if inl.any() else points
    return float(max(4.0 * np.max(np.linalg.norm(p - fit.centroid, axis=1)), 1e-6))


def author_plane_proxy(stage: Usd.Stage, name: str, fit: PlaneFit, right, *, size: float,
                       mask: str | None = None, layer: int | None = None, shadow_model: str | None = None) -> dict:
    """Write (or replace) the plane proxy ``name`` for ``fit``; ``right``: the camera's right axis,
    which the plane's local X follows (so its width runs across the frame)."""
    path = new_prim_path(stage, name, "Proxies")
    existing = stage.GetPrimAtPath(path)
    if existing and not existing.IsA(UsdGeom.Plane):
        raise AuthoringError(f"<{path}> is a {existing.GetTypeName() or 'typeless prim'} (expected a UsdGeom "
                             "Plane or nothing there)")
    if shadow_model is not None and not qc.ShadowModel(stage.GetPrimAtPath(shadow_model)):
        raise AuthoringError(f"--shadow-model <{shadow_model}>: not a QcShadowModel prim")
    if not (np.isfinite(size) and size > 0):
        raise AuthoringError(f"--size {size}: expected a plane side > 0 (world units)")
    plane = UsdGeom.Plane.Define(stage, path)
    plane.CreateAxisAttr(UsdGeom.Tokens.y)
    plane.CreateWidthAttr(float(size))
    plane.CreateLengthAttr(float(size))
    plane.CreateDoubleSidedAttr(True)
    UsdGeom.Imageable(plane.GetPrim()).CreatePurposeAttr(UsdGeom.Tokens.guide)
    xf = affine(plane_frame(fit.normal, right), fit.centroid)
    plane.ClearXformOpOrder()
    plane.AddTransformOp().Set(gf_matrix(xf))
    half = 0.5 * size
    plane.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-half, 0, -half), Gf.Vec3f(half, 0, half)]))
    api = qc.ProxyAPI.Apply(plane.GetPrim())
    api.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
    if mask is not None:
        api.CreateMaskAttr(Sdf.AssetPath(mask))
    if layer is not None:
        api.CreateLayerAttr(int(layer))
    if shadow_model is not None:
        api.CreateShadowModelRel().SetTargets([Sdf.Path(shadow_model)])
    return {"prim": str(path), "size": float(size), "transform": xf.tolist()}


def plane_report(fit: PlaneFit, camera, meters_per_unit: float) -> dict:
    """The fit in the user's terms: normal, inliers, RMS in mm, the camera's height above the plane
    and the angle between its viewing axis and the plane."""
    mm = 1000.0 * meters_per_unit
    out = fit.as_dict()
    out.update({"rms_mm": fit.rms * mm, "sigma_mm": fit.sigma * mm, "inlier_rms_mm": fit.inlier_rms * mm,
                "threshold_mm": fit.threshold * mm,
                "camera_height": float(fit.distance(camera.position)),
                "camera_tilt_deg": float(np.degrees(np.arcsin(np.clip(-camera.forward @ fit.normal, -1, 1))))})
    return out
