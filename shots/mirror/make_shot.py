#!/usr/bin/env python
"""Build the example shot ``mirror`` with its ground truth (Akleman Ch. 14).

A flat mirror (1.6 × 1.1 m, reflectance 0.9) stands on grey ground, framed by four polished
metal rods (reflectance 0.8); a small sun shines from behind the mirror, the sky is blue. The CG
object is a red torus standing in front of the mirror: the truth shows it, its sun shadow, its
reflection in the mirror and small moving reflections in the cylindrical rods.

Proxies (rough on purpose, Ch. 14: "the normal and position of the plane do not have to be
precise"): the ground plane, the mirror as a masked UsdGeom.Plane 1 cm off and tilted 0.5°,
each rod as a masked UsdGeom.Cylinder (Ch. 14: "the border … can simply be represented again
as a masked cylinder"). Run::

    python shots/mirror/make_shot.py            # the committed files (256 spp)
    python shots/mirror/make_shot.py --spp 32   # quick look
"""

from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("qcusd_shotlib", os.path.join(HERE, "shotlib.py"))
lib = importlib.util.module_from_spec(_spec)
sys.modules["qcusd_shotlib"] = lib  # (dataclasses look their module up)
_spec.loader.exec_module(lib)

MIRROR_CENTER = np.array([0.0, 0.6, -0.6])
MIRROR_HALF = np.array([0.8, 0.55])
MIRROR_REFLECTANCE = 0.9
ROD_RADIUS = 0.035
ROD_REFLECTANCE = 0.8
# the rods: (name, p0, p1)
_x0, _x1 = -MIRROR_HALF[0], MIRROR_HALF[0]
_y0, _y1 = MIRROR_CENTER[1] - MIRROR_HALF[1], MIRROR_CENTER[1] + MIRROR_HALF[1]
_z = MIRROR_CENTER[2] + 0.005
RODS = {
    "rod_top": ([_x0 - ROD_RADIUS, _y1, _z], [_x1 + ROD_RADIUS, _y1, _z]),
    "rod_bottom": ([_x0 - ROD_RADIUS, _y0, _z], [_x1 + ROD_RADIUS, _y0, _z]),
    "rod_left": ([_x0, _y0, _z], [_x0, _y1, _z]),
    "rod_right": ([_x1, _y0, _z], [_x1, _y1, _z]),
}
CODES = {"b_mirror": 2, "c_rod_top": 3, "c_rod_bottom": 4, "c_rod_left": 5, "c_rod_right": 6}

TORUS_TILT, TORUS_YAW, TORUS_XZ, TORUS_SINK = 90.0, 35.0, (-0.32, 0.28), 0.004


def torus_xform():
    lin = lib.rot_y(TORUS_YAW) @ lib.rot_x(TORUS_TILT)
    pts = lib.SB.torus_mesh()[0] @ lin.T
    return lib.affine(lin, [TORUS_XZ[0], -pts[:, 1].min() - TORUS_SINK, TORUS_XZ[1]])


def config(mi) -> "lib.ShotConfig":
    m = lib.affine(np.diag([MIRROR_HALF[0], MIRROR_HALF[1], 1.0]), MIRROR_CENTER)
    shapes = {"b_mirror": {"type": "rectangle", "to_world": lib.mi_matrix(mi, m),
                           "bsdf": {"type": "conductor", "material": "none",
                                    "specular_reflectance": {"type": "rgb", "value": [MIRROR_REFLECTANCE] * 3}}}}
    for name, (p0, p1) in RODS.items():
        shapes[f"c_{name}"] = {"type": "cylinder", "p0": p0, "p1": p1, "radius": ROD_RADIUS,
                               "bsdf": {"type": "conductor", "material": "none",
                                        "specular_reflectance": {"type": "rgb", "value": [ROD_REFLECTANCE] * 3}}}
    return lib.ShotConfig(
        name="mirror", here=HERE, width=480, height=320,
        eye=np.array([1.25, 1.2, 3.0]), target=np.array([-0.15, 0.45, -0.3]),
        sun_elevation=55.0, sun_azimuth=-150.0, sun_diameter=2.0, sun_irradiance=5.0,
        sun_color=np.array([1.0, 0.94, 0.84]), sky_radiance=0.35, sky_color=np.array([0.55, 0.7, 1.0]),
        ground_albedo=np.array([0.42, 0.40, 0.37]), real_shapes=shapes, shape_codes=CODES,
        object_albedo=np.array([0.62, 0.12, 0.08]), object_xform=torus_xform(), spp=256, max_depth=8)


def write_masks(buf, out):
    lib.write_png(os.path.join(out, "mirror_mask.png"), lib.mask8(buf["b_mirror"]))
    for name in RODS:
        lib.write_png(os.path.join(out, f"{name}_mask.png"), lib.mask8(buf[f"c_{name}"]))


def add_proxies(stage, qc, h):
    UsdGeom, Sdf, Vt, gf = h["UsdGeom"], h["Sdf"], h["Vt"], h["gf"]
    # the mirror: a masked plane, 1 cm in front of the real one and tilted 0.5° about X
    plane = UsdGeom.Plane.Define(stage, "/World/Proxies/Mirror")
    plane.CreateAxisAttr(UsdGeom.Tokens.z)
    plane.AddTransformOp().Set(gf(lib.affine(lib.rot_x(0.5), MIRROR_CENTER + [0, 0, 0.01])))
    UsdGeom.Imageable(plane).CreatePurposeAttr(UsdGeom.Tokens.guide)
    p = qc.ProxyAPI.Apply(plane.GetPrim())
    p.CreateMaskAttr(Sdf.AssetPath("./mirror_mask.png"))
    p.CreateLayerAttr(1)
    p.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_REFLECTION]))
    p.CreateReflectanceAttr(MIRROR_REFLECTANCE)
    # the frame: one masked cylinder per rod
    for name, (p0, p1) in RODS.items():
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        cyl = UsdGeom.Cylinder.Define(stage, f"/World/Proxies/{name.title().replace('_', '')}")
        horizontal = abs(p1[0] - p0[0]) > abs(p1[1] - p0[1])
        cyl.CreateAxisAttr(UsdGeom.Tokens.x if horizontal else UsdGeom.Tokens.y)
        cyl.CreateRadiusAttr(ROD_RADIUS * 1.1)
        cyl.CreateHeightAttr(float(np.linalg.norm(p1 - p0)) + 0.2)
        cyl.AddTransformOp().Set(gf(lib.affine(np.eye(3), 0.5 * (p0 + p1))))
        UsdGeom.Imageable(cyl).CreatePurposeAttr(UsdGeom.Tokens.guide)
        rp = qc.ProxyAPI.Apply(cyl.GetPrim())
        rp.CreateMaskAttr(Sdf.AssetPath(f"./{name}_mask.png"))
        rp.CreateLayerAttr(2)
        rp.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_REFLECTION]))
        rp.CreateReflectanceAttr(ROD_REFLECTANCE)


def main(argv=None):
    args = lib.parse_args(__doc__, HERE, argv)
    from qcusd.backend import mitsuba

    cfg = config(mitsuba())
    lib.build(cfg, add_proxies, write_masks, spp=args.spp, out=args.out)


if __name__ == "__main__":
    main()
