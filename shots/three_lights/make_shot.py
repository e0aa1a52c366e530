#!/usr/bin/env python
"""Build the example shot ``three_lights`` with its ground truth (Akleman Ch. 12–13).

A synthetic "photograph" (the plate) of a tan cylinder standing on a grey floor lit by three
coloured lights — a bluish spot light L0 from the front (its cone edge crosses the floor in
front of the cylinder), a reddish L1 and a greenish L2 (small sphere emitters) from behind — and
a dim sky, path-traced with Mitsuba 3; then the same scene with a CG sphere is path-traced as
the ground truth. The lights' shadows and L0's cone edge cut the floor into all 2^3 = 8 lit/
unlit combinations; the sphere's new shadows cross the cylinder's real ones.

From the scene the script derives what a user would otherwise paint: anti-aliased coverage
masks and each light's plate shadow mask (``qc:light:shadowMask``, by ray tests toward the light,
times L0's cone falloff). The shot is authored through ``qcusd.schema`` with an empty shadow
model, and its 8 colours are then sampled from the plate with ``qcusd sample`` (automatic
pixels from the shadow masks, 5 × 5 kernels) — the tool a user would run.

    python shots/three_lights/make_shot.py            # the committed files
    python shots/three_lights/make_shot.py --spp 64   # quick look

Conventions (DESIGN.md): Y-up world, 1 unit = 1 m; pixels (x, y) = (column, row) from the
top-left; colours stored as plate-encoded floats (8-bit / 255).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # shots/: shotio
from shotio import affine, author_render_settings, mask8, mask16, write_png  # noqa: E402

WIDTH, HEIGHT = 480, 320
SUPERSAMPLE = 4
LIGHT_SAMPLES = 32              # shadow rays per sub-pixel toward each sphere light
SPP = 1024
MAX_DEPTH = 6
SEED = 7                        # plate and truth: same seed (correlated noise)
SEED_LIGHTS = 1234
CLIP_NEAR, CLIP_FAR = 0.05, 1000.0
FOCAL_LENGTH = 35.0
H_APERTURE = 36.0
V_APERTURE = H_APERTURE * HEIGHT / WIDTH
FOV_X = math.degrees(2.0 * math.atan(0.5 * H_APERTURE / FOCAL_LENGTH))
CAM_TARGET = np.array([0.15, 0.0, 0.45])
CAM_DISTANCE = 3.4
CAM_ELEVATION = 52.0
CAM_AZIMUTH = 12.0              # degrees from +Z toward +X

GROUND_SIZE = 40.0
GROUND_ALBEDO = np.array([0.55, 0.55, 0.55])
CYL_RADIUS, CYL_HEIGHT = 0.25, 0.6
CYL_ALBEDO = np.array([0.62, 0.48, 0.30])
SPHERE_RADIUS = 0.17
SPHERE_CENTER = np.array([0.58, SPHERE_RADIUS, 0.62])
SPHERE_ALBEDO = np.array([0.70, 0.70, 0.66])

# L0: spot (a point, hard shadow) in front, aimed down-forward; its cone edge crosses the floor
# at z = CONE_EDGE_Z in front of the cylinder. L1, L2: small sphere emitters behind.
LIGHT_SCALE = 1.6               # lights this much farther than the shadow layout needs: flatter drop-off
L0_POS = np.array([0.0, 2.4, 1.9]) * LIGHT_SCALE
L0_TARGET = np.array([0.0, 0.0, 1.4 * LIGHT_SCALE])
CONE_EDGE_Z = 0.45
CONE_TRANSITION = 2.0           # degrees from full to zero (Mitsuba: linear in angle)
L0_COLOR = np.array([0.40, 0.55, 1.00])
L0_IRRADIANCE = 1.0            # at the aim point, normal incidence
LIGHT_RADIUS = 0.04 * LIGHT_SCALE
L1_POS = np.array([0.48, 1.6, -1.32]) * LIGHT_SCALE
L2_POS = np.array([-0.48, 1.6, -1.32]) * LIGHT_SCALE
L1_COLOR = np.array([1.00, 0.42, 0.32])
L2_COLOR = np.array([0.38, 1.00, 0.45])
L12_IRRADIANCE = 1.1           # normal irradiance at the cylinder's foot
SKY_COLOR = np.array([0.60, 0.65, 0.75])
SKY_RADIANCE = 0.22

KERNEL = 5
AO_RADIUS = 0.12
AMBIENT_RANGE = (-1.0, 0.0)     # a = 1 for normals in the upper hemisphere, 0 facing down
SKY_ID, GROUND_ID, CYL_ID, SPHERE_ID = 0, 1, 2, 3

OUT = {
    "plate": "plate.png", "truth": "truth.png", "ground_mask": "ground_mask.png",
    "cyl_mask": "cylinder_mask.png", "object_mask": "truth_object_mask.png",
    "L0": "L0_shadow_mask.png", "L1": "L1_shadow_mask.png", "L2": "L2_shadow_mask.png",
    "usd": "shot.usda", "samples": "samples.json",
}


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def direction(elevation_deg, azimuth_deg):
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])


def srgb_encode(x):
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def srgb_decode(x):
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4))


CAM_EYE = CAM_TARGET + CAM_DISTANCE * direction(CAM_ELEVATION, CAM_AZIMUTH)
L0_AXIS = unit(L0_TARGET - L0_POS)
L0_CUTOFF = math.degrees(math.acos(float(np.dot(unit(np.array([0.0, 0.0, CONE_EDGE_Z]) - L0_POS), L0_AXIS))))
L0_BEAM = L0_CUTOFF - CONE_TRANSITION
L0_INTENSITY = L0_IRRADIANCE * float(np.sum((L0_TARGET - L0_POS) ** 2))
L12_RADIANCE = L12_IRRADIANCE * float(np.sum(L1_POS ** 2)) / (math.pi * LIGHT_RADIUS ** 2)


def usd_camera_matrix():
    forward = unit(CAM_TARGET - CAM_EYE)
    right = unit(np.cross(forward, [0.0, 1.0, 0.0]))
    up = np.cross(right, forward)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -forward, CAM_EYE
    return m


def encode8(linear):
    return np.clip(np.round(srgb_encode(linear) * 255.0), 0, 255).astype(np.uint8)


def sphere_mesh():
    """The CG sphere as a UV mesh (local, centred at 0) with vertex normals."""
    from qcusd.renderer.synthetic import uv_sphere

    m = uv_sphere((0.0, 0.0, 0.0), SPHERE_RADIUS, segments=64, rings=32)
    return m.points.astype(np.float64), m.normals.astype(np.float64), m.faces


def mitsuba_mesh(mi, name, points, normals, tris, albedo):
    props = mi.Properties()
    props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": albedo.tolist()}})
    mesh = mi.Mesh(name, len(points), len(tris), props=props, has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.ascontiguousarray(points, dtype=np.float32).ravel()
    params["vertex_normals"] = np.ascontiguousarray(normals, dtype=np.float32).ravel()
    params["faces"] = np.ascontiguousarray(tris, dtype=np.uint32).ravel()
    params.update()
    return mesh


def scene_dict(mi, *, with_sphere, with_lights=True, spp=SPP, sphere=None):
    T = mi.ScalarTransform4f
    gx = GROUND_SIZE / 2.0
    ground_to_world = affine(np.array([[gx, 0, 0], [0, 0, gx], [0, -gx, 0]]), [0, 0, 0])
    diffuse = lambda a: {"type": "diffuse", "reflectance": {"type": "rgb", "value": a.tolist()}}  # noqa: E731
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": MAX_DEPTH},
        "sensor": {
            "type": "perspective", "fov": FOV_X, "fov_axis": "x",
            "near_clip": CLIP_NEAR, "far_clip": CLIP_FAR,
            "to_world": T().look_at(origin=CAM_EYE.tolist(), target=CAM_TARGET.tolist(), up=[0.0, 1.0, 0.0]),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "a_ground": {"type": "rectangle", "to_world": T(ground_to_world.tolist()), "bsdf": diffuse(GROUND_ALBEDO)},
        "b_cyl": {"type": "cylinder", "p0": [0.0, 0.0, 0.0], "p1": [0.0, CYL_HEIGHT, 0.0], "radius": CYL_RADIUS,
                  "bsdf": diffuse(CYL_ALBEDO)},
        "b_cap": {"type": "disk",
                  "to_world": T().translate([0.0, CYL_HEIGHT, 0.0]).rotate([1, 0, 0], -90).scale(CYL_RADIUS),
                  "bsdf": diffuse(CYL_ALBEDO)},
    }
    if with_sphere:
        d["c_sphere"] = sphere
    if with_lights:
        d["l0"] = {"type": "spot", "intensity": {"type": "rgb", "value": (L0_INTENSITY * L0_COLOR).tolist()},
                   "cutoff_angle": L0_CUTOFF, "beam_width": L0_BEAM,
                   "to_world": T().look_at(origin=L0_POS.tolist(), target=L0_TARGET.tolist(), up=[0, 1, 0])}
        for key, pos, col in (("l1", L1_POS, L1_COLOR), ("l2", L2_POS, L2_COLOR)):
            d[key] = {"type": "sphere", "center": pos.tolist(), "radius": LIGHT_RADIUS,
                      "emitter": {"type": "area", "radiance": {"type": "rgb", "value": (L12_RADIANCE * col).tolist()}}}
        d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": (SKY_RADIANCE * SKY_COLOR).tolist()}}
    return d


def spot_falloff(p):
    """Mitsuba's spot profile at world points p: 1 inside the beam, linear in angle to 0 at the cutoff."""
    v = p - L0_POS
    cos_t = (v @ L0_AXIS) / np.linalg.norm(v, axis=-1)
    ang = np.degrees(np.arccos(np.clip(cos_t, -1, 1)))
    return np.clip((L0_CUTOFF - ang) / (L0_CUTOFF - L0_BEAM), 0.0, 1.0)


