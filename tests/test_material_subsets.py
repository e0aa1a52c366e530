"""Per-face materials (issue 14, part 4): materialBind GeomSubsets and collection-based bindings
resolved by UsdShade's ComputeBoundMaterial, on the usd-wg sedan (per-face materials as a DCC
exports them) and on small meshes whose right answer is known face by face."""

from __future__ import annotations

import os

import numpy as np
import pytest
from shotkit import SHARED_DATA, cube_mesh, make_shot

from qcusd import schema as qc
from qcusd.shot import open_shot, read_shot

from pxr import Gf, Usd, UsdGeom, UsdShade

SEDAN = os.path.join(SHARED_DATA, "assets", "usdwg", "Vehicles", "USD_Mini_Car_Kit", "assets", "vehicles",
                     "sedan", "asset", "sedanFullAsset.usda")


def _qc_material(stage, path, colour):
    """A Barycentric material whose four control colours are ``colour`` (an unlit object shows it)."""
    material = UsdShade.Material.Define(stage, path)
    _qc_api(material.GetPrim(), colour)
    return material


def _qc_api(prim, colour):
    bary = qc.BarycentricMaterialAPI.Apply(prim)
    for make in (bary.CreateC00Attr, bary.CreateC01Attr, bary.CreateC10Attr, bary.CreateC11Attr):
        make(Gf.Vec3f(*colour))
    bary.CreateIlluminationRangeAttr(Gf.Vec2f(0, 1))


def _sedan_shot(folder, *, with_api=True) -> str:
    """make_shot's set with the usd-wg sedan referenced as the CG object, seen from the side
    (its length along X, 0.1 scale: about 47 × 23 plate pixels); every material the sedan
    brings gets QcBarycentricMaterialAPI (a colour of its own) in the shot's layer."""
    path = make_shot(str(folder), with_object=False)
    stage = Usd.Stage.Open(path)
    car = UsdGeom.Xform.Define(stage, "/Shot/CG/Sedan")
    car.GetPrim().GetReferences().AddReference(SEDAN)
    qc.InsertAPI.Apply(car.GetPrim())
    xf = UsdGeom.XformCommonAPI(car.GetPrim())
    xf.SetTranslate(Gf.Vec3d(0, -6, 14))
    xf.SetRotate(Gf.Vec3f(0, 90, 0))
    xf.SetScale(Gf.Vec3f(0.1, 0.1, 0.1))
    if with_api:
        rng = np.random.default_rng(7)
        for prim in Usd.PrimRange(car.GetPrim()):
            if prim.IsA(UsdShade.Material):
                _qc_api(prim, 0.1 + 0.8 * rng.random(3))
    stage.GetRootLayer().Save()
    return path


def _subset_truth(stage, mesh_path):
    """For each materialBind subset of a mesh: (bound material path, world-space centroids of its
    faces), computed here from USD's own data (points, face indices, ComputeLocalToWorldTransform)."""
    prim = stage.GetPrimAtPath(mesh_path)
    mesh = UsdGeom.Mesh(prim)
    tc = Usd.TimeCode(1)
    pts = np.asarray(mesh.GetPointsAttr().Get(tc), float)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(tc))
    idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(tc))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    m = np.asarray(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(tc), float)
    world = pts @ m[:3, :3] + m[3, :3]  # USD's row-vector convention
    out = []
    for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
        material, _ = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()
        faces = np.asarray(subset.GetIndicesAttr().Get(tc))
        cents = np.array([world[idx[starts[f]:starts[f] + counts[f]]].mean(axis=0) for f in faces])
        out.append((str(material.GetPath()), cents))
    return out


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    key = np.round(a, 3)  # float32 noise must not reorder rows that are equal to 1e-4
    return a[np.lexsort(key.T[::-1])]


