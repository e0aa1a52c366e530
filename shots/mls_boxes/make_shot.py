#!/usr/bin/env python
"""Build the example shot ``mls_boxes``: a CG ball inserted into a real photograph of boxes on a
table lit by two lamps (MLS dataset, Visillect, CC BY-SA 4.0 — see LICENSE).

Everything a user would paint by hand is made here from the plate by thresholding (Ch. 6, 12, 13):

* ``objects_mask.png`` — the coloured boxes: saturation (max − min of RGB) above a threshold;
* ``floor_mask.png`` — the table top: below the table/wall edge (a line fitted to the strongest
  vertical brightness step per column), minus the boxes;
* ``L0_shadow_mask.png``, ``L1_shadow_mask.png`` — each lamp's plate shadow mask (1 = lit): the
  table's brightness relative to a smooth fit of its lit part (a quadratic, refitted without
  the darker pixels), soft-thresholded; a shadow pixel belongs to the lamp on the *left* (L0) when
  the nearest box in its row is on its left (the shadow points away from the lamp), to the lamp on
  the right (L1) when it is on its right, to both when boxes are close on both sides.

The proxies are the book's parallel projection (no camera: 1 unit = 1 pixel, the plate in the
plane z = 0): the table is a masked plane, the boxes a masked plane on a higher layer that
receives nothing; the lamps are SphereLights above the table to the left and right. The shadow
model's 4 colours are sampled with ``qcusd sample`` (automatic pixels from the two masks).

    python shots/mls_boxes/make_shot.py
    qcusd render shots/mls_boxes/shot.usda -o out/mls_boxes
"""

from __future__ import annotations

import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = "source_scene02_boxes_tile.png"   # MLS dataset images/, as cropped in ../shared/data
SCALE = 4                                    # the plate is the source upsampled (Lanczos) 4×
SAT_OBJECT = 0.12
SHADOW_T0, SHADOW_T1 = 0.925, 0.975          # relative brightness: ≤ T0 shadow, ≥ T1 lit
BALL_RADIUS = 9.0 * SCALE
BALL_PIXEL = (83 * SCALE, 118 * SCALE)       # where the ball touches the table (plate pixels)
BALL_TINT = np.array([0.95, 0.52, 0.22])     # M relative to the fully lit table colour: orange
# World units are plate pixels (the book's parallel projection). The photograph's scale is not
# recorded: a pixel is taken as about 1 mm (the brown cube, ~155 px wide, as a 10-15 cm toy
# block). qcusd does not use metersPerUnit; it is declared for USD's validators and for DCCs.
METERS_PER_UNIT = 0.001
LAMP_HEIGHT = 110.0 * SCALE
LAMP_OFFSET = 105.0 * SCALE                  # left/right of the ball, in plate pixels
LAMP_RADIUS = 14.0 * SCALE
KERNEL = 3                                   # the source is 152 px wide: 3 × 3 (of the 4× plate)
MARGIN = 3
# the painted zones (x0, y0, x1, y1) of the plate's shadows, per lamp (see masks())
L0_ZONES = [(180, 398, 350, 445), (375, 410, 415, 430), (540, 412, 608, 452)]
L1_ZONES = [(400, 402, 445, 434)]
OVERLAP = (400, 410, 415, 430)               # L0_ZONES[1] ∩ L1_ZONES[0]

OUT = {"plate": "plate.png", "objects": "objects_mask.png", "floor": "floor_mask.png",
       "L0": "L0_shadow_mask.png", "L1": "L1_shadow_mask.png", "usd": "shot.usda", "samples": "samples.json"}


def read(path):
    from qcusd.imageio import read_image

    return read_image(path, channels=3).astype(np.float64)


def write8(path, img):
    from qcusd.imageio import write_png

    img = np.asarray(img, np.float64)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, -1)
    write_png(path, np.clip(img, 0, 1))


def upsample(src_path, dst_path):
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(src_path)
    spec = buf.spec()
    roi = oiio.ROI(0, spec.width * SCALE, 0, spec.height * SCALE, 0, 1, 0, 3)
    big = oiio.ImageBufAlgo.resize(buf, filtername="lanczos3", roi=roi)
    px = np.asarray(big.get_pixels(oiio.FLOAT))[..., :3]
    write8(dst_path, px)


def shift_or(m, r):
    out = m.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out |= np.roll(np.roll(m, dy, 0), dx, 1)
    return out


def shift_and(m, r):
    out = m.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out &= np.roll(np.roll(m, dy, 0), dx, 1)
    return out