def light_points(center, radius, p, rng, n):
    """n points on the sphere light's cap visible from each p (uniform in solid angle)."""
    v = center - p
    dist = np.linalg.norm(v, axis=-1, keepdims=True)
    w = v / dist
    cos_max = np.sqrt(np.maximum(1 - (radius / dist[..., 0]) ** 2, 0))
    out = []
    a = np.cross(w, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b = np.cross(w, a)
    for k in range(n):
        u1, u2 = rng.random(len(p)), rng.random(len(p))
        ct = 1 - u1 * (1 - cos_max)
        st = np.sqrt(np.maximum(1 - ct * ct, 0))
        ph = 2 * np.pi * u2
        d = ct[:, None] * w + st[:, None] * (np.cos(ph)[:, None] * a + np.sin(ph)[:, None] * b)
        # distance to the near side of the light sphere along d
        bb = np.sum(d * v, -1)
        t = bb - np.sqrt(np.maximum(bb * bb - (dist[..., 0] ** 2 - radius ** 2), 0))
        out.append((d, t))
    return out


def geometry_buffers(mi, scene_plate, scene_truth, scene_vis):
    import drjit as dr

    S, W, H = SUPERSAMPLE, WIDTH, HEIGHT
    hs, ws = H * S, W * S
    sensor = scene_plate.sensors()[0]
    rng = np.random.default_rng(SEED_LIGHTS)
    ids_p = np.zeros((hs, ws), np.int32)
    ids_t = np.zeros((hs, ws), np.int32)
    lit = np.ones((3, hs, ws), np.float32)
    pos = np.zeros((hs, ws, 3), np.float32)

    def ids_of(scene, si):
        ids = np.zeros(dr.width(si.t), np.int32)
        valid = np.asarray(si.is_valid(), bool)
        for shape in scene.shapes():
            code = {"a_ground": GROUND_ID, "b_cyl": CYL_ID, "b_cap": CYL_ID, "c_sphere": SPHERE_ID,
                    "sphere": SPHERE_ID}.get(shape.id())
            if code is not None:
                ids[np.asarray(si.shape == mi.ShapePtr(shape), bool) & valid] = code
        return ids

    rows_per_chunk = 32
    for r0 in range(0, hs, rows_per_chunk):
        rows = np.arange(r0, min(hs, r0 + rows_per_chunk))
        yy, xx = np.meshgrid(rows, np.arange(ws), indexing="ij")
        p2 = mi.Point2f(((xx.ravel() + 0.5) / ws).astype(np.float32), ((yy.ravel() + 0.5) / hs).astype(np.float32))
        ray, _ = sensor.sample_ray(0.0, 0.5, p2, mi.Point2f(0.5, 0.5))
        si = scene_plate.ray_intersect(ray)
        ids = ids_of(scene_plate, si)
        ids_p[rows] = ids.reshape(len(rows), -1)
        ids_t[rows] = ids_of(scene_truth, scene_truth.ray_intersect(ray)).reshape(len(rows), -1)
        p = np.stack([np.asarray(c) for c in si.p], -1).astype(np.float64)
        n = np.stack([np.asarray(c) for c in si.n], -1).astype(np.float64)
        pos[rows] = p.reshape(len(rows), -1, 3)
        surf = np.flatnonzero(ids > 0)
        if not len(surf):
            continue
        sub = dr.gather(type(si), si, mi.UInt32(surf.astype(np.uint32)))
        ps, ns = p[surf], n[surf]
        vals = np.ones((3, len(ids)), np.float32)
        # L0: one ray to the point light, times the spot falloff, 0 when facing away
        d0 = L0_POS - ps
        t0 = np.linalg.norm(d0, axis=-1)
        d0 /= t0[:, None]
        ray0 = sub.spawn_ray(mi.Vector3f(*[d0[:, i].astype(np.float32) for i in range(3)]))
        ray0.maxt = mi.Float((t0 * (1 - 1e-4)).astype(np.float32))
        blocked = np.asarray(scene_vis.ray_test(ray0), bool)
        facing = np.sum(d0 * ns, -1) > 0
        vals[0, surf] = (~blocked & facing) * spot_falloff(ps)
        for li, center in ((1, L1_POS), (2, L2_POS)):
            acc = np.zeros(len(surf), np.float32)
            for d, t in light_points(center, LIGHT_RADIUS, ps, rng, LIGHT_SAMPLES):
                r = sub.spawn_ray(mi.Vector3f(*[d[:, i].astype(np.float32) for i in range(3)]))
                r.maxt = mi.Float((t * (1 - 1e-4)).astype(np.float32))
                ok = ~np.asarray(scene_vis.ray_test(r), bool) & (np.sum(d * ns, -1) > 0)
                acc += ok
            vals[li, surf] = acc / LIGHT_SAMPLES
        lit[:, rows] = vals.reshape(3, len(rows), -1)

    def down(a):
        sh = a.shape
        return a.reshape(H, S, W, S, *sh[2:]).mean(axis=(1, 3))

    return {
        "cov_ground": down((ids_p == GROUND_ID).astype(np.float64)),
        "cov_cyl": down((ids_p == CYL_ID).astype(np.float64)),
        "cov_sphere_truth": down((ids_t == SPHERE_ID).astype(np.float64)),
        "lit": [down(lit[i].astype(np.float64)) for i in range(3)],
        "pos": down(pos.astype(np.float64)),
    }


def write_usd(path, *, sphere_local):
    import qcusd  # noqa: F401
    from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade, Vt
    from qcusd import schema as qc
    from qcusd.usdgeom import new_shot_stage

    def gf_matrix(m):
        return Gf.Matrix4d(np.asarray(m, dtype=float).T.tolist())

    def c3(c):
        return Gf.Vec3f(*[float(v) for v in c])

    stage, world = new_shot_stage(path, "three_lights: a cylinder on a grey floor under a bluish spot and "
                                        "reddish/greenish point lights; a CG sphere to insert. Generated by "
                                        "make_shot.py (CC0).", fps=24)
    layer = stage.GetRootLayer()

    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(FOCAL_LENGTH)
    cam.CreateHorizontalApertureAttr(H_APERTURE)
    cam.CreateVerticalApertureAttr(V_APERTURE)
    cam.CreateClippingRangeAttr(Gf.Vec2f(CLIP_NEAR, CLIP_FAR))
    cam.AddTransformOp().Set(gf_matrix(usd_camera_matrix()))

    plate = qc.Plate.Define(stage, "/World/Plate")
    plate.CreateFileAttr(Sdf.AssetPath("./" + OUT["plate"]))
    plate.CreateColorSpaceAttr(qc.COLOR_SPACE_LINEAR)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])
    for scope in ("/World/Lights", "/World/ShadowModels", "/World/Proxies", "/World/Looks", "/Render",
                  "/Render/Products", "/Render/Vars"):
        UsdGeom.Scope.Define(stage, scope)

    def frame_along(axis, pos):
        z = -unit(axis)  # UsdLux: the light shines along its local −Z
        x = unit(np.cross([0.0, 1.0, 0.0], z))
        return affine(np.stack([x, np.cross(z, x), z], 1), pos)

    lights = []
    for i, (pos, col) in enumerate(((L0_POS, L0_COLOR), (L1_POS, L1_COLOR), (L2_POS, L2_COLOR))):
        lt = UsdLux.SphereLight.Define(stage, f"/World/Lights/L{i}")
        if i == 0:
            lt.AddTransformOp().Set(gf_matrix(frame_along(L0_AXIS, pos)))
            lt.CreateTreatAsPointAttr(True)
            lt.CreateRadiusAttr(0.0)
            shaping = UsdLux.ShapingAPI.Apply(lt.GetPrim())
            shaping.CreateShapingConeAngleAttr(float(L0_CUTOFF))
            shaping.CreateShapingConeSoftnessAttr(float(CONE_TRANSITION / L0_CUTOFF))
        else:
            lt.AddTransformOp().Set(gf_matrix(affine(np.eye(3), pos)))
            lt.CreateRadiusAttr(LIGHT_RADIUS)
        lt.CreateColorAttr(c3(col))
        api = qc.LightAPI.Apply(lt.GetPrim())
        api.CreateIndexAttr(i)
        api.CreateShadowMaskAttr(Sdf.AssetPath("./" + OUT[f"L{i}"]))
        lights.append(lt.GetPath())
    sky = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    sky.CreateColorAttr(c3(SKY_COLOR))
    qc.LightAPI.Apply(sky.GetPrim()).CreateGroundNormalAttr(Gf.Vec3f(0.0, 1.0, 0.0))

    sm = qc.ShadowModel.Define(stage, "/World/ShadowModels/Ground")
    sm.CreateLightsRel().SetTargets(lights)
    sm.CreateKernelAttr(KERNEL)
    sm.CreateRegionAttr(Sdf.AssetPath("./" + OUT["ground_mask"]))

    ground = UsdGeom.Plane.Define(stage, "/World/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.y)
    ground.CreateWidthAttr(30.0)
    ground.CreateLengthAttr(30.0)
    cyl = UsdGeom.Cylinder.Define(stage, "/World/Proxies/Cylinder")
    cyl.CreateAxisAttr(UsdGeom.Tokens.y)
    cyl.CreateRadiusAttr(CYL_RADIUS)
    cyl.CreateHeightAttr(CYL_HEIGHT)
    cyl.AddTranslateOp().Set(Gf.Vec3d(0.0, CYL_HEIGHT / 2.0, 0.0))
    for prim, mask, layer_id, receives in ((ground, None, 0, [qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]),
                                           (cyl, OUT["cyl_mask"], 1, [])):
        UsdGeom.Imageable(prim).CreatePurposeAttr(UsdGeom.Tokens.guide)
        p = qc.ProxyAPI.Apply(prim.GetPrim())
        if mask:
            p.CreateMaskAttr(Sdf.AssetPath("./" + mask))
        p.CreateLayerAttr(layer_id)
        p.CreateReceivesAttr(Vt.TokenArray(receives))
        if receives:
            p.CreateShadowModelRel().SetTargets([sm.GetPath()])

    obj = UsdGeom.Xform.Define(stage, "/World/Sphere")
    obj.AddTranslateOp().Set(Gf.Vec3d(*map(float, SPHERE_CENTER)))
    qc.InsertAPI.Apply(obj.GetPrim()).CreateCastsShadowsAttr(True)
    pts, nrm, tris = sphere_local
    mesh = UsdGeom.Mesh.Define(stage, "/World/Sphere/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tris.ravel().astype(np.int32)))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(nrm.astype(np.float32)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(Vt.Vec3fArray([c3(pts.min(axis=0)), c3(pts.max(axis=0))]))
    mesh.CreateDisplayColorAttr(Vt.Vec3fArray([c3(srgb_encode(SPHERE_ALBEDO))]))

    mat = UsdShade.Material.Define(stage, "/World/Looks/SphereWhite")
    bm = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    bm.CreateModelAttr(qc.MODEL_SHADOW_MODEL if hasattr(qc, "MODEL_SHADOW_MODEL") else "shadowModel")
    bm.CreateShadowModelRel().SetTargets([sm.GetPath()])
    bm.CreateTintAttr(c3([1.0, 1.0, 1.0]))  # set from the sampled C_111 below
    bm.CreateAmbientRangeAttr(Gf.Vec2f(*AMBIENT_RANGE))
    mat.GetPrim().SetCustomDataByKey("qcusd:albedo", c3(SPHERE_ALBEDO))
    mat.GetPrim().SetCustomDataByKey("qcusd:groundAlbedo", c3(GROUND_ALBEDO))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)

    rs = author_render_settings(stage, cam, WIDTH, HEIGHT, "three_lights")
    # the contact shadow's extent (the artist's choice; unset = the sphere's diameter, 0.34 m):
    # the sky is a small part of the floor's light, so the book's pyramid F′A + C′_A(1 − A),
    # which darkens all of the light toward C_A, is kept to the contact region
    rs.CreateAoRadiusAttr(AO_RADIUS)
    stage.SetMetadata("customLayerData", {"qcusd:generator": "shots/three_lights/make_shot.py"})
    layer.Save()


def set_material(path, plate8, buf):
    """The sphere's M (Ch. 12.3 "decide a material property M"): the multiplication method —
    the fully lit floor colour C_111 (decoded: the shot composites in linear light) times the
    albedo ratio; and the illumination range (0, cos θ1) with cos θ1 the smallest n_G·n_L of the
    three lights at the C_111 sample, so that every t_i = 1 there (Table 9.1 practice)."""
    import qcusd  # noqa: F401
    from pxr import Gf, Usd
    from qcusd import schema as qc

    stage = Usd.Stage.Open(path)
    sm = qc.ShadowModel(stage.GetPrimAtPath("/World/ShadowModels/Ground"))
    colors = np.asarray(sm.GetColorsAttr().Get(), np.float64)
    pixels = np.asarray(sm.GetPixelsAttr().Get(), np.int64)
    c111 = srgb_decode(colors[7])
    tint = c111 * SPHERE_ALBEDO / GROUND_ALBEDO
    x, y = pixels[7]
    p = buf["pos"][y, x]
    cos = [float(unit(L - p)[1]) for L in (L0_POS, L1_POS, L2_POS)]
    bm = qc.BarycentricMaterialAPI(stage.GetPrimAtPath("/World/Looks/SphereWhite"))
    bm.CreateTintAttr().Set(Gf.Vec3f(*map(float, tint)))
    bm.CreateIlluminationRangeAttr().Set(Gf.Vec2f(0.0, float(np.min(cos))))
    bm.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)  # Ch. 5: brighter than the sample facing a light
    stage.GetRootLayer().Save()
    return {"tint_linear": tint.tolist(), "cos_theta1": cos, "c111_pixel": [int(x), int(y)]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spp", type=int, default=SPP)
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args(argv)
    t0 = time.time()
    out = lambda key: os.path.join(args.out, OUT[key])  # noqa: E731
    os.makedirs(args.out, exist_ok=True)

    from qcusd.backend import mitsuba

    mi = mitsuba()
    pts, nrm, tris = sphere_mesh()
    sphere = mitsuba_mesh(mi, "sphere", pts + SPHERE_CENTER, nrm, tris, SPHERE_ALBEDO)
    scene_plate = mi.load_dict(scene_dict(mi, with_sphere=False, spp=args.spp))
    scene_truth = mi.load_dict(scene_dict(mi, with_sphere=True, spp=args.spp, sphere=sphere))
    t = time.time()
    write_png(out("plate"), encode8(np.asarray(mi.render(scene_plate, seed=SEED, spp=args.spp))[..., :3]))
    write_png(out("truth"), encode8(np.asarray(mi.render(scene_truth, seed=SEED, spp=args.spp))[..., :3]))
    print(f"plate + truth {time.time() - t:.1f}s")
    t = time.time()
    scene_vis = mi.load_dict(scene_dict(mi, with_sphere=False, with_lights=False, spp=1))
    buf = geometry_buffers(mi, scene_plate, scene_truth, scene_vis)
    write_png(out("ground_mask"), mask8(buf["cov_ground"]))
    write_png(out("cyl_mask"), mask8(buf["cov_cyl"]))
    write_png(out("object_mask"), mask8(buf["cov_sphere_truth"]))
    for i in range(3):
        write_png(out(f"L{i}"), mask16(buf["lit"][i]))
    print(f"masks {time.time() - t:.1f}s")

    write_usd(out("usd"), sphere_local=(pts, nrm, tris))
    # the 8 colours: sampled from the plate by the authoring tool, as a user would
    from qcusd.cli import main as qcusd_main

    # near the CG object's foot: the 2^n colours from one local neighbourhood (Ch. 12.1)
    foot = np.array([SPHERE_CENTER[0], 0.0, SPHERE_CENTER[2]])
    d = np.linalg.norm(buf["pos"] - foot, axis=-1) + 1e3 * (buf["cov_ground"] < 1)
    fy, fx = np.unravel_index(int(np.argmin(d)), d.shape)
    rc = qcusd_main(["sample", out("usd"), "--model", "/World/ShadowModels/Ground", "--near", f"{fx},{fy}"])
    if rc == 2:
        sys.exit("qcusd sample failed")
    material = set_material(out("usd"), None, buf)
    report = {"spp": args.spp, "camera_eye": CAM_EYE.round(5).tolist(), "L0_cutoff_deg": L0_CUTOFF,
              "L0_beam_deg": L0_BEAM, "material": material, "qcusd_sample_exit": rc}
    with open(out("samples"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    print(json.dumps(report, indent=2))
    print(f"wall time {time.time() - t0:.1f}s")


if __name__ == "__main__":
    main()
