#!/usr/bin/env python
"""Build the real example shot ``cleargrasp_table``: the usd-wg Teapot on the white sheet of
ClearGrasp scene 153 (opaque variant, RealSense D435 colour + depth).

Everything the shot needs is derived here from the three ClearGrasp files in
``shots/_assets/cleargrasp/`` (referenced, not copied) plus a handful of pixel positions
chosen by eye from zoomed crops of the plate (the constants below; see README.md):

* the camera, straight from ``camera_intrinsics.yaml`` (world = camera space);
* the depth proxy (QcMock3D on the D435 depth) masked to its valid pixels on the real
  objects, and the sheet as a masked plane fitted robustly (RANSAC + Tukey IRLS) to the
  valid depth, masked to everything else (see DEPTH_ON_SHEET);
* the light direction from occluder/shadow correspondences of the real bottles (Ch. 8.2),
  its angular size from the penumbra width;
* the plate's own shadow mask for that light (Ch. 13.2);
* the sheet's shadow model from 5 x 5 averages (Ch. 9.1, 12.2), and the teapot's
  Barycentric material from it by the multiplication method (Ch. 9.3);
* the teapot's placement on the fitted plane.

Deterministic (fixed RANSAC seed, fixed pixels); a few seconds. Run from anywhere::

    python shots/cleargrasp_table/make_shot.py

Conventions (DESIGN.md): pixels (x, y) = (column, row) from the top-left, centres at +0.5;
world = the D435 colour camera's space (+X right, +Y up, looking down -Z), 1 unit = 1 m;
colours are plate-encoded floats (8-bit / 255).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

import qcusd  # noqa: F401  (registers the schemas before any stage exists)
from qcusd import schema as qc
from qcusd.imageio import read_channel, read_image, write_png
from qcusd.authoring import plane_fit
from qcusd.authoring.plane_proxy import affine, gf_matrix
from qcusd.usdgeom import define_camera, new_shot_stage

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

HERE = os.path.dirname(os.path.abspath(__file__))
ASSETS = os.path.normpath(os.path.join(HERE, "..", "_assets"))
CG_DIR = os.path.join(ASSETS, "cleargrasp")
PLATE = "000000153-opaque-rgb-img.jpg"
DEPTH = "000000153-opaque-depth-img.exr"
BOTTLE_MASK = "000000153-mask.png"
INTRINSICS = "camera_intrinsics.yaml"
TEAPOT = os.path.join(ASSETS, "usdwg", "Teapot", "Teapot.usd")

OUT = {
    "usd": "shot.usda",
    "depth_mask": "depth_valid_mask.png",
    "sheet_mask": "sheet_plane_mask.png",
    "shadow_mask": "light_shadow_mask.png",
    "samples": "samples.json",
}

# --- choices made by looking at the plate (zoomed crops, 4-8x) --------------------------

# Validity of the D435 depth: depth > 0, eroded by this many pixels (a (2r+1)^2 square):
# removes isolated specks and the flying pixels along the holes' and bottles' edges.
DEPTH_ERODE = 2
# Where the depth proxy is used. False (the committed shot): only on the real objects (the
# bottles and the dark object, with a DEPTH_NEAR_OBJECTS px rim); the fitted plane is the sheet
# everywhere else. True: wherever the D435 depth is valid, the plane only filling its holes.
# On the sheet the D435 depth is 1 mm-quantised (half float) and noisy (sigma ~2.5 mm), so its
# gradient normals scatter by 20-55 deg, and where the measured sheet dips below the fitted
# plane the neighbouring plane patches block the ambient rays: the teapot's ambient occlusion
# came out in blotches that follow the depth holes. The sheet is a plane; the plane is the
# better proxy for it, and the depth map is kept where it carries shape.
DEPTH_ON_SHEET = False
DEPTH_NEAR_OBJECTS = 3
# Plane fit: exclude the bottles (their mask dilated) and the dark object cut by the top-right
# corner of the frame (not in the ClearGrasp mask: luminance < DARK_OBJECT_Y there).
BOTTLE_DILATE = 8
DARK_OBJECT_Y = 0.45
DARK_OBJECT_BOX = (1150, 0, 1280, 160)          # x0, y0, x1, y1
RANSAC_ITERATIONS, RANSAC_THRESHOLD, RANSAC_SEED = 400, 0.01, 153
PLANE_SIZE = 4.0                                # metres; the plane's mask decides its extent

# Shadow correspondences (Ch. 8.2): (occluder pixel, its shadow pixel).
CORRESPONDENCES = [
    # back bottle: top corner of its far end (where the top silhouette meets the end face)
    # -> the tip of its wedge-shaped shadow
    ((866.0, 260.0), (928.0, 292.0)),
    # middle (tan) bottle: top far corner of the screw cap -> the tip of the cap's shadow bump
    ((770.0, 382.5), (830.0, 410.0)),
    # middle bottle: top of the shoulder/cap junction -> the notch between the shoulder's and
    # the cap's shadows
    ((751.7, 378.0), (813.0, 400.0)),
    # middle bottle: top of the shoulder where the straight top edge ends -> the corner of
    # the shoulder's shadow
    ((742.0, 362.0), (809.0, 382.5)),
]
# The D435 depth has no data on the bottles' silhouettes (edge dropout and colour/depth
# misalignment), so an occluder's depth is the median valid bottle depth within this radius.
OCCLUDER_RADIUS = 14
# Penumbra profiles: a point on a shadow edge, the direction across it toward the lit side
# (perpendicular to the edge in the image), and which correspondence's occluder casts it. The
# same measurement across a bottle's silhouette against the lit sheet (a true step) gives the
# camera's own blur, removed in quadrature.
PENUMBRA_PROFILES = [
    ((895.0, 273.5), (0.435, -0.900), 0),   # back bottle's shadow, upper edge
    ((905.0, 309.0), (0.591, 0.806), 0),    # back bottle's shadow, lower edge
    ((928.0, 292.0), (1.000, 0.050), 0),    # back bottle's shadow, tip
    ((800.0, 378.5), (0.330, -0.944), 3),   # middle bottle's shadow, upper edge
    ((800.0, 437.5), (0.447, 0.894), 1),    # middle bottle's shadow, lower edge (distance ~ the cap's)
]
BLUR_PROFILE = ((800.0, 228.0), (0.440, -0.900))   # the back bottle's top silhouette
PROFILE_HALF = 12.0            # px either side of the edge point; plateaus = the outer 6 px

# Shadow model samples (Ch. 9.1): 5 x 5 averages.
KERNEL = 5
PIXEL_SHADOW = (896, 295)      # inside the back bottle's shadow, >= 20 px from its edges
PIXEL_LIT = (930, 350)         # lit sheet next to it, clear of every shadow
PIXEL_CONTACT = (692, 447)     # the dark wedge where the tan bottle touches the sheet

# The plate's own shadow for the light (Ch. 13.2): luminance relative to the lit sheet's
# level (a smooth cubic fit to the lit sheet); "core" = well below the lit level, near a bottle.
SHADOW_CORE_RATIO = 0.86
SHADOW_NEAR_BOTTLE = 45        # px: real bottle shadows touch their bottle
SHADOW_OPEN = 4                # px: opening radius that removes specks and fold lines
SHADOW_BLUR = 1.0              # px: Gaussian sigma of the final soft mask

# The CG object: the usd-wg Teapot (CC0, Y-up, metres), on the sheet left of the back bottle,
# its spout pointing away from the bottles; its shadow falls across the sheet onto the bottle.
TEAPOT_PIXEL = (545.0, 250.0)  # where the teapot's origin (bottom centre) meets the sheet
TEAPOT_YAW = 100.0             # degrees about the sheet normal from "camera right"
TEAPOT_SCALE = 0.5             # 0.15 m wide body, 0.115 m tall, 0.245 m spout to handle
C_M = (0.92, 0.60, 0.40)       # warm terracotta-glazed ceramic relative to the white sheet


# Ambient-occlusion ray length (qc:render:aoRadius; every other render setting is the schema
# default). The plate shows ambient darkening only within ~6-10 mm of the bottles' contact
# lines (ratio to the lit level 0.75 -> 0.95 over 6-9 px below their bottom edges) and none on
# the lit sheet 2 cm from them (0.99 at PIXEL_LIT). The default, the teapot's bounding-sphere
# diameter (0.31 m), darkened a 12 % halo around the teapot and its shadow to 0.56-0.59 of the
# plate against 0.73-0.77 in the real shadows. The teapot is about twice the bottles' height.
AO_RADIUS = 0.02


# --------------------------------------------------------------------------------------
# small numpy image tools (no SciPy in qcusd's dependencies)
# --------------------------------------------------------------------------------------

def erode(b: np.ndarray, r: int) -> np.ndarray:
    """Binary erosion by a (2r+1)^2 square; outside the image counts as False."""
    h, w = b.shape
    pad = np.pad(b, r, constant_values=False)
    out = b.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out &= pad[r + dy:r + dy + h, r + dx:r + dx + w]
    return out


def dilate(b: np.ndarray, r: int) -> np.ndarray:
    h, w = b.shape
    pad = np.pad(b, r, constant_values=False)
    out = b.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out |= pad[r + dy:r + dy + h, r + dx:r + dx + w]
    return out


def gaussian_blur(img: np.ndarray, sigma: float) -> np.ndarray:
    r = max(1, int(math.ceil(3 * sigma)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.pad(img, r, mode="edge")
    tmp = sum(k[i] * pad[:, i:i + img.shape[1]] for i in range(2 * r + 1))
    return sum(k[i] * tmp[i:i + img.shape[0], :] for i in range(2 * r + 1))


def luminance(rgb: np.ndarray) -> np.ndarray:
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def kernel_mean(img: np.ndarray, xy, k: int = KERNEL) -> np.ndarray:
    x, y = xy
    h = k // 2
    return img[y - h:y + h + 1, x - h:x + h + 1].reshape(-1, img.shape[-1]).mean(axis=0)


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


# --------------------------------------------------------------------------------------
# camera
# --------------------------------------------------------------------------------------

def read_intrinsics(path: str) -> dict:
    """The flat ``key: value  # comment`` YAML of ClearGrasp."""
    out = {}
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if ":" not in line:
                continue
            key, value = (s.strip() for s in line.split(":", 1))
            try:
                out[key] = float(value)
            except ValueError:
                out[key] = value.strip("'\"")
    return out


