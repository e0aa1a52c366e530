"""Inserted objects (QcInsertAPI): the CG objects, their render-purpose meshes (topology and
finiteness checked at the first frame) and the materials bound to them — to the mesh, or per
face through ``materialBind`` GeomSubsets (as Maya, Houdini and Blender export them), each
resolved by UsdShade's ``ComputeBoundMaterial`` (direct and collection-based bindings); and, per
frame, their triangulated world-space meshes as CGMesh values (:func:`read_meshes`), one per
material of a mesh."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import schema as qc
from ..usdgeom import mesh_geometry, transform_normals, transform_points, vertex_normals, world_matrix
from ..values import CGMesh, MaterialSpec
from .context import ReadContext
from .materials import read_material

from pxr import Usd, UsdGeom, UsdShade  # noqa: E402  (after qcusd registers schemas)


@dataclass(frozen=True)
class MeshMaterials:
    """The materials (indices into the shot's materials) of one mesh's faces: ``subsets`` holds
    (authored face indices, material) per materialBind GeomSubset; every other face has
    ``default`` (the mesh's own bound material; −1 when none is needed)."""

    default: int = -1
    subsets: tuple[tuple[np.ndarray, int], ...] = ()

    def per_face(self, n_faces: int) -> np.ndarray:
        """(n_faces,) material of each authored face (indices past n_faces, after a topology
        change over time, are ignored)."""
        out = np.full(n_faces, self.default, np.int64)
        for faces, material in self.subsets:
            out[faces[faces < n_faces]] = material
        return out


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
    (materials, objects, mesh prim → MeshMaterials)."""
    materials: list[MaterialSpec] = []
    mat_index: dict[str, int] = {}
    objects: list[CGObject] = []
    mat_of_mesh: dict[str, MeshMaterials] = {}

    def bound(prim, what_faces: str) -> int | None:
        """The index of the material bound to ``prim`` (a mesh or a GeomSubset), or None with a
        problem at ``prim``."""
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not material or not qc.BarycentricMaterialAPI(material.GetPrim()):
            what = (f"bound material <{material.GetPath()}> has no QcBarycentricMaterialAPI"
                    if material else f"no material bound{what_faces}")
            ctx.problems.add(prim.GetPath(), None,
                             f"{what} (expected a UsdShade.Material with QcBarycentricMaterialAPI)")
            return None
        mpath = str(material.GetPath())
        if mpath not in mat_index:
            mat_index[mpath] = len(materials)
            materials.append(read_material(ctx, material.GetPrim(), sm_index))
        return mat_index[mpath]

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
            found = _mesh_materials(ctx, mesh, bound)
            if found is not None:
                mat_of_mesh[str(mesh.GetPath())] = found
    if not roots:
        ctx.problems.note("no prim with QcInsertAPI: nothing to insert (the composite is the plate)")
    return materials, objects, mat_of_mesh


def _mesh_materials(ctx: ReadContext, prim, bound) -> MeshMaterials | None:
    """A mesh's per-face materials: its materialBind GeomSubsets' (face indices checked at the
    first frame: in range and in one subset only, as UsdShade requires of that family), and the
    mesh's own bound material for the faces no subset claims."""
    mesh = UsdGeom.Mesh(prim)
    n_faces = len(mesh.GetFaceVertexCountsAttr().Get(ctx.tc) or [])
    owner = np.full(n_faces, -1, np.int64)  # which subset claims each face
    subsets = UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()
    parts = []
    for k, subset in enumerate(subsets):
        where = subset.GetPrim().GetPath()
        if subset.GetElementTypeAttr().Get() != UsdGeom.Tokens.face:
            ctx.problems.add(where, "elementType", f"{subset.GetElementTypeAttr().Get()!r} in the materialBind "
                                                   "family (expected 'face')")
            continue
        faces = np.asarray(subset.GetIndicesAttr().Get(ctx.tc) or [], dtype=np.int64)
        bad = faces[(faces < 0) | (faces >= n_faces)]
        if len(bad):
            ctx.problems.add(where, "indices", f"face {int(bad[0])} outside 0…{n_faces - 1} "
                                               f"(expected faces of <{prim.GetPath()}>)")
            continue
        taken = faces[owner[faces] >= 0]
        if len(taken):
            ctx.problems.add(where, "indices", f"face {int(taken[0])} is also in <{subsets[owner[taken[0]]].GetPath()}> "
                                               "(expected each face in one materialBind GeomSubset)")
            continue
        owner[faces] = k
        material = bound(subset.GetPrim(), "")
        if material is not None:
            parts.append((faces, material))
    default = -1
    rest = int(np.count_nonzero(owner < 0))
    if rest or not subsets:
        default = bound(prim, f" to its {rest} faces outside materialBind GeomSubsets" if subsets else "")
        if default is None:
            return None
    return MeshMaterials(default, tuple(parts))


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


def read_meshes(stage: Usd.Stage, objects: list[CGObject], material_of_mesh: dict[str, MeshMaterials],
                time: float) -> list[CGMesh]:
    """The CG objects' triangulated world-space meshes at ``time`` (visible ones only): one
    CGMesh per material of a mesh (a mesh without materialBind GeomSubsets is one CGMesh)."""
    # Always a numeric time code: it returns held/interpolated time samples and, where an
    # attribute has none, its default (Usd.TimeCode.Default() would ignore time samples).
    tc = Usd.TimeCode(time)
    out = []
    for obj in objects:
        for path in obj.mesh_prims:
            prim = stage.GetPrimAtPath(path)
            if UsdGeom.Imageable(prim).ComputeVisibility(tc) == UsdGeom.Tokens.invisible:
                continue
            points, faces, normals, tri_face = mesh_geometry(prim, tc)
            if len(faces) == 0:
                continue
            m = world_matrix(prim, tc)
            wp = transform_points(m, points)
            if normals is None:
                wn = vertex_normals(wp, faces)
            else:
                wn = transform_normals(m, normals).astype(np.float32)
            mats = material_of_mesh.get(path, MeshMaterials())
            flags = (obj.casts_shadows, obj.reflected, obj.refracted)
            if not mats.subsets:
                out.append(CGMesh(path, wp.astype(np.float32), faces, wn, mats.default, *flags))
                continue
            n_faces = len(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get(tc) or [])
            tri_material = mats.per_face(n_faces)[tri_face]
            # normals come from the whole mesh first: smooth shading is not broken at a subset's edge
            for material in np.unique(tri_material):
                tris = faces[tri_material == material]
                used, local = np.unique(tris, return_inverse=True)
                out.append(CGMesh(path, wp[used].astype(np.float32), local.reshape(-1, 3).astype(np.int32),
                                  wn[used], int(material), *flags))
    return out
