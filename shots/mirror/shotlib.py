"""Shared builder of the synthetic truth shots shots/mirror, shots/glass, shots/bleed_wall and
shots/ground_bounce.

A shot is a Mitsuba 3 scene of "real" shapes (ground, a caster of a sun shadow, mirrors,
glass, walls) under a small sun and a constant sky, path-traced twice with the same seed —
without (``plate.png``) and with (``truth.png``) the CG object, a torus unless the shot gives
its own mesh (``ShotConfig.object_mesh``). From the scene itself the builder derives what a
user would otherwise paint: anti-aliased coverage masks (4 × 4 sub-pixel centres), the sun's
shadow mask of the plate on the shapes ``ShotConfig.sun_mask_codes`` (the ground unless the
shot says otherwise; transparent shapes do not block it), the control colours of Ch. 9.1 / 12
(5 × 5 averages of the plate at chosen pixels) and the object's diffuse material by the
multiplication method (Ch. 9.3) — and writes ``shot.usda`` through :mod:`qcusd.schema`. Small
helpers (sRGB, PNG I/O, 5 × 5 windows, the torus mesh, Mitsuba meshes) are reused from
``shots/sunlit_box/make_shot.py`` through importlib.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

_SB_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "sunlit_box", "make_shot.py")


def sunlit_box():
    """The sunlit_box generator as a module (its helpers, not its scene)."""
    spec = importlib.util.spec_from_file_location("qcusd_shot_sunlit_box", _SB_PATH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["qcusd_shot_sunlit_box"] = mod
    spec.loader.exec_module(mod)
    return mod


SB = sunlit_box()
unit, direction, rot_x, rot_y, affine = SB.unit, SB.direction, SB.rot_x, SB.rot_y, SB.affine
srgb_encode, srgb_decode = SB.srgb_encode, SB.srgb_decode
write_png, read_png, encode8, mask8, mask16 = SB.write_png, SB.read_png, SB.encode8, SB.mask8, SB.mask16
window_all, window_mean, kernel_color = SB.window_all, SB.window_mean, SB.kernel_color
rgb_to_hsv, hsv_to_rgb, mi_matrix, mitsuba_mesh = SB.rgb_to_hsv, SB.hsv_to_rgb, SB.mi_matrix, SB.mitsuba_mesh
author_render_settings = SB.author_render_settings  # shots/shotio.py

FOCAL_LENGTH = 50.0
H_APERTURE = 36.0
KERNEL = 5
SUPERSAMPLE = 4
SUN_SAMPLES = 4          # 4 x 4 directions over the sun's disk for the sun mask
GROUND_ID = 1


@dataclass
class ShotConfig:
    name: str
    here: str
    width: int
    height: int
    eye: np.ndarray
    target: np.ndarray
    sun_elevation: float
    sun_azimuth: float
    sun_diameter: float
    sun_irradiance: float
    sun_color: np.ndarray
    sky_radiance: float
    sky_color: np.ndarray
    ground_albedo: np.ndarray
    real_shapes: dict            # Mitsuba dicts of the real scene (key -> dict), ground excluded
    shape_codes: dict            # key -> integer id for the masks (ground is 1)
    transparent: tuple = ()      # keys whose shadows the control-colour samples avoid
    object_albedo: np.ndarray = field(default_factory=lambda: np.array([0.6, 0.2, 0.1]))
    object_xform: np.ndarray = field(default_factory=lambda: np.eye(4))
    # more tori of the same CG object (world transforms), merged into its one mesh
    extra_object_xforms: tuple = ()
    spp: int = 256
    max_depth: int = 8
    seed: int = 11
    clip: tuple = (0.05, 1000.0)
    # the book's (−1, 1): a = the cosine-weighted share of the sky a face sees (the ground's light
    # is gathered as bounce light, qcusd.composite.bounce, rather than stood in for by a softer F)
    ambient_range: tuple = (-1.0, 1.0)
    illumination_low: float = 0.0   # cos θ0 of the sun's control function (Ch. 8.2)
    object_mesh: tuple | None = None   # local (points, normals, uvs or None, triangles); None: the torus
    object_name: str = "Torus"         # the CG object's prim /World/<name>, its look <name>Diffuse
    sun_mask_codes: tuple = (GROUND_ID,)  # shape codes whose plate pixels get sun-mask rays

    @property
    def fov_x(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * H_APERTURE / FOCAL_LENGTH))

    @property
    def sun_dir(self) -> np.ndarray:
        return direction(self.sun_elevation, self.sun_azimuth)


def camera_matrix(cfg: ShotConfig) -> np.ndarray:
    forward = unit(cfg.target - cfg.eye)
    right = unit(np.cross(forward, [0.0, 1.0, 0.0]))
    up = np.cross(right, forward)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -forward, cfg.eye
    return m


def torus_object(cfg: ShotConfig):
    pts, nrm, uv, tris = SB.torus_mesh() if cfg.object_mesh is None else cfg.object_mesh
    m = cfg.object_xform
    if cfg.extra_object_xforms:
        # each extra torus in the object's local frame: inv(object_xform) · its world transform
        inv = np.linalg.inv(m)
        parts = [(pts, nrm, uv, tris)]
        for x in cfg.extra_object_xforms:
            local = inv @ np.asarray(x, np.float64)
            p = pts @ local[:3, :3].T + local[:3, 3]
            nn = nrm @ np.linalg.inv(local[:3, :3])
            parts.append((p, nn / np.linalg.norm(nn, axis=1, keepdims=True), uv, tris))
        offsets = np.cumsum([0] + [len(q[0]) for q in parts[:-1]])
        pts = np.concatenate([q[0] for q in parts])
        nrm = np.concatenate([q[1] for q in parts])
        uv = np.concatenate([q[2] for q in parts])
        tris = np.concatenate([q[3] + o for q, o in zip(parts, offsets)])
    return (pts, nrm, uv, tris), pts @ m[:3, :3].T + m[:3, 3], nrm @ m[:3, :3].T


def scene_dict(mi, cfg: ShotConfig, *, with_object: bool, with_lights=True, spp=None, obj=None,
               exclude=()):
    gs = 30.0
    ground_to_world = affine(np.array([[gs, 0, 0], [0, 0, gs], [0, -gs, 0]]), [0, 0, 0])
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": cfg.max_depth},
        "sensor": {
            "type": "perspective", "fov": cfg.fov_x, "fov_axis": "x",
            "near_clip": cfg.clip[0], "far_clip": cfg.clip[1],
            "to_world": mi.ScalarTransform4f().look_at(origin=cfg.eye.tolist(), target=cfg.target.tolist(),
                                                       up=[0.0, 1.0, 0.0]),
            "film": {"type": "hdrfilm", "width": cfg.width, "height": cfg.height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp or cfg.spp},
        },
        "a_ground": {"type": "rectangle", "to_world": mi_matrix(mi, ground_to_world),
                     "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": cfg.ground_albedo.tolist()}}},
    }
    for k, v in cfg.real_shapes.items():
        if k not in exclude:
            d[k] = v
    if with_object:
        d["z_object"] = obj
    if with_lights:
        half = math.radians(cfg.sun_diameter / 2.0)
        radiance = cfg.sun_irradiance / (2.0 * math.pi * (1.0 - math.cos(half)))
        dist = 500.0
        d["sun"] = {"type": "sphere", "center": (cfg.sun_dir * dist).tolist(), "radius": dist * math.tan(half),
                    "emitter": {"type": "area", "radiance": {"type": "rgb", "value": (radiance * cfg.sun_color).tolist()}}}
        d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": (cfg.sky_radiance * cfg.sky_color).tolist()}}
    return d


def sun_directions(cfg: ShotConfig, seed=5):
    rng = np.random.default_rng(seed)
    n = SUN_SAMPLES
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    r = np.sqrt((i.ravel() + rng.random(n * n)) / n)
    phi = 2 * np.pi * (j.ravel() + rng.random(n * n)) / n
    theta = math.radians(cfg.sun_diameter / 2.0) * r
    s = cfg.sun_dir
    t1 = unit(np.cross(s, [0.0, 0.0, 1.0]))
    t2 = np.cross(s, t1)
    d = np.cos(theta)[:, None] * s + np.sin(theta)[:, None] * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def buffers(mi, cfg: ShotConfig, scene_plate, scene_truth, scene_vis, scene_vis_opaque=None):
    """Coverage per shape code (plate), the object's coverage (truth), the sun mask, positions."""
    import drjit as dr

    S, W, H = SUPERSAMPLE, cfg.width, cfg.height
    sensor = scene_plate.sensors()[0]
    codes = {"a_ground": GROUND_ID, **cfg.shape_codes, "z_object": 99}
    dirs = sun_directions(cfg)

    def ids_of(scene, si):
        ids = np.zeros(dr.width(si.t), np.int32)
        valid = np.asarray(si.is_valid(), bool)
        for shape in scene.shapes():
            c = codes.get(shape.id())
            if c is not None:
                ids[np.asarray(si.shape == mi.ShapePtr(shape), bool) & valid] = c
        return ids

    hs, ws = H * S, W * S
    ids_p = np.zeros((hs, ws), np.int32)
    ids_t = np.zeros((hs, ws), np.int32)
    vis = np.ones((hs, ws), np.float32)
    vis_o = np.ones((hs, ws), np.float32)
    pos = np.zeros((hs, ws, 3), np.float32)
    rows_per = 64
    for r0 in range(0, hs, rows_per):
        rows = np.arange(r0, min(hs, r0 + rows_per))
        yy, xx = np.meshgrid(rows, np.arange(ws), indexing="ij")
        p2 = mi.Point2f(((xx.ravel() + 0.5) / ws).astype(np.float32), ((yy.ravel() + 0.5) / hs).astype(np.float32))
        ray, _ = sensor.sample_ray(0.0, 0.5, p2, mi.Point2f(0.5, 0.5))
        si = scene_plate.ray_intersect(ray)
        ids = ids_of(scene_plate, si)
        ids_p[rows] = ids.reshape(len(rows), -1)
        ids_t[rows] = ids_of(scene_truth, scene_truth.ray_intersect(ray)).reshape(len(rows), -1)
        p = np.stack([np.asarray(c) for c in si.p], -1)
        pos[rows] = p.reshape(len(rows), -1, 3)
        surf = np.flatnonzero(np.isin(ids, cfg.sun_mask_codes))
        if len(surf):
            sub = dr.gather(type(si), si, mi.UInt32(surf.astype(np.uint32)))
            for scene, target in ((scene_vis, vis), (scene_vis_opaque or scene_vis, vis_o)):
                acc = np.zeros(len(surf), np.float32)
                for k in range(len(dirs)):
                    sray = sub.spawn_ray(mi.Vector3f(*[float(c) for c in dirs[k]]))
                    acc += 1.0 - np.asarray(scene.ray_test(sray), np.float32)
                v = np.ones(len(ids), np.float32)
                v[surf] = acc / len(dirs)
                target[rows] = v.reshape(len(rows), -1)

    def down(a):
        return a.reshape(H, S, W, S, *a.shape[2:]).mean(axis=(1, 3))

    out = {"sun": down(vis.astype(np.float64)), "sun_opaque": down(vis_o.astype(np.float64)), "pos": down(pos.astype(np.float64)),
           "object_truth": down((ids_t == 99).astype(np.float64))}
    for key, c in codes.items():
        if c != 99:
            out[key] = down((ids_p == c).astype(np.float64))
    return out


