#!/usr/bin/env python
"""Build the example shot ``glass`` with its ground truth (Akleman Ch. 7.3–7.4, 15, 16.1).

A real glass sphere — a hollow globe, radius 0.35 m, 12 mm wall, η = 1.5 — rests on grey
ground beside a cardboard box; a small sun and a blue sky light it. The CG object, a blue
torus, stands behind and beside the globe: the truth shows it through the glass (slightly
displaced by the two walls, dimmed by Fresnel toward the rim) and beside it, plus its faint
reflection on the globe and its sun shadow.

Proxies: the ground plane, the box as a masked cube (an occluder and holdout only), the globe
as a masked UsdGeom.Sphere receiving reflection and refraction with qc:proxy:ior = 1.5 and
qc:proxy:thickness = 0.024 (two walls: c·T·0.024 m displaces the refracted ray, Ch. 7.3; c =
N·E is 0 at the silhouette) and qc:proxy:glass = "shell" (hollow: the book's thin-shell model,
not the solid glass a closed Sphere defaults to). The shared builder is ``shots/mirror/shotlib.py``. Run::

    python shots/glass/make_shot.py            # the committed files (256 spp)
    python shots/glass/make_shot.py --spp 32   # quick look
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

GLOBE_CENTER = np.array([0.05, 0.35, 0.0])
GLOBE_RADIUS = 0.35
GLOBE_WALL = 0.012
GLOBE_IOR = 1.5
BOX_CENTER = np.array([-0.85, 0.22, -0.45])
BOX_HALF = np.array([0.28, 0.22, 0.22])
BOX_YAW = 25.0
CODES = {"b_globe": 2, "b_globe_inner": 2, "c_box": 3}
TORUS_TILT, TORUS_YAW, TORUS_XZ, TORUS_SINK = 90.0, -20.0, (0.42, -0.75), 0.004


def torus_xform():
    lin = lib.rot_y(TORUS_YAW) @ lib.rot_x(TORUS_TILT)
    pts = lib.SB.torus_mesh()[0] @ lin.T
    return lib.affine(lin, [TORUS_XZ[0], -pts[:, 1].min() - TORUS_SINK, TORUS_XZ[1]])


def box_to_world():
    return lib.affine(lib.rot_y(BOX_YAW) @ np.diag(BOX_HALF), BOX_CENTER)


def config(mi) -> "lib.ShotConfig":
    glass = {"type": "dielectric", "int_ior": GLOBE_IOR, "ext_ior": 1.0}
    shapes = {
        "b_globe": {"type": "sphere", "center": GLOBE_CENTER.tolist(), "radius": GLOBE_RADIUS, "bsdf": glass},
        # the inner wall: normals flipped, so its exterior is the air inside the globe
        "b_globe_inner": {"type": "sphere", "center": GLOBE_CENTER.tolist(), "radius": GLOBE_RADIUS - GLOBE_WALL,
                          "flip_normals": True, "bsdf": glass},
        "c_box": {"type": "cube", "to_world": lib.mi_matrix(mi, box_to_world()),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.52, 0.33, 0.17]}}},
    }
    return lib.ShotConfig(
        name="glass", here=HERE, width=480, height=320,
        eye=np.array([0.35, 0.95, 2.6]), target=np.array([0.0, 0.3, -0.35]),
        sun_elevation=50.0, sun_azimuth=-35.0, sun_diameter=2.0, sun_irradiance=5.0,
        sun_color=np.array([1.0, 0.94, 0.84]), sky_radiance=0.35, sky_color=np.array([0.55, 0.7, 1.0]),
        ground_albedo=np.array([0.42, 0.40, 0.37]), real_shapes=shapes, shape_codes=CODES,
        transparent=("b_globe", "b_globe_inner"),
        object_albedo=np.array([0.10, 0.22, 0.60]), object_xform=torus_xform(), spp=256, max_depth=12,
        # softer control functions (Ch. 8.2–8.3): the bright sunlit ground lights the torus's
        # shaded side, so its terminator wraps past 90° (cos θ0 = −0.3) and even downward faces
        # keep some ambient (F = 1 from n·n_G ≥ −0.3, 0.42 facing straight down)
        illumination_low=-0.3, ambient_range=(-1.5, -0.3))


def write_masks(buf, out):
    lib.write_png(os.path.join(out, "globe_mask.png"), lib.mask8(buf["b_globe"]))
    lib.write_png(os.path.join(out, "box_mask.png"), lib.mask8(buf["c_box"]))


def add_proxies(stage, qc, h):
    lib.add_occluder_cube(stage, qc, h, "/World/Proxies/Box", box_to_world(), "./box_mask.png")
    # a hollow globe: the book's thin-shell model (a closed Sphere would default to solid glass);
    # the two walls displace the refracted ray by c·T·0.024 m (Ch. 7.3)
    lib.add_glass_sphere(stage, qc, h, "/World/Proxies/Globe", GLOBE_CENTER, GLOBE_RADIUS, "./globe_mask.png",
                         ior=GLOBE_IOR, thickness=2 * GLOBE_WALL, glass=qc.GLASS_SHELL)


def main(argv=None):
    args = lib.parse_args(__doc__, HERE, argv)
    from qcusd.backend import mitsuba

    lib.build(config(mitsuba()), add_proxies, write_masks, spp=args.spp, out=args.out)


if __name__ == "__main__":
    main()
