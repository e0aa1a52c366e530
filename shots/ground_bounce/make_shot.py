#!/usr/bin/env python
"""Build the truth shot ``ground_bounce``: strong bounce light from the ground onto the CG object
(issue 13 parts 1 and 1b, beyond the book).

A saturated yellow floor (painted) in a small sun (elevation 41°: the floor's cos θ to the sun
is 0.656) and a blue sky; a grey box stands at the back left as the caster of the plate's real
shadow. The CG object is a white sphere resting on the floor. The truth shows what the sampled
control colours alone cannot give: the sphere's underside is lit yellow by the floor, and its
face turned straight at the sun is brighter than the floor's lit sample × the material ratio
(it gets 1/0.656 ≈ 1.5× the floor's direct light).

Proxies: the ground plane (unmasked, layer 0) and the box as a masked cube (an occluder and
holdout only, layer 1). The ground's control colours are chosen by the shared builder
(``shots/mirror/shotlib.py``: lit floor near the sphere, the box's shadow, its darkest window
for contact), and the sphere's material is written by ``qcusd material --multiply`` (Ch. 9.3,
C_m = sphere albedo / floor albedo). Run::

    python shots/ground_bounce/make_shot.py            # the committed files (512 spp)
    python shots/ground_bounce/make_shot.py --spp 32   # quick look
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

GROUND_ALBEDO = np.array([0.78, 0.56, 0.06])      # saturated yellow
SPHERE_RADIUS = 0.3
SPHERE_SINK = 0.003
SPHERE_CENTER = np.array([0.15, SPHERE_RADIUS - SPHERE_SINK, -0.35])
SPHERE_ALBEDO = np.array([0.78, 0.78, 0.76])      # white
BOX_CENTER = np.array([-0.8, 0.35, 0.75])
BOX_HALF = np.array([0.25, 0.35, 0.25])
BOX_YAW = 20.0
BOX_ALBEDO = np.array([0.45, 0.43, 0.41])
CODES = {"b_box": 2}
SPP = 512


def sphere_mesh():
    """The CG sphere as a UV mesh (local, centred at 0) with vertex normals."""
    from qcusd.renderer.synthetic import uv_sphere

    m = uv_sphere((0.0, 0.0, 0.0), SPHERE_RADIUS, segments=64, rings=32)
    return m.points.astype(np.float64), m.normals.astype(np.float64), None, np.asarray(m.faces, np.int32)


def box_to_world():
    return lib.affine(lib.rot_y(BOX_YAW) @ np.diag(BOX_HALF), BOX_CENTER)


def config(mi) -> "lib.ShotConfig":
    shapes = {"b_box": {"type": "cube", "to_world": lib.mi_matrix(mi, box_to_world()),
                        "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": BOX_ALBEDO.tolist()}}}}
    return lib.ShotConfig(
        name="ground_bounce", here=HERE, width=480, height=320,
        eye=np.array([0.55, 0.95, 3.4]), target=np.array([0.05, 0.22, -0.15]),
        sun_elevation=41.0, sun_azimuth=-75.0, sun_diameter=2.0, sun_irradiance=3.4,
        sun_color=np.array([1.0, 0.94, 0.84]), sky_radiance=0.30, sky_color=np.array([0.55, 0.7, 1.0]),
        ground_albedo=GROUND_ALBEDO, real_shapes=shapes, shape_codes=CODES,
        object_albedo=SPHERE_ALBEDO, object_xform=lib.affine(np.eye(3), SPHERE_CENTER), spp=SPP, max_depth=8,
        object_mesh=sphere_mesh(), object_name="Sphere")


def write_masks(buf, out):
    lib.write_png(os.path.join(out, "box_mask.png"), lib.mask8(buf["b_box"]))


def add_proxies(stage, qc, h):
    UsdGeom, Sdf, Vt, gf = h["UsdGeom"], h["Sdf"], h["Vt"], h["gf"]
    box = UsdGeom.Cube.Define(stage, "/World/Proxies/Box")
    box.CreateSizeAttr(2.0)
    box.AddTransformOp().Set(gf(box_to_world()))
    UsdGeom.Imageable(box).CreatePurposeAttr(UsdGeom.Tokens.guide)
    bp = qc.ProxyAPI.Apply(box.GetPrim())
    bp.CreateMaskAttr(Sdf.AssetPath("./box_mask.png"))
    bp.CreateLayerAttr(1)
    bp.CreateReceivesAttr(Vt.TokenArray([]))


def main(argv=None):
    args = lib.parse_args(__doc__, HERE, argv)
    from qcusd.backend import mitsuba
    from qcusd.cli import main as qcusd

    cfg = config(mitsuba())
    lib.build(cfg, add_proxies, write_masks, spp=args.spp, out=args.out)
    shot = os.path.join(args.out, "shot.usda")
    with open(os.path.join(args.out, "samples.json")) as f:
        report = json.load(f)
    g = report["pixels"]
    cm = SPHERE_ALBEDO / GROUND_ALBEDO
    argv_m = ["material", shot, "--material", "/World/Looks/SphereDiffuse", "--json",
              "--lit", "{},{}".format(*g["ground_lit"]), "--shadow", "{},{}".format(*g["ground_shadow"]),
              "--contact", "{},{}".format(*g["ground_contact"]), "--multiply", ",".join(f"{c:.6f}" for c in cm)]
    if qcusd(argv_m) != 0:
        sys.exit("ground_bounce: qcusd material failed")
    # the lit floor sample's cosine to the sun (what the sphere's sunward side exceeds)
    report["ground_lit_cos_sun"] = round(float(cfg.sun_dir[1]), 4)
    report["qcusd_material"] = argv_m[3:]
    with open(os.path.join(args.out, "samples.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