def choose_samples(cfg: ShotConfig, buf, plate8, near=None):
    """Ground lit (near the object), ground in a sun umbra, and the darkest umbra window (contact)."""
    H, W = cfg.height, cfg.width
    full = buf["a_ground"] > 0.999
    # samples only where transparent shapes play no part (their shadows hold caustics)
    lit = window_all(full & (buf["sun"] > 0.999))
    umbra = window_all(full & (buf["sun"] < 0.001) & (buf["sun_opaque"] < 0.001))
    far_obj = window_all(buf["object_truth"] == 0.0, 31)
    lum = window_mean(plate8[..., :3].astype(np.float64) / 255.0) @ np.array([0.2126, 0.7152, 0.0722])
    yy, xx = np.mgrid[0:H, 0:W]
    ys, xs = np.nonzero(buf["object_truth"] > 0.5)
    oy, ox = (ys.max(), xs.mean()) if len(ys) else (H / 2, W / 2)

    def pick(c, score, what):
        if not c.any():
            raise RuntimeError(f"{cfg.name}: no pixel qualifies for {what}")
        s = np.where(c, score, np.inf)
        y, x = np.unravel_index(np.argmin(s), s.shape)
        return int(x), int(y)

    picks = {
        "ground_lit": pick(lit & far_obj, np.hypot(xx - ox, yy - oy), "ground lit"),
        "ground_shadow": pick(umbra & far_obj & (lum < np.median(lum[umbra]) + 0.03) & (lum > np.percentile(lum[umbra], 60)),
                              -lum, "ground shadow"),
        "ground_contact": pick(umbra & far_obj, lum, "ground contact"),
    }
    colors = {k: kernel_color(plate8, v) for k, v in picks.items()}
    return picks, colors


