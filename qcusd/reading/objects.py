"""Inserted objects (QcInsertAPI): the CG objects, their render-purpose meshes (topology and
finiteness checked at the first frame) and the materials bound to them; and, per frame, their
triangulated world-space meshes as CGMesh values (:func:`read_meshes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import schema as qc
from ..usdgeom import mesh_geometry, transform_normals, transform_points, vertex_normals, world_matrix
from ..values import CGMesh, MaterialSpec
from .context import ReadContext
from .materials import read_material

from pxr import Usd, UsdGeom, UsdShade  # noqa: E402  (after qcusd registers schemas)


@dataclass
class CGObject:
    """A prim with QcInsertAPI and the meshes under it."""

    prim: str
    mesh_prims: list[str]
    casts_shadows: bool = True
    reflected: bool = True
    refracted: bool = True


def read_objects(ctx: ReadContext, prims, sm_index):
    """Every QcInsertAPI prim as a CGObject, with the materials its meshes are bound to:
    (materials, objects, mesh prim → material index)."""
    materials: list[MaterialSpec] = []
    mat_index: dict[str, int] = {}
    objects: list[CGObject] = []
    mat_of_mesh: dict[str, int] = {}
    roots = [p for p in prims if qc.InsertAPI(p)]
    for root in roots:
        api = qc.InsertAPI(root)
        meshes = [p for p in Usd.PrimRange(root) if p.IsA(UsdGeom.Mesh)
                  and UsdGeom.Imageable(p).ComputePurpose() in (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)]
        if not meshes:
            ctx.problems.add(root.GetPath(), None, "QcInsertAPI prim has no UsdGeom.Mesh below it "
                                                   "(expected the CG object's meshes)")
        obj = CGObject(str(root.GetPath()), [str(m.GetPath()) for m in meshes],
                       bool(ctx.value(api.GetCastsShadowsAttr(), True)),
                       bool(ctx.value(api.GetReflectedAttr(), True)),
                       bool(ctx.value(api.GetRefractedAttr(), True)))
        objects.append(obj)
        for mesh in meshes:
            check_mesh(ctx, mesh)
            material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
            if not material or not qc.BarycentricMaterialAPI(material.GetPrim()):
                what = (f"bound material <{material.GetPath()}> has no QcBarycentricMaterialAPI"
                        if material else "no material bound")
                ctx.problems.add(mesh.GetPath(), None,
                                 f"{what} (expected a UsdShade.Material with QcBarycentricMaterialAPI)")
                continue
            mpath = str(material.GetPath())
            if mpath not in mat_index:
                mat_index[mpath] = len(materials)
                materials.append(read_material(ctx, material.GetPrim(), sm_index))
            mat_of_mesh[str(mesh.GetPath())] = mat_index[mpath]
    if not roots:
        ctx.problems.note("no prim with QcInsertAPI: nothing to insert (the composite is the plate)")
    return materials, objects, mat_of_mesh


def check_mesh(ctx: ReadContext, prim) -> None:
    """Topology and finiteness of a CG mesh at the first frame, as problems (not tracebacks)."""
    if ctx.has_bad_attrs(prim):  # a points/indices attribute of the wrong type: reported
        return
    mesh = UsdGeom.Mesh(prim)
    points = np.asarray(mesh.GetPointsAttr().Get(ctx.tc) or [], dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(ctx.tc) or [], dtype=np.int64)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(ctx.tc) or [], dtype=np.int64)
    if len(points) == 0:
        ctx.problems.add(prim.GetPath(), mesh.GetPointsAttr().GetName(),
                         f"no points at time {ctx.tc.GetValue():g} (expected the mesh's vertices)")
    elif not np.all(np.isfinite(points)):
        ctx.problems.add(prim.GetPath(), mesh.GetPointsAttr().GetName(),
                         f"NaN/inf at time {ctx.tc.GetValue():g} (expected finite positions)")
    if counts.sum() != len(indices) or np.any(counts < 0):
        ctx.problems.add(prim.GetPath(), mesh.GetFaceVertexCountsAttr().GetName(),
                         f"sum {int(counts.sum())} ≠ {len(indices)} faceVertexIndices "
                         "(expected one index per face corner)")
    elif len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        ctx.problems.add(prim.GetPath(), mesh.GetFaceVertexIndicesAttr().GetName(),
                         f"index {int(indices.max() if indices.max() >= len(points) else indices.min())} "
                         f"outside 0…{len(points) - 1} (expected indices of existing points)")
    if not np.all(np.isfinite(world_matrix(prim, ctx.tc))):
        ctx.problems.add(prim.GetPath(), None, "world transform has NaN/inf (expected a finite xform)")


def read_meshes(stage: Usd.Stage, objects: list[CGObject], material_of_mesh: dict[str, int],
                time: float) -> list[CGMesh]:
    """The CG objects' triangulated world-space meshes at ``time`` (visible ones only)."""
    # Always a numeric time code: it returns held/interpolated time samples and, where an
    # attribute has none, its default (Usd.TimeCode.Default() would ignore time samples).
    tc = Usd.TimeCode(time)
    out = []
    for obj in objects:
        for path in obj.mesh_prims:
            prim = stage.GetPrimAtPath(path)
            if UsdGeom.Imageable(prim).ComputeVisibility(tc) == UsdGeom.Tokens.invisible:
                continue
            points, faces, normals = mesh_geometry(prim, tc)
            if len(faces) == 0:
                continue
            m = world_matrix(prim, tc)
            wp = transform_points(m, points)
            if normals is None:
                wn = vertex_normals(wp, faces)
            else:
                wn = transform_normals(m, normals).astype(np.float32)
            out.append(CGMesh(path, wp.astype(np.float32), faces, wn, material_of_mesh.get(path, -1),
                              obj.casts_shadows, obj.reflected, obj.refracted))
    return out