def masks(plate):
    h, w = plate.shape[:2]
    sat = plate.max(-1) - plate.min(-1)
    lum = plate.mean(-1)
    obj = sat > SAT_OBJECT
    obj = shift_or(shift_and(obj, 2), 2)                 # open: drop specks
    obj = shift_and(shift_or(obj, 1), 1)                 # close: fill the boxes' dark edges
    # table/wall edge: per column (without boxes), the row of the largest downward brightness step
    grad = np.zeros_like(lum)
    grad[2:-2] = lum[4:] - lum[:-4]
    lo, hi = int(0.55 * h), int(0.80 * h)
    xs, ys = [], []
    for x in range(0, w, 2):
        col = obj[lo:hi, x]
        if col.any():
            continue
        y = lo + int(np.argmax(grad[lo:hi, x]))
        xs.append(x)
        ys.append(y)
    a, b = np.polyfit(xs, ys, 1)
    yy, xx = np.mgrid[0:h, 0:w]
    edge = a * xx + b + 2 * SCALE
    table = np.clip((yy - edge) / (2.0 * SCALE), 0, 1)   # soft edge, two source pixels
    objects = np.clip(obj.astype(np.float64), 0, 1)
    floor = table * (1 - shift_or(obj, 1))      # up to the boxes: new shadows reach their feet
    # lit table brightness: quadratic in (x, y), refitted without darker pixels
    sel = floor > 0.99
    A = np.stack([np.ones_like(xx), xx, yy, xx * xx, xx * yy, yy * yy], -1).astype(np.float64) / [1, w, h, w * w, w * h, h * h]
    keep = sel.copy()
    for _ in range(4):
        coef, *_ = np.linalg.lstsq(A[keep], lum[keep], rcond=None)
        fit = A @ coef
        keep = sel & (lum > 0.985 * fit)
    rel = lum / fit
    shade = np.clip((SHADOW_T1 - rel) / (SHADOW_T1 - SHADOW_T0), 0, 1) * (floor > 0.5)
    # which lamp: painted by hand as rectangles (plate pixels) around each shadow, from its
    # direction: L0 (the left lamp) throws shadows to the right of the boxes, L1 to the left
    def zone(rects):
        z = np.zeros((h, w), bool)
        for x0, y0, x1, y1 in rects:
            z[y0:y1, x0:x1] = True
        return z

    to_l0 = zone(L0_ZONES)
    to_l1 = zone(L1_ZONES)
    o0 = 1 - shade * to_l0
    o1 = 1 - shade * to_l1
    return {"objects": objects, "floor": floor, "L0": o0, "L1": o1, "rel": rel, "edge": (a, b)}


def write_usd(path, w, h, plate_floor_colour):
    import qcusd  # noqa: F401
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt
    from qcusd import schema as qc
    from qcusd.renderer.synthetic import uv_sphere

    if os.path.exists(path):
        os.remove(path)
    stage = Usd.Stage.CreateNew(path)
    stage.GetRootLayer().documentation = (
        "mls_boxes: a CG ball on a real table with boxes lit by two lamps. Plate derived from the "
        "MLS dataset, Visillect (CC BY-SA 4.0); this shot is CC BY-SA 4.0 too.")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, METERS_PER_UNIT)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1)
    root = UsdGeom.Xform.Define(stage, "/Shot")
    stage.SetDefaultPrim(root.GetPrim())
    plate = qc.Plate.Define(stage, "/Shot/Plate")   # no qc:camera: the book's parallel projection
    plate.CreateFileAttr(Sdf.AssetPath("./" + OUT["plate"]))

    def world(px, py, z=0.0):
        return Gf.Vec3d(px - w / 2.0, h / 2.0 - py, z)

    floor = UsdGeom.Plane.Define(stage, "/Shot/Proxies/Table")
    floor.CreateAxisAttr(UsdGeom.Tokens.z)
    floor.CreateWidthAttr(4.0 * w)
    floor.CreateLengthAttr(4.0 * h)
    boxes = UsdGeom.Plane.Define(stage, "/Shot/Proxies/Boxes")
    boxes.CreateAxisAttr(UsdGeom.Tokens.z)
    boxes.CreateWidthAttr(4.0 * w)
    boxes.CreateLengthAttr(4.0 * h)
    sm = qc.ShadowModel.Define(stage, "/Shot/ShadowModels/Table")
    for prim, mask, layer, receives in ((floor, OUT["floor"], 0, [qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]),
                                        (boxes, OUT["objects"], 1, [])):
        UsdGeom.Imageable(prim).CreatePurposeAttr(UsdGeom.Tokens.guide)
        api = qc.ProxyAPI.Apply(prim.GetPrim())
        api.CreateMaskAttr(Sdf.AssetPath("./" + mask))
        api.CreateLayerAttr(layer)
        api.CreateReceivesAttr(Vt.TokenArray(receives))
        if receives:
            api.CreateShadowModelRel().SetTargets([sm.GetPath()])

    bx, by = BALL_PIXEL
    paths = []
    for i, side in enumerate((-1.0, 1.0)):
        lamp = UsdLux.SphereLight.Define(stage, f"/Shot/Lights/Lamp{'Left' if side < 0 else 'Right'}")
        lamp.AddTranslateOp().Set(world(bx + side * LAMP_OFFSET, by - 0.25 * LAMP_OFFSET, LAMP_HEIGHT))
        lamp.CreateRadiusAttr(LAMP_RADIUS)
        api = qc.LightAPI.Apply(lamp.GetPrim())
        api.CreateIndexAttr(i)
        api.CreateShadowMaskAttr(Sdf.AssetPath("./" + OUT[f"L{i}"]))
        paths.append(lamp.GetPath())
    sky = UsdLux.DomeLight.Define(stage, "/Shot/Lights/Room")
    qc.LightAPI.Apply(sky.GetPrim()).CreateGroundNormalAttr(Gf.Vec3f(0.0, 0.0, 1.0))
    sm.CreateLightsRel().SetTargets(paths)
    sm.CreateKernelAttr(KERNEL)
    sm.CreateRegionAttr(Sdf.AssetPath("./" + OUT["floor"]))

    ball = UsdGeom.Xform.Define(stage, "/Shot/Ball")
    ball.AddTranslateOp().Set(world(bx, by - BALL_RADIUS, BALL_RADIUS))
    qc.InsertAPI.Apply(ball.GetPrim())
    m = uv_sphere((0.0, 0.0, 0.0), BALL_RADIUS, segments=64, rings=32, pole_axis=(0.0, 0.0, 1.0))
    mesh = UsdGeom.Mesh.Define(stage, "/Shot/Ball/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(m.points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(m.faces), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(m.faces.ravel().astype(np.int32)))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(m.normals.astype(np.float32)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mat = UsdShade.Material.Define(stage, "/Shot/Looks/Orange")
    bm = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    bm.CreateModelAttr(qc.MODEL_SHADOW_MODEL)
    bm.CreateShadowModelRel().SetTargets([sm.GetPath()])
    bm.CreateTintAttr(Gf.Vec3f(*map(float, BALL_TINT)))   # × C_11 below
    # t = 1 where the lamps light the table at the sampled pixel: cos θ there ≈ h / D
    cos1 = LAMP_HEIGHT / np.hypot(LAMP_HEIGHT, LAMP_OFFSET)
    bm.CreateIlluminationRangeAttr(Gf.Vec2f(0.0, float(cos1)))
    bm.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)  # Ch. 5: brighter than the sample facing the light
    bm.CreateAmbientRangeAttr(Gf.Vec2f(-1.0, 0.0))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    stage.GetRootLayer().Save()