def object_material(cfg: ShotConfig, colors):
    """Ch. 9.3 multiplication method (on decoded colours; stored re-encoded), as sunlit_box."""
    from qcusd.colour import linear_to_srgb, srgb_to_linear  # OCIO's sRGB curves

    cm = cfg.object_albedo / cfg.ground_albedo
    lit, shadow, contact = (srgb_to_linear(np.asarray(colors[k], np.float64))
                            for k in ("ground_lit", "ground_shadow", "ground_contact"))
    c11, c01 = lit * cm, shadow * cm
    _, _, v0 = rgb_to_hsv(contact)
    hm, sm, _ = rgb_to_hsv(contact * cm)
    c00 = hsv_to_rgb(hm, sm, v0)
    c10 = c11 - c01 + c00
    enc = lambda c: np.asarray(linear_to_srgb(c), np.float64)  # noqa: E731
    return {"C_m": cm, "c11": enc(c11), "c01": enc(c01), "c10": enc(c10), "c00": enc(c00)}


def write_usd(cfg: ShotConfig, path, *, picks, colors, material, torus_local, add_proxies, mirror_lights=False,
              spp=4):
    """shot.usda through qcusd.schema; ``add_proxies(stage, qc, helpers)`` authors the proxies."""
    import qcusd  # noqa: F401
    from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade, Vt
    from qcusd import schema as qc
    from qcusd.usdgeom import new_shot_stage

    gf = lambda m: Gf.Matrix4d(np.asarray(m, float).T.tolist())  # noqa: E731
    c3 = lambda c: Gf.Vec3f(*[float(v) for v in c])  # noqa: E731
    px = lambda xy: Gf.Vec2i(int(xy[0]), int(xy[1]))  # noqa: E731
    stage, world = new_shot_stage(path, f"{cfg.name}: generated by make_shot.py (CC0).", fps=24)
    layer = stage.GetRootLayer()
    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(FOCAL_LENGTH)
    cam.CreateHorizontalApertureAttr(H_APERTURE)
    cam.CreateVerticalApertureAttr(H_APERTURE * cfg.height / cfg.width)
    cam.CreateClippingRangeAttr(Gf.Vec2f(*cfg.clip))
    cam.AddTransformOp().Set(gf(camera_matrix(cfg)))
    plate = qc.Plate.Define(stage, "/World/Plate")
    plate.CreateFileAttr(Sdf.AssetPath("./plate.png"))
    plate.CreateColorSpaceAttr(qc.COLOR_SPACE_LINEAR)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])
    for scope in ("/World/Lights", "/World/ShadowModels", "/World/Proxies", "/World/Looks",
                  "/Render", "/Render/Products", "/Render/Vars"):
        UsdGeom.Scope.Define(stage, scope)
    sun = UsdLux.DistantLight.Define(stage, "/World/Lights/Sun")
    z = cfg.sun_dir
    x = unit(np.cross([0.0, 1.0, 0.0], z))
    sun.AddTransformOp().Set(gf(affine(np.stack([x, np.cross(z, x), z], 1), [0, 0, 0])))
    sun.CreateAngleAttr(cfg.sun_diameter)
    sun_qc = qc.LightAPI.Apply(sun.GetPrim())
    sun_qc.CreateIndexAttr(0)
    sun_qc.CreateShadowMaskAttr(Sdf.AssetPath("./sun_shadow_mask.png"))
    sky = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    qc.LightAPI.Apply(sky.GetPrim()).CreateGroundNormalAttr(Gf.Vec3f(0.0, 1.0, 0.0))
    sm = qc.ShadowModel.Define(stage, "/World/ShadowModels/Ground")
    sm.CreateLightsRel().SetTargets([sun.GetPath()])
    sm.CreateColorsAttr(Vt.Vec3fArray([c3(colors["ground_shadow"]), c3(colors["ground_lit"])]))
    sm.CreatePixelsAttr(Vt.Vec2iArray([px(picks["ground_shadow"]), px(picks["ground_lit"])]))
    sm.CreateKernelAttr(KERNEL)
    sm.CreateAmbientColorAttr(c3(colors["ground_contact"]))
    sm.CreateAmbientPixelAttr(px(picks["ground_contact"]))
    sm.CreateRegionAttr(Sdf.AssetPath("./ground_mask.png"))
    ground = UsdGeom.Plane.Define(stage, "/World/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.y)
    ground.CreateWidthAttr(40.0)
    ground.CreateLengthAttr(40.0)
    UsdGeom.Imageable(ground).CreatePurposeAttr(UsdGeom.Tokens.guide)
    gp = qc.ProxyAPI.Apply(ground.GetPrim())
    gp.CreateLayerAttr(0)
    gp.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
    gp.CreateShadowModelRel().SetTargets([sm.GetPath()])
    add_proxies(stage, qc, {"gf": gf, "c3": c3, "Sdf": Sdf, "UsdGeom": UsdGeom, "Vt": Vt, "Gf": Gf})

    obj = UsdGeom.Xform.Define(stage, f"/World/{cfg.object_name}")
    obj.AddTransformOp().Set(gf(cfg.object_xform))
    qc.InsertAPI.Apply(obj.GetPrim()).CreateCastsShadowsAttr(True)
    pts, nrm, uv, tris = torus_local
    mesh = UsdGeom.Mesh.Define(stage, f"/World/{cfg.object_name}/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tris.ravel().astype(np.int32)))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(nrm.astype(np.float32)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, pts.min(axis=0))), Gf.Vec3f(*map(float, pts.max(axis=0)))]))
    mat = UsdShade.Material.Define(stage, f"/World/Looks/{cfg.object_name}Diffuse")
    bm = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    bm.CreateModelAttr(qc.MODEL_DIFFUSE)
    for key in ("c00", "c01", "c10", "c11"):
        getattr(bm, f"Create{key.capitalize()}Attr")(c3(material[key]))
    # Ch. 9.1: t = 1 at the sampled region's orientation (the ground), cos θ1 = n_L·n_ground
    bm.CreateIlluminationRangeAttr(Gf.Vec2f(cfg.illumination_low, float(np.dot(cfg.sun_dir, [0.0, 1.0, 0.0]))))
    bm.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)  # Ch. 5: brighter than the sample facing the sun
    if cfg.ambient_range[1] < 0:
        # softer control functions that stand in for the sunlit ground's bounce light (glass):
        # gathering bounce light as well would count it twice
        bm.CreateBounceGainAttr(0.0)
    # the hemispherical light (Ch. 8.3)
    bm.CreateAmbientRangeAttr(Gf.Vec2f(*cfg.ambient_range))
    mat.GetPrim().SetCustomDataByKey("qcusd:albedo", c3(cfg.object_albedo))
    mat.GetPrim().SetCustomDataByKey("qcusd:Cm", c3(material["C_m"]))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)

    rs = author_render_settings(stage, cam, cfg.width, cfg.height, cfg.name)
    rs.CreateMirrorLightsAttr(bool(mirror_lights))
    layer.Save()


