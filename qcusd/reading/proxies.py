"""Proxies (QcProxyAPI, Ch. 6–7): masked-3D gprims and meshes, or mock-3D maps
(:mod:`qcusd.reading.mock3d`), with what they receive, their optics (ior, thickness,
reflectance, roughness, glass model), their masks and their shadow model."""

from __future__ import annotations

import math

import numpy as np

from .. import schema as qc
from ..proxy import is_closed, rasterize_polygon
from ..usdgeom import gprim_params, mesh_triangles, transform_points, world_matrix
from ..values import Camera, ProxySpec, Receives
from .animation import note_animated
from .context import ReadContext
from .mock3d import read_mock3d

from pxr import UsdGeom  # noqa: E402  (after qcusd registers schemas)


def read_proxies(ctx: ReadContext, prims, camera: Camera | None, sm_index: dict[str, int]) -> list[ProxySpec]:
    """Every prim with QcProxyAPI as a ProxySpec (``sm_index``: shadow-model prim → index)."""
    proxies = []
    for prim in prims:
        api = qc.ProxyAPI(prim)
        if not api:
            if qc.Mock3D(prim):
                ctx.problems.add(prim.GetPath(), None,
                                 "QcMock3D without QcProxyAPI (expected the API applied: a mock-3D map "
                                 "is a proxy)")
            continue
        spec = proxy_geometry(ctx, prim, camera)
        if spec is None:
            continue
        note_animated(ctx, prim, "proxy")
        spec.layer = int(ctx.value(api.GetLayerAttr(), 0))
        tokens = list(ctx.value(api.GetReceivesAttr(), [qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
        bad = [t for t in tokens if t not in qc.RECEIVES]
        if bad:
            ctx.problems.add(prim.GetPath(), api.GetReceivesAttr().GetName(),
                             f"{bad} (expected tokens from {', '.join(qc.RECEIVES)})")
        spec.receives = Receives.from_tokens(t for t in tokens if t in qc.RECEIVES)
        spec.ior = float(ctx.value(api.GetIorAttr(), 1.5))
        spec.thickness = float(ctx.value(api.GetThicknessAttr(), 1.0))
        spec.reflectance = float(ctx.value(api.GetReflectanceAttr(), 1.0))
        spec.roughness = float(ctx.value(api.GetRoughnessAttr(), 0.0))
        spec.holdout = bool(ctx.value(api.GetHoldoutAttr(), True))
        read_glass(ctx, prim, api, spec)
        for attr_name, value in (("ior", spec.ior), ("thickness", spec.thickness)):
            if not math.isfinite(value) or value <= 0:
                attr = getattr(api, f"Get{attr_name.capitalize()}Attr")()
                ctx.problems.add(prim.GetPath(), attr.GetName(), f"{value} (expected > 0)")
        mask = ctx.image(api.GetMaskAttr(), prim, what="mask")
        polygon_attr = api.GetMaskPolygonAttr()
        if ctx.authored(polygon_attr) is not None:
            poly = np.asarray(ctx.authored(polygon_attr), dtype=np.float64).reshape(-1, 2)
            if len(poly) < 3 or not np.all(np.isfinite(poly)):
                ctx.problems.add(prim.GetPath(), polygon_attr.GetName(),
                                 f"{len(poly)} points (expected ≥ 3 finite plate-pixel points)")
            elif ctx.width:
                pmask = rasterize_polygon(poly, ctx.width, ctx.height)
                mask = pmask if mask is None else mask * pmask
        if spec.mask is not None:  # the QcMock3D's own qc:mask
            mask = spec.mask if mask is None else mask * spec.mask
        spec.mask = None if mask is None else np.clip(mask, 0.0, 1.0).astype(np.float32)
        if spec.normal_positions == qc.NORMAL_POSITIONS_LIGHT_PATH and spec.mask is None:
            # Ch. 7.1 integrates from the shape's boundary, where the height is known
            ctx.problems.add(prim.GetPath(), qc.Mock3D(prim).GetNormalPositionsAttr().GetName(),
                             f"{qc.NORMAL_POSITIONS_LIGHT_PATH!r} without a mask (expected qc:mask or "
                             "qc:proxy:mask/maskPolygon: the shape's boundary, where its height is 0)")
        spec.translucency_mask = ctx.image(api.GetTranslucencyMaskAttr(), prim, what="translucency mask")
        sm_targets = ctx.targets(api.GetShadowModelRel(), prim, expect="a QcShadowModel")
        for t in sm_targets:
            if str(t.GetPath()) not in sm_index:
                ctx.problems.add(prim.GetPath(), api.GetShadowModelRel().GetName(),
                                 f"target <{t.GetPath()}> is a {t.GetTypeName() or 'typeless prim'} "
                                 "(expected a QcShadowModel)")
            else:
                spec.shadow_model = sm_index[str(t.GetPath())]
        proxies.append(spec)
    return proxies


def read_glass(ctx: ReadContext, prim, api, spec: ProxySpec) -> None:
    """qc:proxy:glass: a token of GLASS_MODELS; "solid" needs a closed proxy. Unset, the
    fallback (solid for closed proxies, shell otherwise) is resolved here, so the ProxySpec
    says what will be traced."""
    attr = api.GetGlassAttr()
    value = ctx.authored(attr)
    closed = is_closed(spec)
    if value is None:
        spec.glass = qc.GLASS_SOLID if closed else qc.GLASS_SHELL
        return
    value = str(value)
    if value not in qc.GLASS_MODELS:
        ctx.problems.add(prim.GetPath(), attr.GetName(),
                         f"{value!r} (expected one of {', '.join(qc.GLASS_MODELS)})")
        spec.glass = qc.GLASS_SHELL
    elif value == qc.GLASS_SOLID and not closed:
        what = "an open mesh" if spec.kind == "mesh" else f"a {spec.kind} proxy"
        ctx.problems.add(prim.GetPath(), attr.GetName(),
                         f"'solid' on {what} (expected a closed proxy: Sphere, Cube, Cylinder, Cone "
                         "or a Mesh whose every edge two faces share; or 'shell')")
        spec.glass = qc.GLASS_SHELL
    else:
        spec.glass = value


def proxy_geometry(ctx: ReadContext, prim, camera) -> ProxySpec | None:
    """A proxy prim's geometry in world space (a gprim's kind and sizes, a mesh's triangles, or
    a mock-3D map), before its QcProxyAPI attributes; None (with a problem) when it has none."""
    path = str(prim.GetPath())
    m = world_matrix(prim, ctx.tc) if prim.IsA(UsdGeom.Xformable) else np.eye(4)
    if not np.all(np.isfinite(m)):
        ctx.problems.add(path, None, "world transform has NaN/inf (expected a finite xform)")
        return None
    mock = qc.Mock3D(prim)
    if mock:
        return read_mock3d(ctx, prim, mock, m)
    if ctx.has_bad_attrs(prim):  # a size of the wrong type or outside its domain: reported
        return None
    kind, params = gprim_params(prim, ctx.tc)
    if not kind:
        ctx.problems.add(path, None, f"QcProxyAPI on a {prim.GetTypeName() or 'typeless prim'} "
                                     "(expected a UsdGeom Plane, Cube, Sphere, Cylinder, Cone, Mesh or a QcMock3D)")
        return None
    spec = ProxySpec(path, kind, to_world=m, params=params)
    if kind == "mesh":
        points, faces = mesh_triangles(prim, ctx.tc)
        spec.mesh_points = transform_points(m, points).astype(np.float32)
        spec.mesh_faces = faces
        spec.to_world = np.eye(4)
    return spec