def main():
    os.chdir(HERE)
    upsample(SOURCE, OUT["plate"])
    plate = read(OUT["plate"])
    h, w = plate.shape[:2]
    mk = masks(plate)
    for key in ("objects", "floor", "L0", "L1"):
        write8(OUT[key], mk[key])
    write_usd(OUT["usd"], w, h, None)
    from qcusd.cli import main as qcusd_main

    # the overlap of the two lamps' shadows (between the brown and the green box) is too faint and
    # small for the automatic choice (fully dark in both masks, 3 px from every edge): the user
    # clicks its darkest pixel, the other three combinations are picked automatically
    x0, y0, x1, y1 = OVERLAP
    lum = plate.mean(-1)
    win = np.full(lum.shape, np.inf)
    win[y0:y1, x0:x1] = lum[y0:y1, x0:x1]
    inside = shift_and(mk["floor"] > 0.99, 2)  # the 3 × 3 kernel and a pixel more on the table
    win[~inside] = np.inf
    oy, ox = np.unravel_index(int(np.argmin(win)), win.shape)
    # L0's shadow alone: the automatic pick near the ball lands in the triangle's shadow, whose
    # core is darker than the overlap (its contact darkening) — `qcusd sample` reports that as
    # inconsistent; the green box's shadow is the one beside the overlap: its darkest pixel
    gx0, gy0, gx1, gy1 = L0_ZONES[2]
    win = np.full(lum.shape, np.inf)
    win[gy0:gy1, gx0:gx1] = lum[gy0:gy1, gx0:gx1]
    win[~inside | (mk["L0"] > 0.02)] = np.inf
    gy, gx = np.unravel_index(int(np.argmin(win)), win.shape)
    rc = qcusd_main(["sample", OUT["usd"], "--model", "/Shot/ShadowModels/Table", "--combo", f"00:{ox},{oy}",
                     "--combo", f"01:{gx},{gy}", "--auto",
                     "--near", f"{BALL_PIXEL[0]},{BALL_PIXEL[1]}", "--margin", str(MARGIN)])
    if rc == 2:
        sys.exit("qcusd sample failed")
    # M = BALL_TINT ⊙ C_11 (the fully lit table colour): a new material by multiplication (Ch. 9.3)
    import qcusd  # noqa: F401
    from pxr import Gf, Usd
    from qcusd import schema as qc

    stage = Usd.Stage.Open(OUT["usd"])
    colors = np.asarray(qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Table")).GetColorsAttr().Get())
    tint = BALL_TINT * colors[-1]
    qc.BarycentricMaterialAPI(stage.GetPrimAtPath("/Shot/Looks/Orange")).CreateTintAttr().Set(
        Gf.Vec3f(*map(float, tint)))
    stage.GetRootLayer().Save()
    with open(OUT["samples"], "w") as f:
        json.dump({"table_edge_row": [float(v) for v in mk["edge"]], "colors_8bit": (colors * 255).round(1).tolist(),
                   "tint": tint.round(4).tolist(), "qcusd_sample_exit": rc}, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
