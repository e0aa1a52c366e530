#!/usr/bin/env python
"""Build the truth shot ``bleed_wall``: colour bleeding both ways (issue 13 part 2, beyond the book).

A white floor meets a white wall; a light-grey pillar stands against the wall at the left, and
a small sun from the front right and a blue sky light them. The CG object is a saturated orange
box standing on the floor 8 cm in front of the wall. The truth shows what a path tracer knows
and the book's algebra does not: the floor in front of the box and the wall beside it turn
orange-pink (light bounced off the box), and the box's faces pick up the white floor's and
wall's bounce (its shaded side is not the sky's blue-grey but a warm light grey-orange).

Proxies: the ground plane (unmasked, layer 0), the wall as a masked UsdGeom.Cube (1 cm off
the real one, layer 1) receiving shadow and ambient with its own shadow model, the pillar as a
masked cube (an occluder and holdout only, layer 2). The ground's control colours are chosen by
the shared builder (``shots/mirror/shotlib.py``); the wall's are sampled with ``qcusd sample``
at pixels this script picks as a user would (lit wall near the box, the pillar's shadow on the
wall, its darkest window at the wall's foot), and the box's material is written by
``qcusd material --multiply`` from the ground's samples (Ch. 9.3). Run::

    python shots/bleed_wall/make_shot.py            # the committed files (400 spp)
    python shots/bleed_wall/make_shot.py --spp 32   # quick look
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("qcusd_shotlib", os.path.join(HERE, "..", "mirror", "shotlib.py"))
lib = importlib.util.module_from_spec(_spec)
sys.modules["qcusd_shotlib"] = lib
_spec.loader.exec_module(lib)

GROUND_ALBEDO = np.array([0.72, 0.71, 0.68])      # white floor (painted concrete)
WALL_ALBEDO = np.array([0.74, 0.73, 0.70])        # white wall
WALL_FRONT_Z = -0.5                               # the wall's front face: the plane z = −0.5
WALL_HALF = np.array([3.5, 1.3, 0.05])
WALL_CENTER = np.array([0.0, WALL_HALF[1], WALL_FRONT_Z - WALL_HALF[2]])
PILLAR_ALBEDO = np.array([0.50, 0.50, 0.49])
PILLAR_HALF = np.array([0.15, 0.55, 0.30])
PILLAR_CENTER = np.array([-1.05, PILLAR_HALF[1], WALL_FRONT_Z + PILLAR_HALF[2]])
BOX_HALF = 0.18                                   # the CG box: 0.36 m cube
BOX_GAP = 0.08                                    # between its back face and the wall
BOX_SINK = 0.003
BOX_CENTER = np.array([0.0, BOX_HALF - BOX_SINK, WALL_FRONT_Z + BOX_GAP + BOX_HALF])
BOX_ALBEDO = np.array([0.80, 0.20, 0.04])         # saturated orange
PROXY_OFFSET = 0.01                               # the wall proxy is this far in front of the wall
CODES = {"b_wall": 2, "c_pillar": 3}
WALL_ID = CODES["b_wall"]


def box_mesh(half):
    """An axis-aligned cube of half size ``half`` around the origin: 24 vertices (flat face
    normals), 12 outward, counter-clockwise triangles. (points, normals, None, triangles)."""
    pts, nrm, tris = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            base = len(pts)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pts.append(half * (n + a * u + b * v))
                nrm.append(n)
            tris += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.array(pts), np.array(nrm), None, np.array(tris, np.int32)


def config(mi) -> "lib.ShotConfig":
    diffuse = lambda a: {"type": "diffuse", "reflectance": {"type": "rgb", "value": a.tolist()}}  # noqa: E731
    shapes = {
        "b_wall": {"type": "cube", "to_world": lib.mi_matrix(mi, lib.affine(np.diag(WALL_HALF), WALL_CENTER)),
                   "bsdf": diffuse(WALL_ALBEDO)},
        "c_pillar": {"type": "cube", "to_world": lib.mi_matrix(mi, lib.affine(np.diag(PILLAR_HALF), PILLAR_CENTER)),
                     "bsdf": diffuse(PILLAR_ALBEDO)},
    }
    return lib.ShotConfig(
        name="bleed_wall", here=HERE, width=480, height=320,
        eye=np.array([-1.35, 1.2, 3.3]), target=np.array([-0.3, 0.3, -0.25]),
        sun_elevation=36.0, sun_azimuth=30.0, sun_diameter=2.0, sun_irradiance=2.6,
        sun_color=np.array([1.0, 0.94, 0.84]), sky_radiance=0.22, sky_color=np.array([0.55, 0.7, 1.0]),
        ground_albedo=GROUND_ALBEDO, real_shapes=shapes, shape_codes=CODES,
        object_albedo=BOX_ALBEDO, object_xform=lib.affine(np.eye(3), BOX_CENTER), spp=400, max_depth=8,
        object_mesh=box_mesh(BOX_HALF), object_name="Box", sun_mask_codes=(lib.GROUND_ID, WALL_ID))


def write_masks(buf, out):
    lib.write_png(os.path.join(out, "wall_mask.png"), lib.mask8(buf["b_wall"]))
    lib.write_png(os.path.join(out, "pillar_mask.png"), lib.mask8(buf["c_pillar"]))


def add_proxies(stage, qc, h):
    UsdGeom, Sdf, Vt, gf = h["UsdGeom"], h["Sdf"], h["Vt"], h["gf"]
    # the wall's shadow model: its colours are sampled below with `qcusd sample`
    sm = qc.ShadowModel.Define(stage, "/World/ShadowModels/Wall")
    sm.CreateLightsRel().SetTargets(["/World/Lights/Sun"])
    sm.CreateKernelAttr(lib.KERNEL)
    sm.CreateRegionAttr(Sdf.AssetPath("./wall_mask.png"))
    wall = UsdGeom.Cube.Define(stage, "/World/Proxies/Wall")
    wall.CreateSizeAttr(2.0)
    wall.AddTransformOp().Set(gf(lib.affine(np.diag(WALL_HALF), WALL_CENTER + [0.0, 0.0, PROXY_OFFSET])))
    pillar = UsdGeom.Cube.Define(stage, "/World/Proxies/Pillar")
    pillar.CreateSizeAttr(2.0)
    pillar.AddTransformOp().Set(gf(lib.affine(np.diag(PILLAR_HALF * 1.02), PILLAR_CENTER)))
    for prim, mask, layer_id, receives in ((wall, "wall_mask.png", 1, [qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]),
                                           (pillar, "pillar_mask.png", 2, [])):
        UsdGeom.Imageable(prim).CreatePurposeAttr(UsdGeom.Tokens.guide)
        p = qc.ProxyAPI.Apply(prim.GetPrim())
        p.CreateMaskAttr(Sdf.AssetPath("./" + mask))
        p.CreateLayerAttr(layer_id)
        p.CreateReceivesAttr(Vt.TokenArray(receives))
        if receives:
            p.CreateShadowModelRel().SetTargets([sm.GetPath()])


def wall_picks(buf, plate8, H, W):
    """The wall's samples as a user would click them on the plate (5 × 5 windows wholly on the
    wall): lit wall nearest the box's top, the pillar's shadow on the wall (a mid-luminance
    umbra window), and the darkest umbra window within 6 px of the wall's foot (contact)."""
    full = buf["b_wall"] > 0.999
    lit = lib.window_all(full & (buf["sun"] > 0.999))
    umbra = lib.window_all(full & (buf["sun"] < 0.001))
    far_obj = lib.window_all(buf["object_truth"] == 0.0, 31)
    lum = lib.window_mean(plate8[..., :3].astype(np.float64) / 255.0) @ np.array([0.2126, 0.7152, 0.0722])
    yy, xx = np.mgrid[0:H, 0:W]
    ys, xs = np.nonzero(buf["object_truth"] > 0.5)
    oy, ox = ys.min(), xs.mean()
    # the wall's foot: the lowest wall pixel of each column
    wall_rows = np.where(full, yy, -1)
    foot = wall_rows.max(axis=0)
    near_foot = (foot[None, :] - yy <= 6) & (foot[None, :] >= 0)

    def pick(c, score, what):
        if not c.any():
            raise RuntimeError(f"bleed_wall: no pixel qualifies for {what}")
        s = np.where(c, score, np.inf)
        y, x = np.unravel_index(np.argmin(s), s.shape)
        return int(x), int(y)

    u = umbra & far_obj
    return {
        "wall_lit": pick(lit & far_obj, np.hypot(xx - ox, yy - oy), "wall lit"),
        "wall_shadow": pick(u & (lum < np.median(lum[u]) + 0.03) & (lum > np.percentile(lum[u], 60)) & ~near_foot,
                            -lum, "wall shadow"),
        "wall_contact": pick(u & near_foot, lum, "wall contact"),
    }