class Pinhole:
    def __init__(self, k: dict):
        self.w, self.h = int(k["xres"]), int(k["yres"])
        self.fx, self.fy, self.cx, self.cy = k["fx"], k["fy"], k["cx"], k["cy"]

    def ray(self, px, py):
        """Unnormalised camera-space direction through continuous plate position (px, py)."""
        px, py = np.asarray(px, float), np.asarray(py, float)
        return np.stack([(px - self.cx) / self.fx, -(py - self.cy) / self.fy, -np.ones_like(px)], -1)

    def unproject_depth(self, depth):
        """(H, W, 3) positions of every pixel centre at view depth ``depth`` (along -Z)."""
        yy, xx = np.mgrid[0:self.h, 0:self.w]
        return self.ray(xx + 0.5, yy + 0.5) * depth[..., None]

    def on_plane(self, px, py, n, d):
        v = self.ray(px, py)
        return v * (-d / (v @ n))[..., None] if v.ndim > 1 else v * (-d / (v @ n))

    def project(self, p):
        p = np.atleast_2d(p)
        return np.stack([p[:, 0] / -p[:, 2] * self.fx + self.cx, -p[:, 1] / -p[:, 2] * self.fy + self.cy], -1)


# --------------------------------------------------------------------------------------
# proxies: depth validity, plane fit
# --------------------------------------------------------------------------------------