@pytest.mark.skipif(not os.path.isfile(SEDAN), reason="the usd-wg sedan is in ../shared/data")
def test_sedan_per_face_materials_are_read_from_its_geomsubsets(tmp_path):
    """The sedan binds every material through materialBind GeomSubsets (none on its 5 meshes):
    no "no material bound" problem, its 13 materials read (5 on the body, 2 on each of the 4
    wheels), and each subset's faces, and only those, carry its material: the triangles of
    every CGMesh piece are exactly its subset's faces (all of them are triangles)."""
    shot = read_shot(_sedan_shot(tmp_path))
    assert not [str(p) for p in shot.problems], shot.problems
    assert len(shot.materials) == 13
    frame = shot.frame(1.0)
    stage = shot.stage
    meshes = [p for p in Usd.PrimRange(stage.GetPrimAtPath("/Shot/CG/Sedan")) if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == 5
    paths = {m.path for m in frame.meshes}
    assert paths == {str(p.GetPath()) for p in meshes}
    index = {m.path: i for i, m in enumerate(shot.materials)}
    checked = 0
    for prim in meshes:
        pieces = [m for m in frame.meshes if m.path == str(prim.GetPath())]
        truth = _subset_truth(stage, prim.GetPath())
        assert len(pieces) == len(truth)  # one material per subset on the sedan
        for material_path, cents in truth:
            piece = next(m for m in pieces if m.material == index[material_path])
            got = piece.points.astype(np.float64)[piece.faces].mean(axis=1)
            np.testing.assert_allclose(_sorted_rows(got), _sorted_rows(cents), atol=1e-4)
            checked += 1
    assert checked == 13
    from qcusd.check import summary_lines

    line = next(x for x in summary_lines(shot, 1.0) if x.startswith("CG objects:"))
    assert line == "CG objects: 1 (5 meshes, 1359 triangles at 1), materials: 13"  # USD's meshes, not the pieces


@pytest.mark.skipif(not os.path.isfile(SEDAN), reason="the usd-wg sedan is in ../shared/data")
def test_sedan_without_qc_materials_names_each_subset(tmp_path):
    """Unchanged usd-wg materials (UsdPreviewSurface only): the problem names each subset and its
    material, not "no material bound" on the mesh."""
    problems = [str(p) for p in read_shot(_sedan_shot(tmp_path, with_api=False)).problems]
    assert not [p for p in problems if "no material bound" in p], problems
    body = [p for p in problems if "/Shot/CG/Sedan/Sedan/geo/" in p and "has no QcBarycentricMaterialAPI" in p]
    assert len(body) == 5, problems
    assert any("_7_redMax" in p and "redMaterial" in p for p in body)


@pytest.mark.skipif(not os.path.isfile(SEDAN), reason="the usd-wg sedan is in ../shared/data")
def test_sedan_render_shows_each_visible_subset_material(tmp_path):
    """Rendered (object pass, 1 spp): the material under each pixel is the one of the subset the
    camera ray hits. The side view shows the red body, the windows and both wheel greys; pixels
    that see the car carry no material the sedan does not bind."""
    from qcusd.pipeline import ShotContext

    shot = open_shot(_sedan_shot(tmp_path))
    result = ShotContext(shot, spp=1).render(1.0)
    mat = np.asarray(result.aovs.obj_material)
    seen = {shot.materials[k].path.rsplit("/", 1)[-1] for k in np.unique(mat[mat >= 0])}
    assert {"redMaterial", "windowMaterial", "greyMediumMaterial", "greyLightMaterial"} <= seen, seen
    covered = np.count_nonzero(mat >= 0)
    assert 300 < covered < 64 * 48 // 2, covered


def _cube_shot(folder) -> tuple[str, Usd.Stage]:
    path = make_shot(str(folder), with_object=False)
    stage = Usd.Stage.Open(path)
    obj = UsdGeom.Xform.Define(stage, "/Shot/CG/Object")
    qc.InsertAPI.Apply(obj.GetPrim())
    cube_mesh(stage, "/Shot/CG/Object/Cube")
    return path, stage


def test_subset_faces_outside_any_subset_take_the_mesh_binding(tmp_path):
    """A cube (6 quads) with a subset {1, 4} bound to "Top" and its mesh bound to "Rest": the 4
    other faces (8 triangles) are "Rest", the subset's 4 triangles "Top"."""
    path, stage = _cube_shot(tmp_path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    top = _qc_material(stage, "/Shot/Materials/Top", (0.9, 0.1, 0.1))
    rest = _qc_material(stage, "/Shot/Materials/Rest", (0.1, 0.9, 0.1))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(rest)
    subset = UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset("top", [1, 4])
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(top)
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert not shot.problems, [str(p) for p in shot.problems]
    by_name = {m.path.rsplit("/", 1)[-1]: i for i, m in enumerate(shot.materials)}
    pieces = {m.material: m for m in shot.frame(1.0).meshes}
    assert sorted(pieces) == sorted(by_name.values())
    assert len(pieces[by_name["Top"]].faces) == 4 and len(pieces[by_name["Rest"]].faces) == 8
    # faces 1 (z = +4 + 4) and 4 (x = −4): their triangles' vertices all lie on those planes
    top_pts = pieces[by_name["Top"]].points[pieces[by_name["Top"]].faces]
    on = np.isclose(top_pts[..., 2], 8.0).all(axis=1) | np.isclose(top_pts[..., 0], -4.0).all(axis=1)
    assert on.all()


def test_subset_without_a_binding_inherits_the_mesh_material(tmp_path):
    """A subset with no binding of its own resolves, as UsdShade does, to its mesh's material."""
    path, stage = _cube_shot(tmp_path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(_qc_material(stage, "/Shot/Materials/A", (0.5, 0.5, 0.5)))
    UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset("loose", [0, 2])
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert not shot.problems, [str(p) for p in shot.problems]
    assert len(shot.materials) == 1 and {m.material for m in shot.frame(1.0).meshes} == {0}


def test_faces_outside_subsets_with_no_mesh_binding_is_a_problem(tmp_path):
    path, stage = _cube_shot(tmp_path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    subset = UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset("top", [1])
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(_qc_material(stage, "/Shot/Materials/T", (1, 0, 0)))
    stage.GetRootLayer().Save()
    problems = [str(p) for p in read_shot(path).problems]
    assert problems == ["</Shot/CG/Object/Cube>: no material bound to its 5 faces outside materialBind "
                        "GeomSubsets (expected a UsdShade.Material with QcBarycentricMaterialAPI)"], problems


@pytest.mark.parametrize("indices, expected", [
    ([1, 6], "</Shot/CG/Object/Cube/b>.indices: face 6 outside 0…5 (expected faces of </Shot/CG/Object/Cube>)"),
    ([0, 3], "</Shot/CG/Object/Cube/b>.indices: face 0 is also in </Shot/CG/Object/Cube/a> "
             "(expected each face in one materialBind GeomSubset)"),
])
def test_bad_subset_indices_are_problems(tmp_path, indices, expected):
    path, stage = _cube_shot(tmp_path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(_qc_material(stage, "/Shot/Materials/M", (0.5, 0.5, 0.5)))
    api = UsdShade.MaterialBindingAPI(mesh.GetPrim())
    api.CreateMaterialBindSubset("a", [0, 2])
    api.CreateMaterialBindSubset("b", indices)
    stage.GetRootLayer().Save()
    problems = [str(p) for p in read_shot(path).problems]
    assert problems == [expected], problems


def test_collection_based_binding_is_honoured(tmp_path):
    """Materials bound through collections on the object's root (material:binding:collection:*),
    none on the mesh or the subset: the mesh's faces get the collection that names the mesh,
    the subset's face (2 triangles) the one that names the subset, as ComputeBoundMaterial
    resolves them."""
    path, stage = _cube_shot(tmp_path)
    root = stage.GetPrimAtPath("/Shot/CG/Object")
    mesh = stage.GetPrimAtPath("/Shot/CG/Object/Cube")
    body = _qc_material(stage, "/Shot/Materials/Body", (0.2, 0.3, 0.9))
    lid = _qc_material(stage, "/Shot/Materials/Lid", (0.9, 0.8, 0.1))
    subset = UsdShade.MaterialBindingAPI(mesh).CreateMaterialBindSubset("lid", [1])
    all_of_it = Usd.CollectionAPI.Apply(root, "everything")
    all_of_it.CreateIncludesRel().AddTarget(mesh.GetPath())
    all_of_it.CreateExpansionRuleAttr(Usd.Tokens.explicitOnly)  # the mesh, not its subsets
    lid_only = Usd.CollectionAPI.Apply(root, "lid")
    lid_only.CreateIncludesRel().AddTarget(subset.GetPrim().GetPath())
    lid_only.CreateExpansionRuleAttr(Usd.Tokens.explicitOnly)
    api = UsdShade.MaterialBindingAPI.Apply(root)
    api.Bind(all_of_it, body, "everything")
    api.Bind(lid_only, lid, "lid")
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert not shot.problems, [str(p) for p in shot.problems]
    by_name = {m.path.rsplit("/", 1)[-1]: i for i, m in enumerate(shot.materials)}
    pieces = {m.material: len(m.faces) for m in shot.frame(1.0).meshes}
    assert pieces == {by_name["Lid"]: 2, by_name["Body"]: 10}


def test_subset_follows_catmull_clark_refinement(tmp_path):
    """A catmullClark cube (USD's fallback scheme) with its top face in a subset: after the two
    refinement levels each face is 16 quads = 32 triangles, and by the cube's symmetry the top
    face's children are exactly the triangles in the cone z > |x|, z > |y| about its centre."""
    path, stage = _cube_shot(tmp_path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    mesh.GetSubdivisionSchemeAttr().Set(UsdGeom.Tokens.catmullClark)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(_qc_material(stage, "/Shot/Materials/Rest", (0, 1, 0)))
    subset = UsdShade.MaterialBindingAPI(mesh.GetPrim()).CreateMaterialBindSubset("top", [1])  # z = +4 + 4
    UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(_qc_material(stage, "/Shot/Materials/Top", (1, 0, 0)))
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert not shot.problems, [str(p) for p in shot.problems]
    top = shot.materials.index(next(m for m in shot.materials if m.path.endswith("/Top")))
    pieces = {m.material: m for m in shot.frame(1.0).meshes}
    assert len(pieces[top].faces) == 32 and len(pieces[1 - top].faces) == 5 * 32
    for material, piece in pieces.items():
        c = piece.points[piece.faces].mean(axis=1) - np.array([0.0, 0.0, 4.0])
        in_cone = (c[:, 2] > np.abs(c[:, 0])) & (c[:, 2] > np.abs(c[:, 1]))
        assert in_cone.all() if material == top else not in_cone.any()
