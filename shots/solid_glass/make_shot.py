#!/usr/bin/env python
"""Build the example shot ``solid_glass`` with its ground truth (beyond the book: solid refraction).

A real solid glass ball — radius 0.3 m, η = 1.5, one Mitsuba ``dielectric`` sphere — rests on
grey ground under a small sun and a blue sky. The CG object is two blue tori: one standing
behind the ball, which the truth shows through the glass inverted and displaced (a ball lens,
focal length nR/(2(n − 1)) = 0.45 m from its centre; the torus stands ~0.9 m behind it), and one
lying on the ground beside it, with its sun shadow. A cardboard box at the back left gives the
shadow colours (its sun shadow and contact).

Proxies: the ground plane, the box as a masked cube (an occluder and holdout only), and the ball as a masked UsdGeom.Sphere receiving reflection and
refraction with qc:proxy:ior = 1.5 and qc:proxy:glass = "solid" (the fallback for a closed
Sphere, authored to say so): both interfaces are traced. The shared builder is
``shots/mirror/shotlib.py``. Run::

    python shots/solid_glass/make_shot.py            # the committed files (256 spp)
    python shots/solid_glass/make_shot.py --spp 32   # quick look
"""

from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("qcusd_shotlib", os.path.join(HERE, "..", "mirror", "shotlib.py"))
lib = importlib.util.module_from_spec(_spec)
sys.modules["qcusd_shotlib"] = lib
_spec.loader.exec_module(lib)

BALL_CENTER = np.array([0.05, 0.30, 0.0])
BALL_RADIUS = 0.30
BALL_IOR = 1.5
#: a real cardboard box (its sun shadow and contact give the shadow model's colours)
BOX_CENTER = np.array([-0.75, 0.22, -0.5])
BOX_HALF = np.array([0.24, 0.22, 0.2])
BOX_YAW = 25.0
CODES = {"b_ball": 2, "c_box": 3}
TORUS_SCALE = 0.6
#: the torus behind the ball: standing (ring facing the camera), centre on the ground line
BEHIND_XZ, BEHIND_YAW = (0.02, -0.9), -8.0
#: the torus beside the ball: lying flat on the ground, to the right and in front
BESIDE_XZ = (0.66, -0.05)
SINK = 0.004


def behind_xform():
    lin = lib.rot_y(BEHIND_YAW) @ lib.rot_x(90.0) * TORUS_SCALE
    pts = lib.SB.torus_mesh()[0] @ lin.T
    return lib.affine(lin, [BEHIND_XZ[0], -pts[:, 1].min() - SINK, BEHIND_XZ[1]])


def beside_xform():
    lin = np.eye(3) * TORUS_SCALE
    pts = lib.SB.torus_mesh()[0] @ lin.T
    return lib.affine(lin, [BESIDE_XZ[0], -pts[:, 1].min() - SINK, BESIDE_XZ[1]])


def box_to_world():
    return lib.affine(lib.rot_y(BOX_YAW) @ np.diag(BOX_HALF), BOX_CENTER)


def config(mi) -> "lib.ShotConfig":
    glass = {"type": "dielectric", "int_ior": BALL_IOR, "ext_ior": 1.0}
    shapes = {
        "b_ball": {"type": "sphere", "center": BALL_CENTER.tolist(), "radius": BALL_RADIUS, "bsdf": glass},
        "c_box": {"type": "cube", "to_world": lib.mi_matrix(mi, box_to_world()),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.52, 0.33, 0.17]}}},
    }
    return lib.ShotConfig(
        name="solid_glass", here=HERE, width=400, height=270,
        eye=np.array([0.35, 0.95, 2.6]), target=np.array([0.05, 0.3, -0.2]),
        sun_elevation=50.0, sun_azimuth=-35.0, sun_diameter=2.0, sun_irradiance=5.0,
        sun_color=np.array([1.0, 0.94, 0.84]), sky_radiance=0.35, sky_color=np.array([0.55, 0.7, 1.0]),
        ground_albedo=np.array([0.42, 0.40, 0.37]), real_shapes=shapes, shape_codes=CODES,
        transparent=("b_ball",),
        object_albedo=np.array([0.10, 0.22, 0.60]), object_xform=behind_xform(),
        extra_object_xforms=(beside_xform(),), spp=256, max_depth=12,
        # the control functions of shots/glass (Ch. 8.2–8.3): the sunlit ground lights the tori's
        # shaded sides
        illumination_low=-0.3, ambient_range=(-1.5, -0.3))


def write_masks(buf, out):
    lib.write_png(os.path.join(out, "ball_mask.png"), lib.mask8(buf["b_ball"]))
    lib.write_png(os.path.join(out, "box_mask.png"), lib.mask8(buf["c_box"]))


def add_proxies(stage, qc, h):
    lib.add_occluder_cube(stage, qc, h, "/World/Proxies/Box", box_to_world(), "./box_mask.png")
    # both interfaces traced (the fallback for a closed Sphere, authored to say so); the thickness
    # is used by the shell model only (a comparison)
    lib.add_glass_sphere(stage, qc, h, "/World/Proxies/Ball", BALL_CENTER, BALL_RADIUS, "./ball_mask.png",
                         ior=BALL_IOR, thickness=2 * BALL_RADIUS, glass=qc.GLASS_SOLID)


def main(argv=None):
    args = lib.parse_args(__doc__, HERE, argv)
    from qcusd.backend import mitsuba

    lib.build(config(mitsuba()), add_proxies, write_masks, spp=args.spp, out=args.out)


if __name__ == "__main__":
    main()