def build(cfg: ShotConfig, add_proxies, write_masks, *, spp=None, out=None, mirror_lights=False):
    """Render plate and truth, derive masks/colours/material, write everything into ``out``."""
    t0 = time.time()
    out = out or cfg.here
    os.makedirs(out, exist_ok=True)
    from qcusd.backend import mitsuba

    mi = mitsuba()
    spp = spp or cfg.spp
    torus_local, pts_w, nrm_w = torus_object(cfg)
    obj = mitsuba_mesh(mi, "z_object", pts_w, nrm_w, torus_local[3], cfg.object_albedo)
    scene_plate = mi.load_dict(scene_dict(mi, cfg, with_object=False, spp=spp))
    scene_truth = mi.load_dict(scene_dict(mi, cfg, with_object=True, spp=spp, obj=obj))
    t = time.time()
    plate = np.asarray(mi.render(scene_plate, seed=cfg.seed, spp=spp), np.float64)[..., :3]
    write_png(os.path.join(out, "plate.png"), encode8(plate))
    truth = np.asarray(mi.render(scene_truth, seed=cfg.seed, spp=spp), np.float64)[..., :3]
    write_png(os.path.join(out, "truth.png"), encode8(truth))
    print(f"{cfg.name}: plate + truth {time.time() - t:.1f}s at {spp} spp")
    # the plate's sun mask: every real shape blocks the sun (a path tracer's glass shadow is dark
    # but for caustics); the control colours avoid the transparent shapes' shadows
    scene_vis = mi.load_dict(scene_dict(mi, cfg, with_object=False, with_lights=False, spp=1))
    scene_vis_o = mi.load_dict(scene_dict(mi, cfg, with_object=False, with_lights=False, spp=1, exclude=cfg.transparent))
    buf = buffers(mi, cfg, scene_plate, scene_truth, scene_vis, scene_vis_o)
    write_png(os.path.join(out, "ground_mask.png"), mask8(buf["a_ground"]))
    write_png(os.path.join(out, "truth_object_mask.png"), mask8(buf["object_truth"]))
    write_png(os.path.join(out, "sun_shadow_mask.png"), mask16(buf["sun"]))
    write_masks(buf, out)
    plate8 = read_png(os.path.join(out, "plate.png"))
    picks, colors = choose_samples(cfg, buf, plate8)
    material = object_material(cfg, colors)
    write_usd(cfg, os.path.join(out, "shot.usda"), picks=picks, colors=colors, material=material,
              torus_local=torus_local, add_proxies=add_proxies, mirror_lights=mirror_lights)
    report = {"pixels": {k: list(v) for k, v in picks.items()},
              "colors": {k: np.round(v, 4).tolist() for k, v in colors.items()},
              "material": {k: np.round(v, 4).tolist() for k, v in material.items()},
              "camera": {"eye": cfg.eye.tolist(), "target": cfg.target.tolist(), "fov_x_deg": cfg.fov_x},
              "sun_direction": np.round(cfg.sun_dir, 5).tolist(), "spp": spp}
    with open(os.path.join(out, "samples.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    print(json.dumps(report, indent=2))
    print(f"{cfg.name}: wall time {time.time() - t0:.1f}s")
    return buf


# ------------------------------------------------------------------ pieces the generators share

def parse_args(doc: str, here: str, argv=None):
    """A generator's command line: ``--spp N`` (the renders' samples) and ``--out DIR`` (default
    the shot's own folder)."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--spp", type=int, default=None)
    ap.add_argument("--out", default=here)
    return ap.parse_args(argv)


def add_occluder_cube(stage, qc, h, path: str, to_world, mask: str):
    """A masked cube proxy (size 2 under ``to_world``) that receives nothing: an occluder and
    holdout only, layer 1."""
    UsdGeom, Sdf, Vt, gf = h["UsdGeom"], h["Sdf"], h["Vt"], h["gf"]
    box = UsdGeom.Cube.Define(stage, path)
    box.CreateSizeAttr(2.0)
    box.AddTransformOp().Set(gf(to_world))
    UsdGeom.Imageable(box).CreatePurposeAttr(UsdGeom.Tokens.guide)
    api = qc.ProxyAPI.Apply(box.GetPrim())
    api.CreateMaskAttr(Sdf.AssetPath(mask))
    api.CreateLayerAttr(1)
    api.CreateReceivesAttr(Vt.TokenArray([]))
    return api


def add_glass_sphere(stage, qc, h, path: str, center, radius: float, mask: str, *, ior: float,
                     thickness: float, glass: str):
    """A masked glass sphere proxy, layer 2, receiving reflection and refraction (Ch. 7.3–7.4), with
    ``qc:proxy:ior``, ``qc:proxy:thickness`` and ``qc:proxy:glass`` (solid or shell)."""
    UsdGeom, Sdf, Vt, gf = h["UsdGeom"], h["Sdf"], h["Vt"], h["gf"]
    sphere = UsdGeom.Sphere.Define(stage, path)
    sphere.CreateRadiusAttr(radius)
    sphere.AddTransformOp().Set(gf(affine(np.eye(3), center)))
    UsdGeom.Imageable(sphere).CreatePurposeAttr(UsdGeom.Tokens.guide)
    api = qc.ProxyAPI.Apply(sphere.GetPrim())
    api.CreateMaskAttr(Sdf.AssetPath(mask))
    api.CreateLayerAttr(2)
    api.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_REFLECTION, qc.RECEIVES_REFRACTION]))
    api.CreateIorAttr(ior)
    api.CreateThicknessAttr(thickness)
    api.CreateGlassAttr(glass)
    return api

