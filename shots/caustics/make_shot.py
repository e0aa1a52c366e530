#!/usr/bin/env python
"""Build the example shot ``caustics`` (Ch. 17) with its ground truth.

A glass ball (dielectric, IOR 1.5) on a diffuse floor under a low sun focuses a bright caustic
inside its own shadow. The CG object is a diffuse box standing between the sun and the ball:
its shadow covers the ball, the ball's shadow and the caustic, so in the truth the caustic is
gone. Rendered with Mitsuba 3:

* ground and box (diffuse surfaces): the particle tracer ``ptracer`` (light paths from the
  sun and sky, connected to the camera — caustics through the glass come out clean);
* the glass pixels themselves (a specular surface seen directly, which light tracing cannot
  render): the path tracer ``path``, blended in by the ball's analytic anti-aliased coverage.

Images written here: ``plate.png`` (glass, no box), ``plate_caustic_free.png`` (the ball
replaced by a black diffuse ball — an ordinary shadow, no caustic — on the ground; the glass
pixels kept from the plate: what a painter would produce), ``truth.png`` (glass + box),
``truth_object_mask.png`` (the box's coverage), ``sun_shadow_mask.png`` (the *caustic-free*
plate's lit state for the sun: 0 in the ball's shadow, Ch. 17 / qcusd.composite.caustics),
``ground_mask.png`` and ``shot.usda``. Control colours are 5×5 means sampled from the
caustic-free plate; the box material is the ground's by the multiplication method (Ch. 9.3,
qcusd.materials).

    python shots/caustics/make_shot.py              # the committed files (~2-3 min, 2 cores)
    python shots/caustics/make_shot.py --spp 256    # quick look
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

WIDTH, HEIGHT = 320, 240
SUPERSAMPLE = 4
SPP_PT = 4096               # particle-tracer samples per pixel (light paths = SPP_PT · W · H)
SPP_PATH = 256              # path tracer, glass pixels only
MAX_DEPTH = 8
SEED = 3
KERNEL = 5

FOV_X = 42.0
CAM_EYE = np.array([0.3, 3.1, 2.9])
CAM_TARGET = np.array([-0.4, 0.0, 0.05])
CLIP_NEAR, CLIP_FAR = 0.05, 100.0

SUN_ELEVATION = 30.0
SUN_DIR = np.array([math.cos(math.radians(SUN_ELEVATION)), math.sin(math.radians(SUN_ELEVATION)), 0.0])
SUN_IRRADIANCE = np.array([3.2, 3.0, 2.7])
SKY_RADIANCE = np.array([0.16, 0.21, 0.32])
GROUND_HALF = 3.0           # the floor: a 6 m square (small, so few light paths miss the view)
GROUND_ALBEDO = np.array([0.55, 0.5, 0.44])

BALL_CENTER = np.array([0.0, 0.3, 0.0])
BALL_RADIUS = 0.3
BALL_IOR = 1.5

BOX_SIZE = np.array([0.2, 0.9, 1.0])          # x (toward the sun), y, z
BOX_CENTER = np.array([0.47, 0.45, 0.0])
BOX_ALBEDO = np.array([0.6, 0.25, 0.12])

OUT = {"plate": "plate.png", "free": "plate_caustic_free.png", "truth": "truth.png",
       "object_mask": "truth_object_mask.png", "sun_mask": "sun_shadow_mask.png",
       "ground_mask": "ground_mask.png", "usd": "shot.usda", "samples": "samples.json"}


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def camera_frame():
    forward = unit(CAM_TARGET - CAM_EYE)
    right = unit(np.cross(forward, [0.0, 1.0, 0.0]))
    return right, np.cross(right, forward), forward


def usd_camera_matrix():
    right, up, forward = camera_frame()
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -forward, CAM_EYE
    return m


def srgb_encode(x):
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def encode8(linear):
    return np.clip(np.round(srgb_encode(linear) * 255.0), 0, 255).astype(np.uint8)


def write_png(path, pixels):
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    fmt = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16}[pixels.dtype]
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    out = oiio.ImageOutput.create(path)
    out.open(path, spec)
    out.write_image(pixels)
    out.close()


# --- analytic geometry (masks) ------------------------------------------------------------

def primary_rays(ss=SUPERSAMPLE):
    right, up, forward = camera_frame()
    tan_half = math.tan(math.radians(FOV_X) / 2)
    ys, xs = np.mgrid[0:HEIGHT * ss, 0:WIDTH * ss]
    u = ((xs + 0.5) / (WIDTH * ss)) * 2 - 1
    v = 1 - ((ys + 0.5) / (HEIGHT * ss)) * 2
    d = forward + u[..., None] * tan_half * right + v[..., None] * tan_half * (HEIGHT / WIDTH) * up
    return unit(d)


def hit_sphere(o, d, c, r):
    oc = o - c
    b = np.sum(oc * d, -1)
    q = np.sum(oc * oc, -1) - r * r
    disc = b * b - q
    t = -b - np.sqrt(np.maximum(disc, 0))
    return np.where((disc > 0) & (t > 1e-6), t, np.inf)


def hit_box(o, d, center, size):
    lo, hi = center - size / 2, center + size / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    tmin = np.nanmax(np.minimum(t1, t2), -1)
    tmax = np.nanmin(np.maximum(t1, t2), -1)
    return np.where((tmax >= tmin) & (tmin > 1e-6), tmin, np.inf)


def down(a, ss=SUPERSAMPLE):
    return a.reshape(HEIGHT, ss, WIDTH, ss).mean(axis=(1, 3))


def masks():
    d = primary_rays()
    o = np.broadcast_to(CAM_EYE, d.shape)
    t_ball = hit_sphere(o, d, BALL_CENTER, BALL_RADIUS)
    t_box = hit_box(o, d, BOX_CENTER, BOX_SIZE)
    with np.errstate(divide="ignore"):
        t_ground = np.where(d[..., 1] < 0, -o[..., 1] / d[..., 1], np.inf)
    ground_p = o + t_ground[..., None] * d
    on_floor = (np.abs(ground_p[..., 0]) < GROUND_HALF) & (np.abs(ground_p[..., 2]) < GROUND_HALF)
    t_ground = np.where(on_floor, t_ground, np.inf)
    first = np.argmin(np.stack([t_ground, t_ball, t_box]), axis=0)
    hit_any = np.isfinite(np.minimum(np.minimum(t_ground, t_ball), t_box))
    ground = hit_any & (first == 0)
    ball_plate = np.isfinite(t_ball) & (t_ball < t_ground)
    box = hit_any & (first == 2)
    # the caustic-free plate's sun visibility on the ground: blocked by the (opaque) ball
    sun_o = ground_p + 1e-4 * np.array([0, 1, 0])
    lit = ~np.isfinite(hit_sphere(sun_o, np.broadcast_to(SUN_DIR, d.shape), BALL_CENTER, BALL_RADIUS))
    ground_plate = np.isfinite(t_ground) & ~ball_plate
    sun_mask = np.where(ground_plate, lit, True)  # the glass itself counts as lit
    return {"ball": down(ball_plate.astype(float)), "box": down(box.astype(float)),
            "ground": down(ground_plate.astype(float)), "sun": down(sun_mask.astype(float)),
            "ground_truth": down(ground.astype(float))}


# --- Mitsuba ------------------------------------------------------------------------------

def scene(mi, integrator, spp, *, ball="glass", box=False):
    d = {
        "type": "scene",
        "integrator": integrator,
        "sensor": {"type": "perspective", "fov": FOV_X, "fov_axis": "x",
                   "near_clip": CLIP_NEAR, "far_clip": CLIP_FAR,
                   "to_world": mi.ScalarTransform4f().look_at(origin=CAM_EYE.tolist(), target=CAM_TARGET.tolist(),
                                                              up=[0.0, 1.0, 0.0]),
                   "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT, "rfilter": {"type": "box"},
                            "pixel_format": "rgb"},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "ground": {"type": "rectangle",
                   "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90).scale(GROUND_HALF),
                   "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": GROUND_ALBEDO.tolist()}}},
        "sun": {"type": "directional", "direction": (-SUN_DIR).tolist(),
                "irradiance": {"type": "rgb", "value": SUN_IRRADIANCE.tolist()}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": SKY_RADIANCE.tolist()}},
    }
    # Every scene gets the same bounds (a speck above the far corner, seen by no light path of
    # note): the sun and sky emit particles from the scene's bounding sphere, so equal bounds
    # and seeds give plate and truth the same light paths (correlated noise) except where the
    # box is.
    d["bounds"] = {"type": "sphere", "center": [-GROUND_HALF + 0.01, 1.5, -GROUND_HALF + 0.01], "radius": 0.001,
                   "bsdf": {"type": "null"}}
    bsdf = ({"type": "dielectric", "int_ior": BALL_IOR} if ball == "glass" else
            {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}})
    d["ball"] = {"type": "sphere", "center": BALL_CENTER.tolist(), "radius": BALL_RADIUS, "bsdf": bsdf}
    if box:
        m = np.eye(4)
        m[:3, :3] = np.diag(BOX_SIZE / 2)
        m[:3, 3] = BOX_CENTER
        d["box"] = {"type": "cube", "to_world": mi.ScalarTransform4f(m.tolist()),
                    "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": BOX_ALBEDO.tolist()}}}
    return mi.load_dict(d)


def render(mi, integrator, spp, **kw):
    sc = scene(mi, integrator, spp, **kw)
    # split the particle budget into passes of ≤ 512 spp (memory), averaged
    passes = max(1, spp // 512)
    acc = 0.0
    for k in range(passes):
        acc = acc + np.asarray(mi.render(sc, seed=SEED + 1000 * k, spp=spp // passes), np.float64)[..., :3]
    return acc / passes


def kernel_mean(img, xy):
    from qcusd.materials import kernel_mean as km

    return km(img, xy[0], xy[1], KERNEL)


def find_pixel(mask, score):
    """The pixel of ``mask`` (5×5 all true) with the largest score."""
    from numpy.lib.stride_tricks import sliding_window_view

    r = KERNEL // 2
    full = np.zeros_like(mask)
    full[r:-r, r:-r] = sliding_window_view(mask, (KERNEL, KERNEL)).all(axis=(2, 3))
    s = np.where(full, score, -np.inf)
    y, x = np.unravel_index(np.argmax(s), s.shape)
    return int(x), int(y)


def ground_points():
    d = primary_rays(1)
    t = -CAM_EYE[1] / d[..., 1]
    return CAM_EYE + t[..., None] * d


def write_usd(path, *, colors, picks, material):
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

    import qcusd  # noqa: F401
    from qcusd import schema as qc

    def gfm(m):
        return Gf.Matrix4d(np.asarray(m, float).T.tolist())

    def c3(c):
        return Gf.Vec3f(*[float(v) for v in c])

    tmp = path + ".tmp.usda"
    if os.path.exists(tmp):
        os.remove(tmp)
    stage = Usd.Stage.CreateNew(tmp)
    stage.GetRootLayer().documentation = ("caustics: a glass ball's caustic on a floor in low sun; a CG box "
                                          "whose shadow removes it (Ch. 17). Generated by make_shot.py (CC0).")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    ha = 36.0
    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(float(ha / 2 / math.tan(math.radians(FOV_X) / 2)))
    cam.CreateHorizontalApertureAttr(ha)
    cam.CreateVerticalApertureAttr(ha * HEIGHT / WIDTH)
    cam.CreateClippingRangeAttr(Gf.Vec2f(CLIP_NEAR, CLIP_FAR))
    cam.AddTransformOp().Set(gfm(usd_camera_matrix()))

    for scope in ("/World/Lights", "/World/ShadowModels", "/World/Proxies", "/World/Looks", "/Render"):
        UsdGeom.Scope.Define(stage, scope)
    sun = UsdLux.DistantLight.Define(stage, "/World/Lights/Sun")
    z = SUN_DIR
    x = unit(np.cross([0.0, 1.0, 0.0], z))
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, :3] = np.stack([x, y, z], 1)
    sun.AddTransformOp().Set(gfm(m))
    sun.CreateAngleAttr(0.53)
    sun_qc = qc.LightAPI.Apply(sun.GetPrim())
    sun_qc.CreateIndexAttr(0)
    sun_qc.CreateShadowMaskAttr(Sdf.AssetPath("./" + OUT["sun_mask"]))
    sky = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    qc.LightAPI.Apply(sky.GetPrim()).CreateGroundNormalAttr(Gf.Vec3f(0, 1, 0))

    plate = qc.Plate.Define(stage, "/World/Plate")
    plate.CreateFileAttr(Sdf.AssetPath("./" + OUT["plate"]))
    plate.CreateCausticFreeFileAttr(Sdf.AssetPath("./" + OUT["free"]))
    plate.CreateCausticLightRel().SetTargets([sun.GetPath()])
    plate.CreateColorSpaceAttr(qc.COLOR_SPACE_LINEAR)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])

    sm = qc.ShadowModel.Define(stage, "/World/ShadowModels/Ground")
    sm.CreateLightsRel().SetTargets([sun.GetPath()])
    sm.CreateColorsAttr(Vt.Vec3fArray([c3(colors["ground_shadow"]), c3(colors["ground_lit"])]))
    sm.CreatePixelsAttr(Vt.Vec2iArray([Gf.Vec2i(*picks["ground_shadow"]), Gf.Vec2i(*picks["ground_lit"])]))
    sm.CreateKernelAttr(KERNEL)
    sm.CreateAmbientColorAttr(c3(colors["ground_contact"]))
    sm.CreateAmbientPixelAttr(Gf.Vec2i(*picks["ground_contact"]))

    ground = UsdGeom.Plane.Define(stage, "/World/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.y)
    ground.CreateWidthAttr(2 * GROUND_HALF)
    ground.CreateLengthAttr(2 * GROUND_HALF)
    UsdGeom.Imageable(ground).CreatePurposeAttr(UsdGeom.Tokens.guide)
    gp = qc.ProxyAPI.Apply(ground.GetPrim())
    gp.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
    gp.CreateShadowModelRel().SetTargets([sm.GetPath()])

    # the CG box: 24 vertices (flat faces keep flat normals)
    obj = UsdGeom.Xform.Define(stage, "/World/Box")
    qc.InsertAPI.Apply(obj.GetPrim()).CreateCastsShadowsAttr(True)
    pts, nrm, tris = [], [], []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sgn
            a1, a2 = [k for k in range(3) if k != axis]
            base = len(pts)
            for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = n.copy()
                p[a1], p[a2] = s1, s2
                pts.append(BOX_CENTER + p * BOX_SIZE / 2)
                nrm.append(n)
            quad = [base, base + 1, base + 2, base + 3]
            e1 = pts[base + 1] - pts[base]
            e2 = pts[base + 2] - pts[base]
            if np.dot(np.cross(e1, e2), n) < 0:
                quad = quad[::-1]
            tris += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    pts, nrm, tris = np.array(pts, np.float32), np.array(nrm, np.float32), np.array(tris, np.int32)
    mesh = UsdGeom.Mesh.Define(stage, "/World/Box/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tris.ravel()))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(nrm))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, pts.min(0))), Gf.Vec3f(*map(float, pts.max(0)))]))

    mat = UsdShade.Material.Define(stage, "/World/Looks/BoxDiffuse")
    bm = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    bm.CreateModelAttr(qc.MODEL_DIFFUSE)
    for key in ("c00", "c01", "c10", "c11"):
        getattr(bm, f"Create{key.capitalize()}Attr")(c3(material[key]))
    bm.CreateIlluminationRangeAttr(Gf.Vec2f(0.0, float(SUN_DIR[1])))  # t = 1 at the lit floor's cos θ
    bm.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)  # Ch. 5: brighter than the sample facing the sun
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)

    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.CreateCameraRel().SetTargets([cam.GetPath()])
    settings.CreateResolutionAttr(Gf.Vec2i(WIDTH, HEIGHT))
    rs = qc.RenderSettingsAPI.Apply(settings.GetPrim())
    rs.CreateShadowSamplesAttr(256)
    rs.CreateAoSamplesAttr(64)
    stage.GetRootLayer().Save()
    del stage
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spp", type=int, default=SPP_PT, help=f"particle-tracer spp (default {SPP_PT})")
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args(argv)
    out = lambda k: os.path.join(args.out, OUT[k])
    os.makedirs(args.out, exist_ok=True)
    from qcusd.backend import mitsuba
    from qcusd.colour import linear_to_srgb, srgb_to_linear  # OCIO's sRGB curves
    from qcusd.materials import DiffuseModel, multiply_material

    mi = mitsuba()
    t0 = time.time()
    mk = masks()
    pt = {"type": "ptracer", "max_depth": MAX_DEPTH, "hide_emitters": True}
    path = {"type": "path", "max_depth": MAX_DEPTH}
    plate_pt = render(mi, pt, args.spp, ball="glass")
    plate_path = render(mi, path, SPP_PATH, ball="glass")
    free_pt = render(mi, pt, args.spp, ball="black")
    truth_pt = render(mi, pt, args.spp, ball="glass", box=True)
    truth_path = render(mi, path, SPP_PATH, ball="glass", box=True)
    print(f"renders {time.time() - t0:.1f}s")
    ball = mk["ball"][..., None]
    plate = plate_pt * (1 - ball) + plate_path * ball
    free = free_pt * (1 - ball) + plate_path * ball
    truth = truth_pt * (1 - ball) + truth_path * ball
    write_png(out("plate"), encode8(plate))
    write_png(out("free"), encode8(free))
    write_png(out("truth"), encode8(truth))
    write_png(out("object_mask"), np.round(np.clip(mk["box"], 0, 1) * 255).astype(np.uint8))
    write_png(out("sun_mask"), np.round(np.clip(mk["sun"], 0, 1) * 65535).astype(np.uint16))
    write_png(out("ground_mask"), np.round(np.clip(mk["ground"], 0, 1) * 255).astype(np.uint8))

    # control colours from the caustic-free plate (8-bit, as a user would sample them)
    free8 = encode8(free).astype(np.float64) / 255.0
    gp = ground_points()
    ground = mk["ground"] > 0.999
    r_ball = np.linalg.norm(gp[..., [0, 2]] - BALL_CENTER[[0, 2]], axis=-1)
    shadow = ground & (mk["sun"] < 0.001)
    lit = ground & (mk["sun"] > 0.999)
    picks = {
        "ground_lit": find_pixel(lit, -np.abs(r_ball - 1.2) - np.abs(gp[..., 2] - 0.9)),
        # the ball's shadow, far from the contact point
        "ground_shadow": find_pixel(shadow, r_ball),
        # next to the contact point, on the shadow side (ambient-occluded)
        "ground_contact": find_pixel(shadow, -r_ball),
    }
    colors = {k: kernel_mean(free8, xy) for k, xy in picks.items()}
    lin = {k: srgb_to_linear(np.asarray(c, np.float64)) for k, c in colors.items()}
    model = DiffuseModel.from_samples(lin["ground_lit"], lin["ground_shadow"], lin["ground_contact"])
    newm = multiply_material(model, BOX_ALBEDO / GROUND_ALBEDO)
    material = {k: np.asarray(linear_to_srgb(v), np.float64) for k, v in newm.corners().items()}
    write_usd(out("usd"), colors=colors, picks=picks, material=material)
    with open(out("samples"), "w") as f:
        json.dump({"picks": picks, "colors": {k: list(map(float, v)) for k, v in colors.items()},
                   "material": {k: list(map(float, v)) for k, v in material.items()},
                   "spp_ptracer": args.spp, "spp_path": SPP_PATH}, f, indent=2)
    print(json.dumps({"picks": picks}), f"total {time.time() - t0:.1f}s")


if __name__ == "__main__":
    main()