def dark_object_mask(plate_y: np.ndarray, bottles: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = DARK_OBJECT_BOX
    m = np.zeros_like(bottles)
    m[y0:y1, x0:x1] = plate_y[y0:y1, x0:x1] < DARK_OBJECT_Y
    return dilate(erode(m, 1), 4) & ~bottles


def fit_plane(points: np.ndarray):
    """qcusd.authoring.plane_fit.fit_plane (RANSAC at RANSAC_THRESHOLD m, then Tukey-biweight IRLS),
    the normal toward the camera (the origin). Returns (n, d, centroid, stats) with n·p + d = 0."""
    f = plane_fit.fit_plane(points, threshold=RANSAC_THRESHOLD, iterations=RANSAC_ITERATIONS, seed=RANSAC_SEED,
                            toward=np.zeros(3))
    stats = {
        "points": f.points,
        "inlier_fraction_10mm": round(f.inlier_fraction, 4),
        "rms_mm_all_points": round(f.rms * 1000, 2),
        "robust_sigma_mm": round(f.sigma * 1000, 2),
        "rms_mm_inliers_3sigma": round(f.inlier_rms * 1000, 2),
        "centroid": np.round(f.centroid, 5).tolist(),
    }
    return f.normal, f.offset, f.centroid, stats


# --------------------------------------------------------------------------------------
# the plate's illumination: lit level, shadow mask, light
# --------------------------------------------------------------------------------------

def lit_level(plate_y: np.ndarray, sheet: np.ndarray):
    """A smooth cubic in (x, y) fitted to the lit sheet's luminance (iteratively dropping the
    pixels well below it); returns (fit, ratio = Y / fit)."""
    h, w = plate_y.shape
    yy, xx = np.mgrid[0:h, 0:w]
    u, v = 2 * xx / w - 1, 2 * yy / h - 1
    basis = np.stack([np.ones_like(u), u, v, u * u, u * v, v * v, u ** 3, u * u * v, u * v * v, v ** 3], -1)
    sel = sheet.copy()
    for _ in range(8):
        coef = np.linalg.lstsq(basis[sel], plate_y[sel], rcond=None)[0]
        fit = basis @ coef
        ratio = plate_y / fit
        sel = sheet & (ratio > 0.93)
    return fit, ratio


def shadow_mask(ratio, sheet, occluders, shadow_ratio, lit_ratio):
    """1 = lit by the light in the plate, 0 = in the bottles' real shadows, soft at the edges."""
    core = sheet & (ratio < SHADOW_CORE_RATIO)
    core = dilate(erode(core, SHADOW_OPEN), SHADOW_OPEN)          # opening: no specks/folds
    core &= dilate(occluders, SHADOW_NEAR_BOTTLE)                 # attached to a bottle
    soft = np.clip((ratio - shadow_ratio) / (lit_ratio - shadow_ratio), 0.0, 1.0)
    near = dilate(core, 4) & sheet
    s = np.ones_like(ratio)
    s[near] = soft[near]
    return np.clip(gaussian_blur(s, SHADOW_BLUR), 0.0, 1.0), core


def occluder_point(cam, depth, bottles, xy):
    x, y = int(xy[0]), int(xy[1])
    r = OCCLUDER_RADIUS
    win = depth[y - r:y + r + 1, x - r:x + r + 1]
    ok = (win > 0) & bottles[y - r:y + r + 1, x - r:x + r + 1]
    z = float(np.median(win[ok]))
    return cam.ray(*xy) * z, int(ok.sum())


def light_from_correspondences(cam, depth, bottles, n, d):
    dirs, rows = [], []
    for occ, sh in CORRESPONDENCES:
        p, count = occluder_point(cam, depth, bottles, occ)
        s = cam.on_plane(*sh, n, d)
        v = p - s
        dist = float(np.linalg.norm(v))
        dirs.append(v / dist)
        rows.append({"occluder_px": list(occ), "shadow_px": list(sh),
                     "occluder_xyz": np.round(p, 4).tolist(), "shadow_xyz": np.round(s, 4).tolist(),
                     "occluder_height_mm": round(float(n @ p + d) * 1000, 1),
                     "occluder_to_shadow_mm": round(dist * 1000, 1),
                     "occluder_depth_samples": count,
                     "direction": np.round(v / dist, 4).tolist()})
    dirs = np.array(dirs)
    mean = unit(dirs.sum(axis=0))
    ang = np.degrees(np.arccos(np.clip(dirs @ mean, -1.0, 1.0)))
    for row, a in zip(rows, ang):
        row["deviation_deg"] = round(float(a), 2)
    return mean, ang, rows


def _bilinear(img, q):
    q = q - 0.5
    x0, y0 = np.floor(q[:, 0]).astype(int), np.floor(q[:, 1]).astype(int)
    fx, fy = q[:, 0] - x0, q[:, 1] - y0
    return ((1 - fx) * (1 - fy) * img[y0, x0] + fx * (1 - fy) * img[y0, x0 + 1]
            + (1 - fx) * fy * img[y0 + 1, x0] + fx * fy * img[y0 + 1, x0 + 1])


def edge_width(ratio, centre, direction):
    """10-90 % rise (px along ``direction``) of the ratio across an edge, between the local
    plateaus (medians of the outer 6 px each side), averaged over 5 parallel lines 3 px wide."""
    c, u = np.asarray(centre, float), unit(direction)
    perp = np.array([-u[1], u[0]])
    t = np.arange(-PROFILE_HALF, PROFILE_HALF + 1e-9, 0.25)
    vals = np.mean([_bilinear(ratio, c[None] + t[:, None] * u[None] + o * perp[None])
                    for o in (-1.5, -0.75, 0.0, 0.75, 1.5)], axis=0)
    outer = np.abs(t) >= PROFILE_HALF - 6.0
    lo, hi = np.median(vals[outer & (t < 0)]), np.median(vals[outer & (t > 0)])
    level = np.maximum.accumulate((vals - lo) / (hi - lo))
    t10, t90 = np.interp(0.1, level, t), np.interp(0.9, level, t)
    return float(t90 - t10), c + t10 * u, c + t90 * u


def penumbra(cam, ratio, n, d, rows):
    """The light's angular size from the penumbrae: the 10-90 % width of each shadow edge with
    the camera blur removed in quadrature, measured on the fitted plane, over the distance from
    the occluder to its shadow (small angles: angle ~ width / distance)."""
    blur_px = edge_width(ratio, *BLUR_PROFILE)[0]
    out = []
    for centre, direction, k in PENUMBRA_PROFILES:
        w_px, a, b = edge_width(ratio, centre, direction)
        pa, pb = cam.on_plane(*a, n, d), cam.on_plane(*b, n, d)
        mm_per_px = float(np.linalg.norm(pb - pa)) / max(w_px, 1e-6)
        w_true = math.sqrt(max(w_px ** 2 - blur_px ** 2, 0.0))
        width = w_true * mm_per_px
        dist = rows[k]["occluder_to_shadow_mm"] / 1000.0
        out.append({"edge_px": list(centre), "across": list(direction), "occluder": k,
                    "width_10_90_px": round(w_px, 2), "width_deblurred_px": round(w_true, 2),
                    "width_mm_on_sheet": round(width * 1000, 2),
                    "occluder_to_shadow_mm": rows[k]["occluder_to_shadow_mm"],
                    "angle_deg": round(math.degrees(width / dist), 2)})
    return out, blur_px


# --------------------------------------------------------------------------------------
# materials (Ch. 9.3)
# --------------------------------------------------------------------------------------

def rgb_to_hsv(c):
    r, g, b = (float(v) for v in c)
    mx, mn = max(r, g, b), min(r, g, b)
    dlt = mx - mn
    s = dlt / mx if mx > 0 else 0.0
    if dlt == 0:
        h = 0.0
    elif mx == r:
        h = ((g - b) / dlt) % 6.0
    elif mx == g:
        h = (b - r) / dlt + 2.0
    else:
        h = (r - g) / dlt + 4.0
    return h / 6.0, s, mx


def hsv_to_rgb(h, s, v):
    i = int(h * 6.0) % 6
    f = h * 6.0 - math.floor(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return np.array([(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i])


def teapot_material(lit, shadow, contact):
    """Multiplication method: C'(1,1) = C(1,1) C_m, C'(0,1) = C(0,1) C_m; C'(0,0) keeps the
    contact colour's value (it is the darkest colour of the plate) and takes C_m's hue and
    half its saturation change; C'(1,0) is the dummy C'(1,1) - C'(0,1) + C'(0,0)."""
    cm = np.array(C_M)
    c11, c01 = lit * cm, shadow * cm
    h0, s0, v0 = rgb_to_hsv(contact)
    hm, sm, _ = rgb_to_hsv(contact * cm)
    dh = ((hm - h0 + 0.5) % 1.0) - 0.5
    c00 = hsv_to_rgb((h0 + dh) % 1.0, 0.5 * (s0 + sm), v0)
    c10 = c11 - c01 + c00
    return {"C_m": cm, "c11": c11, "c01": c01, "c00": c00, "c10": c10}


# --------------------------------------------------------------------------------------
# the teapot
# --------------------------------------------------------------------------------------

def plane_frame(n, yaw_deg=0.0):
    """(x, y, z) right-handed, y = n, x = camera right (+X: world = camera space) projected into the
    plane, turned by yaw (qcusd.authoring.plane_fit.plane_frame, as ``qcusd place`` uses)."""
    return plane_fit.plane_frame(n, (1.0, 0.0, 0.0), yaw_deg)


def teapot_points():
    stage = Usd.Stage.Open(TEAPOT)
    return np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/Teapot/Geometry")).GetPointsAttr().Get(), dtype=np.float64)


# --------------------------------------------------------------------------------------
# USD
# --------------------------------------------------------------------------------------

def rel_asset(path: str) -> Sdf.AssetPath:
    return Sdf.AssetPath(os.path.relpath(path, HERE).replace(os.sep, "/"))


def local_asset(name: str) -> Sdf.AssetPath:
    return Sdf.AssetPath("./" + name)


def c3(c):
    return Gf.Vec3f(*[float(v) for v in c])


def write_usd(path, cam, *, n, d, plane_xform, light_dir, light_angle, correspondences,
              colors, pixels, material, teapot_xform, notes):
    stage, world = new_shot_stage(path, "cleargrasp_table: the usd-wg Teapot (CC0) composited onto the white "
                                        "sheet of ClearGrasp scene 153, opaque variant (Apache-2.0). Generated "
                                        "by make_shot.py.", fps=24)
    layer = stage.GetRootLayer()

    # camera: identity transform, the D435 intrinsics exactly (qcusd.usdgeom.define_camera is
    # the inverse of what the reader does: fx = f/ha·W, optical axis at W/2 − offH/ha·W, H/2 + offV/va·H)
    camera = define_camera(stage, "/World/Camera", cam.w, cam.h, cam.fx, cam.fy, cam.cx, cam.cy,
                           horizontal_aperture=20.955, clipping=(0.01, 100.0))
    camera.CreateFStopAttr(0.0)

    plate = qc.Plate.Define(stage, "/World/Plate")
    plate.CreateFileAttr(rel_asset(os.path.join(CG_DIR, PLATE)))
    plate.CreateColorSpaceAttr(qc.COLOR_SPACE_ENCODED)
    plate.CreateCameraRel().SetTargets([camera.GetPath()])

    # lights
    UsdGeom.Scope.Define(stage, "/World/Lights")
    key = UsdLux.DistantLight.Define(stage, "/World/Lights/Key")
    z = unit(light_dir)                       # UsdLux: emits along local -Z, so +Z points to the light
    x = unit(np.cross(n, z))
    y = np.cross(z, x)
    key.AddTransformOp().Set(gf_matrix(affine((x, y, z), (0, 0, 0))))
    key.CreateAngleAttr(float(light_angle))
    key_qc = qc.LightAPI.Apply(key.GetPrim())
    key_qc.CreateIndexAttr(0)
    key_qc.CreateShadowMaskAttr(local_asset(OUT["shadow_mask"]))
    key_qc.CreateCorrespondencesAttr(Vt.Vec2fArray([Gf.Vec2f(*p) for pair in correspondences for p in pair]))
    sky = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    qc.LightAPI.Apply(sky.GetPrim()).CreateGroundNormalAttr(c3(n))

    # the sheet's shadow model
    UsdGeom.Scope.Define(stage, "/World/ShadowModels")
    sm = qc.ShadowModel.Define(stage, "/World/ShadowModels/Sheet")
    sm.CreateLightsRel().SetTargets([key.GetPath()])
    sm.CreateColorsAttr(Vt.Vec3fArray([c3(colors["shadow"]), c3(colors["lit"])]))
    sm.CreatePixelsAttr(Vt.Vec2iArray([Gf.Vec2i(*pixels["shadow"]), Gf.Vec2i(*pixels["lit"])]))
    sm.CreateKernelAttr(KERNEL)
    sm.CreateAmbientColorAttr(c3(colors["contact"]))
    sm.CreateAmbientPixelAttr(Gf.Vec2i(*pixels["contact"]))

    # proxies: the D435 depth wins where it has data, the fitted sheet plane fills its holes
    UsdGeom.Scope.Define(stage, "/World/Proxies")
    depth = qc.Mock3D.Define(stage, "/World/Proxies/Depth")
    depth.CreateMapTypeAttr(qc.MAP_TYPE_DEPTH)
    depth.CreateMapAttr(rel_asset(os.path.join(CG_DIR, DEPTH)))
    plane = UsdGeom.Plane.Define(stage, "/World/Proxies/Sheet")
    plane.CreateAxisAttr(UsdGeom.Tokens.y)
    plane.CreateWidthAttr(PLANE_SIZE)
    plane.CreateLengthAttr(PLANE_SIZE)
    plane.CreateDoubleSidedAttr(True)
    plane.AddTransformOp().Set(gf_matrix(plane_xform))
    for prim, mask, layer_id in ((depth, OUT["depth_mask"], 1), (plane, OUT["sheet_mask"], 0)):
        UsdGeom.Imageable(prim.GetPrim()).CreatePurposeAttr(UsdGeom.Tokens.guide)
        api = qc.ProxyAPI.Apply(prim.GetPrim())
        api.CreateMaskAttr(local_asset(mask))
        api.CreateLayerAttr(layer_id)
        api.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
        api.CreateShadowModelRel().SetTargets([sm.GetPath()])
        # The teapot stands in front of every real object, so nothing must hide it; and the
        # D435 sheet is noisy (sigma ~2.5 mm), so as a holdout it would nibble the teapot's base.
        api.CreateHoldoutAttr(False)

    # the CG object: the usd-wg Teapot, resting on the fitted sheet
    UsdGeom.Xform.Define(stage, "/World/CG")
    obj = UsdGeom.Xform.Define(stage, "/World/CG/Teapot")
    obj.GetPrim().GetReferences().AddReference(rel_asset(TEAPOT).path)
    obj.AddTransformOp().Set(gf_matrix(teapot_xform))
    ins = qc.InsertAPI.Apply(obj.GetPrim())
    ins.CreateCastsShadowsAttr(True)
    for name in ("Ceramic", "PorcelainFlowers"):
        prim = stage.GetPrimAtPath(f"/World/CG/Teapot/Materials/{name}")
        if not prim or not prim.IsA(UsdShade.Material):
            raise SystemExit(f"{TEAPOT}: no Material /Teapot/Materials/{name}")
        bm = qc.BarycentricMaterialAPI.Apply(prim)
        bm.CreateModelAttr(qc.MODEL_DIFFUSE)
        for k in ("c00", "c01", "c10", "c11"):
            getattr(bm, f"Create{k.capitalize()}Attr")(c3(material[k]))
        bm.CreateIlluminationRangeAttr(Gf.Vec2f(0.0, 1.0))

    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.CreateCameraRel().SetTargets([camera.GetPath()])
    settings.CreateResolutionAttr(Gf.Vec2i(cam.w, cam.h))
    qc.RenderSettingsAPI.Apply(settings.GetPrim()).CreateAoRadiusAttr(AO_RADIUS)

    stage.SetMetadata("customLayerData", {"qcusd:generator": "shots/cleargrasp_table/make_shot.py",
                                          "qcusd:notes": notes})
    layer.Save()


# --------------------------------------------------------------------------------------

def main():
    out = lambda key: os.path.join(HERE, OUT[key])  # noqa: E731
    cam = Pinhole(read_intrinsics(os.path.join(CG_DIR, INTRINSICS)))
    plate = read_image(os.path.join(CG_DIR, PLATE), channels=3).astype(np.float64)
    depth = read_channel(os.path.join(CG_DIR, DEPTH)).astype(np.float64)
    bottles = read_image(os.path.join(CG_DIR, BOTTLE_MASK))[..., 0] > 0.5
    assert plate.shape[:2] == depth.shape == bottles.shape == (cam.h, cam.w)
    plate_y = luminance(plate)
    dark = dark_object_mask(plate_y, bottles)
    occluders = bottles | dark

    # 2. proxies --------------------------------------------------------------------------
    valid = erode(np.nan_to_num(depth) > 0, DEPTH_ERODE)
    depth_mask = valid if DEPTH_ON_SHEET else valid & dilate(occluders, DEPTH_NEAR_OBJECTS)
    write_png(out("depth_mask"), depth_mask.astype(np.float32))
    write_png(out("sheet_mask"), (~depth_mask).astype(np.float32))
    pos = cam.unproject_depth(depth)
    fit_sel = valid & ~dilate(occluders, BOTTLE_DILATE)
    n, d, centroid, plane_stats = fit_plane(pos[fit_sel])
    origin = cam.on_plane(cam.cx, cam.cy, n, d)            # where the optical axis meets the sheet
    fx_, fy_, fz_ = plane_frame(n)
    plane_xform = affine((fx_, fy_, fz_), origin)

    # 3-4. lit level, light ---------------------------------------------------------------
    sheet = ~dilate(occluders, 2)
    _, ratio = lit_level(plate_y, sheet)
    light_dir, deviations, corr_rows = light_from_correspondences(cam, depth, bottles, n, d)
    shadow_ratio = float(np.mean(ratio[PIXEL_SHADOW[1] - 2:PIXEL_SHADOW[1] + 3, PIXEL_SHADOW[0] - 2:PIXEL_SHADOW[0] + 3]))
    lit_ratio = float(np.mean(ratio[PIXEL_LIT[1] - 2:PIXEL_LIT[1] + 3, PIXEL_LIT[0] - 2:PIXEL_LIT[0] + 3]))
    pen, blur_px = penumbra(cam, ratio, n, d, corr_rows)
    light_angle = float(np.median([p["angle_deg"] for p in pen]))
    smask, core = shadow_mask(ratio, sheet, occluders, shadow_ratio, lit_ratio)
    write_png(out("shadow_mask"), smask.astype(np.float32))

    # 5. shadow model ---------------------------------------------------------------------
    pixels = {"shadow": PIXEL_SHADOW, "lit": PIXEL_LIT, "contact": PIXEL_CONTACT}
    colors = {k: kernel_mean(plate, v) for k, v in pixels.items()}
    for k, v in pixels.items():
        where = "real shadow core" if core[v[1], v[0]] else "outside the shadow core"
        print(f"{k:8s} {v}: {np.round(colors[k], 4)}  shadow mask {smask[v[1], v[0]]:.3f} ({where})")

    # 6. teapot ---------------------------------------------------------------------------
    material = teapot_material(colors["lit"], colors["shadow"], colors["contact"])
    base = cam.on_plane(*TEAPOT_PIXEL, n, d)
    tx, ty, tz = plane_frame(n, TEAPOT_YAW)
    teapot_xform = affine((tx, ty, tz), base, TEAPOT_SCALE)
    tp = teapot_points() @ teapot_xform[:3, :3].T + base
    foot = np.abs(tp @ n + d) < 0.002
    # the D435 sheet under the teapot's footprint, relative to the plane (+ = toward the camera)
    rel = pos - base
    u, v = rel @ tx, rel @ tz
    under = valid & (np.hypot(u, v) < 0.06) & ~occluders
    local_res = float(np.median((pos[under] @ n + d))) if under.any() else float("nan")
    tb = cam.project(tp)
    teapot_info = {
        "pixel": list(TEAPOT_PIXEL), "yaw_deg": TEAPOT_YAW, "scale": TEAPOT_SCALE,
        "base_xyz": np.round(base, 4).tolist(), "distance_m": round(float(np.linalg.norm(base)), 3),
        "height_m": round(float((tp @ n + d).max()), 4),
        "lowest_point_above_plane_mm": round(float((tp @ n + d).min()) * 1000, 3),
        "bottom_ring_points": int(foot.sum()),
        "sheet_depth_minus_plane_under_footprint_mm": round(local_res * 1000, 2),
        "image_bbox_px": [round(float(tb[:, 0].min())), round(float(tb[:, 1].min())),
                          round(float(tb[:, 0].max())), round(float(tb[:, 1].max()))],
    }

    elevation = math.degrees(math.asin(float(light_dir @ n)))
    notes = (f"light {np.round(light_dir, 4).tolist()} (elevation {elevation:.1f} deg over the sheet), "
             f"spread max {deviations.max():.2f} deg; angle {light_angle:.2f} deg; "
             f"plane n {np.round(n, 4).tolist()} d {d:.4f}, RMS {plane_stats['rms_mm_all_points']} mm")
    write_usd(out("usd"), cam, n=n, d=d, plane_xform=plane_xform, light_dir=light_dir,
              light_angle=light_angle, correspondences=CORRESPONDENCES, colors=colors, pixels=pixels,
              material=material, teapot_xform=teapot_xform, notes=notes)

    report = {
        "camera": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "width": cam.w, "height": cam.h},
        "depth_valid_fraction": {"raw": round(float((np.nan_to_num(depth) > 0).mean()), 4),
                                 "eroded": round(float(valid.mean()), 4),
                                 "depth_proxy_mask": round(float(depth_mask.mean()), 4),
                                 "bottles_with_valid_depth": round(float((valid & bottles).sum() / bottles.sum()), 4)},
        "plane": {"normal": np.round(n, 5).tolist(), "d": round(d, 5),
                  "camera_height_m": round(d, 4), **plane_stats},
        "light": {"direction_to_light": np.round(light_dir, 5).tolist(),
                  "elevation_over_sheet_deg": round(elevation, 2),
                  "spread_deg": {"max": round(float(deviations.max()), 2),
                                 "rms": round(float(np.sqrt(np.mean(deviations ** 2))), 2)},
                  "correspondences": corr_rows, "penumbra": pen,
                  "camera_blur_10_90_px": round(blur_px, 2), "angle_deg": round(light_angle, 2)},
        "shadow_mask": {"shadow_ratio": round(shadow_ratio, 4), "lit_ratio": round(lit_ratio, 4),
                        "in_shadow_fraction": round(float((smask < 0.5).mean()), 4)},
        "pixels": {k: list(v) for k, v in pixels.items()},
        "colors": {k: np.round(v, 4).tolist() for k, v in colors.items()},
        "colors_8bit": {k: np.round(v * 255, 1).tolist() for k, v in colors.items()},
        "shadow_over_lit": np.round(colors["shadow"] / colors["lit"], 4).tolist(),
        "material": {k: np.round(v, 4).tolist() for k, v in material.items()},
        "teapot": teapot_info,
    }
    with open(out("samples"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