def main(argv=None):
    args = lib.parse_args(__doc__, HERE, argv)
    from qcusd.backend import mitsuba
    from qcusd.cli import main as qcusd

    cfg = config(mitsuba())
    buf = lib.build(cfg, add_proxies, write_masks, spp=args.spp, out=args.out)
    shot = os.path.join(args.out, "shot.usda")
    plate8 = lib.read_png(os.path.join(args.out, "plate.png"))
    picks = wall_picks(buf, plate8, cfg.height, cfg.width)
    xy = lambda k: f"{picks[k][0]},{picks[k][1]}"  # noqa: E731
    if qcusd(["sample", shot, "--model", "/World/ShadowModels/Wall", "--combo", "0:" + xy("wall_shadow"),
              "--combo", "1:" + xy("wall_lit"), "--ambient", xy("wall_contact")]) != 0:
        sys.exit("bleed_wall: qcusd sample failed")
    # the box's material, as `qcusd material` writes it (Ch. 9.3 multiplication method on the
    # ground's samples; the builder's own equal values are replaced by the tool's)
    with open(os.path.join(args.out, "samples.json")) as f:
        report = json.load(f)
    g = report["pixels"]
    cm = BOX_ALBEDO / GROUND_ALBEDO
    argv_m = ["material", shot, "--material", "/World/Looks/BoxDiffuse", "--json",
              "--lit", "{},{}".format(*g["ground_lit"]), "--shadow", "{},{}".format(*g["ground_shadow"]),
              "--contact", "{},{}".format(*g["ground_contact"]), "--multiply", ",".join(f"{c:.6f}" for c in cm)]
    if qcusd(argv_m) != 0:
        sys.exit("bleed_wall: qcusd material failed")
    report["wall_pixels"] = {k: list(v) for k, v in picks.items()}
    report["wall_colors"] = {k: np.round(lib.kernel_color(plate8, v), 4).tolist() for k, v in picks.items()}
    report["qcusd_material"] = argv_m[3:]
    with open(os.path.join(args.out, "samples.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
