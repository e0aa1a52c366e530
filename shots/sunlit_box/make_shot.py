#!/usr/bin/env python
"""Build the bundled example shot ``sunlit_box`` with its ground truth.

A synthetic "photograph" (the plate) of a diffuse coloured box standing on textured
paving under a small sun and a blue sky is path-traced with Mitsuba 3; then the same
scene with a tilted green torus (the CG object) is path-traced as the ground truth.
From the scene itself the script derives what a user would otherwise paint by hand:
anti-aliased masks, the plate's own soft sun-shadow mask, rough proxies, and the
control colours of the book's Ch. 9.1 / 12 sampled (5 x 5 averages) from the plate
PNG. Everything is written into this folder as ``shot.usda`` and images.

Deterministic (fixed seeds, fixed sample positions); about two to three minutes on two
cores. Run from anywhere::

    python shots/sunlit_box/make_shot.py            # full quality (the committed files)
    python shots/sunlit_box/make_shot.py --spp 64   # quick look, same files

Conventions (DESIGN.md): Y-up world, 1 unit = 1 m; pixels (x, y) = (column, row) from
the top-left, centres at +0.5; colours stored as plate-encoded floats (8-bit / 255).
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

# --------------------------------------------------------------------------------------
# The scene (all world units; Y up; ground = the plane y = 0)
# --------------------------------------------------------------------------------------

WIDTH, HEIGHT = 640, 360
SUPERSAMPLE = 4                 # masks and sun mask: 4 x 4 sub-pixel centres per pixel
SUN_SAMPLES = 8                 # 8 x 8 stratified directions over the sun's disk
SPP = 1024                      # plate / truth samples per pixel
MAX_DEPTH = 6
SEED_PLATE, SEED_TRUTH, SEED_TEXTURE, SEED_SUN = 11, 11, 7, 5   # same seed: correlated noise

# Camera: a 50 mm lens on a 36 mm wide 16:9 film back (fov_x = 2 atan(18/50) = 39.6 deg),
# 35 deg down toward the box from the front left.
FOCAL_LENGTH = 50.0
H_APERTURE = 36.0
V_APERTURE = H_APERTURE * HEIGHT / WIDTH
FOV_X = math.degrees(2.0 * math.atan(0.5 * H_APERTURE / FOCAL_LENGTH))
CAM_TARGET = np.array([-0.25, 0.22, 0.05])
CAM_DISTANCE = 5.0
CAM_ELEVATION = 35.0            # degrees below the horizon the optical axis looks
CAM_AZIMUTH = -27.0             # degrees from +Z toward +X of the eye around the target
CLIP_NEAR, CLIP_FAR = 0.05, 1000.0

# Sun: 1.8 deg disk, elevation 38 deg, from the left and a little behind; sky: uniform, blue.
SUN_ELEVATION = 38.0
SUN_AZIMUTH = -110.0            # direction TO the sun, degrees from +Z toward +X
SUN_DIAMETER = 1.8              # degrees (the real sun is 0.53; bigger = softer penumbra)
SUN_DISTANCE = 500.0
SUN_COLOR = np.array([1.0, 0.93, 0.82])
SUN_IRRADIANCE = 5.1            # normal irradiance (relative units), times SUN_COLOR
SKY_COLOR = np.array([0.52, 0.68, 1.0])
SKY_RADIANCE = 0.32             # times SKY_COLOR

# Ground: 60 x 60 paving, one 1.5 x 1.5 texture tile = 2 x 2 slabs with grout.
GROUND_SIZE = 60.0
TILE_SIZE = 1.5
TEXTURE_PIXELS = 256
TEXTURE_FILE = "ground_tile.png"

# The real box: 1.0 (x) x 0.6 (y) x 0.8 (z), turned 20 deg about Y, on the ground.
BOX_SIZE = np.array([1.0, 0.6, 0.8])
BOX_CENTER = np.array([0.0, 0.3, 0.0])
BOX_YAW = 20.0
BOX_ALBEDO = np.array([0.52, 0.31, 0.15])   # cardboard

# The CG object: a torus of genus 1, tilted, resting on the ground left of the box.
TORUS_MAJOR, TORUS_MINOR = 0.30, 0.10
TORUS_SEGMENTS = (64, 24)
TORUS_TILT = 55.0               # degrees about the local X axis (0 = lying flat)
TORUS_YAW = -65.0
TORUS_POSITION_XZ = np.array([-1.04, -0.16])
TORUS_SINK = 0.004              # pushed this far into the ground: a contact region
TORUS_ALBEDO = np.array([0.12, 0.45, 0.36])  # jade green

# Rough proxies (what a user would model by eye: a few percent off).
PROXY_GROUND_HEIGHT = 0.012
PROXY_GROUND_TILT = 0.8         # degrees about X
PROXY_BOX_SIZE = BOX_SIZE * np.array([1.04, 0.97, 1.03])
PROXY_BOX_CENTER = np.array([0.025, 0.29, -0.02])
PROXY_BOX_YAW = 21.5

KERNEL = 5

# shape ids in the masks
SKY_ID, GROUND_ID, BOX_ID, TORUS_ID = 0, 1, 2, 3

OUT = {
    "texture": TEXTURE_FILE,
    "plate": "plate.png",
    "truth": "truth.png",
    "ground_mask": "ground_mask.png",
    "box_mask": "box_mask.png",
    "object_mask": "truth_object_mask.png",
    "sun_mask": "sun_shadow_mask.png",
    "usd": "shot.usda",
    "samples": "samples.json",
}


# --------------------------------------------------------------------------------------
# Small math
# --------------------------------------------------------------------------------------

def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def direction(elevation_deg, azimuth_deg):
    """Unit vector with the given elevation above the ground and azimuth from +Z toward +X."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])


def rot_x(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


# The sRGB curves are OCIO's (qcusd.colour), the HSV conversions qcusd's own.
from qcusd.colour import linear_to_srgb as srgb_encode  # noqa: E402
from qcusd.colour import srgb_to_linear as srgb_decode  # noqa: E402
from qcusd.materials.diffuse import hsv_to_rgb, rgb_to_hsv  # noqa: E402
from qcusd.usdgeom import new_shot_stage  # noqa: E402


# --------------------------------------------------------------------------------------
# Derived scene quantities
# --------------------------------------------------------------------------------------

SUN_DIR = direction(SUN_ELEVATION, SUN_AZIMUTH)         # toward the sun
SUN_HALF = math.radians(SUN_DIAMETER / 2.0)
SUN_SOLID_ANGLE = 2.0 * math.pi * (1.0 - math.cos(SUN_HALF))
SUN_RADIANCE = SUN_IRRADIANCE / SUN_SOLID_ANGLE

CAM_EYE = CAM_TARGET + CAM_DISTANCE * direction(CAM_ELEVATION, CAM_AZIMUTH)
BOX_TO_WORLD = affine(rot_y(BOX_YAW) @ np.diag(BOX_SIZE / 2.0), BOX_CENTER)  # from [-1, 1]^3


def camera_frame():
    """(right, up, forward) unit vectors of the camera in world space."""
    forward = unit(CAM_TARGET - CAM_EYE)
    right = unit(np.cross(forward, [0.0, 1.0, 0.0]))
    up = np.cross(right, forward)
    return right, up, forward


def usd_camera_matrix():
    """Camera-to-world 4x4 (column vectors) of the USD camera: looks down -Z, +Y up, +X right."""
    right, up, forward = camera_frame()
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -forward, CAM_EYE
    return m


def project(points):
    """World points -> plate pixel coordinates (x right, y down), the pinhole of both cameras."""
    right, up, forward = camera_frame()
    rel = np.atleast_2d(points) - CAM_EYE
    z = rel @ forward
    tan_half = math.tan(math.radians(FOV_X) / 2.0)
    u = (rel @ right) / (z * tan_half)                      # -1 .. 1 across the width
    v = (rel @ up) / (z * tan_half * HEIGHT / WIDTH)        # -1 .. 1 across the height
    return np.stack([(u + 1) * 0.5 * WIDTH, (1 - v) * 0.5 * HEIGHT], axis=1)


# --------------------------------------------------------------------------------------
# Generated assets: ground texture, torus mesh
# --------------------------------------------------------------------------------------

def periodic_noise(rng, n, cutoff, octave_weights=(1.0,)):
    """Tileable band-limited noise in about [-1, 1] (filtered white noise, FFT => periodic)."""
    out = np.zeros((n, n))
    fy = np.fft.fftfreq(n)[:, None]
    fx = np.fft.fftfreq(n)[None, :]
    f = np.sqrt(fx * fx + fy * fy)
    for k, w in enumerate(octave_weights):
        c = cutoff * (2 ** k)
        spectrum = np.fft.fft2(rng.standard_normal((n, n))) * np.exp(-(f / c) ** 2)
        layer = np.real(np.fft.ifft2(spectrum))
        out += w * layer / (np.abs(layer).max() + 1e-12)
    return out / sum(octave_weights)


def make_texture(path):
    """Write the paving tile (8-bit sRGB PNG); return its mean linear albedo (what Mitsuba sees)."""
    rng = np.random.default_rng(SEED_TEXTURE)
    n = TEXTURE_PIXELS
    base = np.array([0.43, 0.41, 0.375])                    # linear concrete albedo
    tints = np.array([[1.00, 1.00, 1.00], [1.05, 1.02, 0.97],
                      [0.95, 0.96, 1.00], [1.02, 0.99, 0.93]])
    yy, xx = np.mgrid[0:n, 0:n]
    slab = (yy >= n // 2).astype(int) * 2 + (xx >= n // 2).astype(int)
    albedo = base[None, None, :] * tints[slab]
    mottle = periodic_noise(rng, n, 0.03, (1.0, 0.5, 0.25))
    grain = rng.standard_normal((n, n))
    albedo = albedo * (1.0 + 0.10 * mottle + 0.035 * grain)[..., None]
    speck = rng.random((n, n)) < 0.004
    albedo[speck] *= 0.55
    # grout lines (dark, slightly brown) at the tile edges and the middle, 5 px wide
    g = 5
    line = np.zeros((n, n), bool)
    for c in (0, n // 2):
        idx = (np.arange(n) - c + g // 2) % n < g
        line |= idx[None, :] | idx[:, None]
    albedo[line] = np.array([0.20, 0.185, 0.17]) * (1.0 + 0.05 * grain[line])[:, None]
    enc = np.clip(np.round(srgb_encode(np.clip(albedo, 0, 1)) * 255.0), 0, 255).astype(np.uint8)
    write_png(path, enc)
    return srgb_decode(enc / 255.0).reshape(-1, 3).mean(axis=0)


def torus_mesh():
    """Torus around local +Y (lying flat), triangulated: (points, normals, uvs, triangles)."""
    nu, nv = TORUS_SEGMENTS
    u = 2 * np.pi * np.arange(nu) / nu
    v = 2 * np.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = TORUS_MAJOR + TORUS_MINOR * np.cos(vv)
    pts = np.stack([ring * np.cos(uu), TORUS_MINOR * np.sin(vv), ring * np.sin(uu)], -1)
    nrm = np.stack([np.cos(vv) * np.cos(uu), np.sin(vv), np.cos(vv) * np.sin(uu)], -1)
    uv = np.stack([uu / (2 * np.pi), vv / (2 * np.pi)], -1)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a = idx
    b = np.roll(idx, -1, axis=0)
    c = np.roll(np.roll(idx, -1, axis=0), -1, axis=1)
    d = np.roll(idx, -1, axis=1)
    # outward-facing, counter-clockwise seen from outside (right-handed)
    tris = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3),
                           np.stack([a, c, b], -1).reshape(-1, 3)])
    return pts.reshape(-1, 3), nrm.reshape(-1, 3), uv.reshape(-1, 2), tris.astype(np.int32)


def torus_to_world(points_local):
    """The insert's transform: tilt, yaw, then put its lowest point TORUS_SINK into the ground."""
    lin = rot_y(TORUS_YAW) @ rot_x(TORUS_TILT)
    p = points_local @ lin.T
    lift = -p[:, 1].min() - TORUS_SINK
    return affine(lin, [TORUS_POSITION_XZ[0], lift, TORUS_POSITION_XZ[1]])


# --------------------------------------------------------------------------------------
# Image I/O (OpenImageIO)
# --------------------------------------------------------------------------------------

def read_png(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise RuntimeError(f"{path}: cannot read ({oiio.geterror()})")
    px = inp.read_image(oiio.UINT8)
    inp.close()
    return np.asarray(px)


def encode8(linear):
    """Linear radiance -> 8-bit sRGB like a camera JPEG/PNG; the only clamp of the pipeline."""
    return np.clip(np.round(srgb_encode(linear) * 255.0), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------------------
# Mitsuba scene
# --------------------------------------------------------------------------------------

def mitsuba_mesh(mi, name, points, normals, tris, albedo):
    props = mi.Properties()
    props["bsdf"] = mi.load_dict({"type": "diffuse",
                                  "reflectance": {"type": "rgb", "value": albedo.tolist()}})
    mesh = mi.Mesh(name, len(points), len(tris), props=props, has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.ascontiguousarray(points, dtype=np.float32).ravel()
    params["vertex_normals"] = np.ascontiguousarray(normals, dtype=np.float32).ravel()
    params["faces"] = np.ascontiguousarray(tris, dtype=np.uint32).ravel()
    params.update()
    return mesh


def mi_matrix(mi, m):
    return mi.ScalarTransform4f(np.asarray(m, dtype=np.float64).tolist())


def scene_dict(mi, *, with_torus, with_lights=True, spp=SPP, torus=None):
    """The "real" scene (+ the CG torus for the truth). Shape ids: the dict keys' order."""
    gx = GROUND_SIZE / 2.0
    ground_to_world = affine(np.array([[gx, 0, 0], [0, 0, gx], [0, -gx, 0]]), [0, 0, 0])  # z -> +y
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": MAX_DEPTH},
        "sensor": {
            "type": "perspective",
            "fov": FOV_X, "fov_axis": "x",
            "principal_point_offset_x": 0.0, "principal_point_offset_y": 0.0,
            "near_clip": CLIP_NEAR, "far_clip": CLIP_FAR,
            "to_world": mi.ScalarTransform4f().look_at(origin=CAM_EYE.tolist(),
                                                       target=CAM_TARGET.tolist(),
                                                       up=[0.0, 1.0, 0.0]),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "a_ground": {
            "type": "rectangle",
            "to_world": mi_matrix(mi, ground_to_world),
            "bsdf": {"type": "diffuse", "reflectance": {
                "type": "bitmap", "filename": os.path.join(HERE, TEXTURE_FILE),
                "filter_type": "bilinear", "wrap_mode": "repeat",
                "to_uv": mi.ScalarTransform4f().scale([GROUND_SIZE / TILE_SIZE] * 2 + [1.0])}},
        },
        "b_box": {
            "type": "cube",
            "to_world": mi_matrix(mi, BOX_TO_WORLD),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": BOX_ALBEDO.tolist()}},
        },
    }
    if with_torus:
        d["c_torus"] = torus
    if with_lights:
        sun_radius = SUN_DISTANCE * math.tan(SUN_HALF)
        d["sun"] = {"type": "sphere", "center": (SUN_DIR * SUN_DISTANCE).tolist(), "radius": sun_radius,
                    "emitter": {"type": "area",
                                "radiance": {"type": "rgb", "value": (SUN_RADIANCE * SUN_COLOR).tolist()}}}
        d["sky"] = {"type": "constant",
                    "radiance": {"type": "rgb", "value": (SKY_RADIANCE * SKY_COLOR).tolist()}}
    return d


def render_beauty(mi, scene, seed, spp):
    img = mi.render(scene, seed=seed, spp=spp)
    return np.asarray(img, dtype=np.float64)[..., :3]


def shape_ids(mi, scene, si):
    """Per-ray id (SKY/GROUND/BOX/TORUS) from the hit shape."""
    import drjit as dr

    ids = np.zeros(dr.width(si.t), dtype=np.int32)
    valid = np.asarray(si.is_valid(), dtype=bool)
    for shape in scene.shapes():
        code = {"a_ground": GROUND_ID, "b_box": BOX_ID, "torus": TORUS_ID,
                "c_torus": TORUS_ID}.get(shape.id())
        if code is None:
            continue
        hit = np.asarray(si.shape == mi.ShapePtr(shape), dtype=bool) & valid
        ids[hit] = code
    return ids


def primary_rays(mi, sensor, rows):
    """Rays through the sub-pixel centres of the given rows of the SUPERSAMPLE-x image."""
    import drjit as dr

    ws, hs = WIDTH * SUPERSAMPLE, HEIGHT * SUPERSAMPLE
    yy, xx = np.meshgrid(rows, np.arange(ws), indexing="ij")
    pos = mi.Point2f(((xx.ravel() + 0.5) / ws).astype(np.float32),
                     ((yy.ravel() + 0.5) / hs).astype(np.float32))
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    dr.eval(ray)
    return ray


def sun_directions():
    """SUN_SAMPLES^2 stratified, jittered (fixed seed) directions over the sun's disk."""
    rng = np.random.default_rng(SEED_SUN)
    n = SUN_SAMPLES
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = 2 * (i.ravel() + rng.random(n * n)) / n - 1
    b = 2 * (j.ravel() + rng.random(n * n)) / n - 1
    # Shirley-Chiu concentric square -> disk (area preserving, keeps the strata)
    use_a = np.abs(a) > np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(use_a, a, b)
        phi = np.where(use_a, (np.pi / 4) * b / a, np.pi / 2 - (np.pi / 4) * a / b)
    phi = np.where(np.isfinite(phi), phi, 0.0) + np.where(r < 0, np.pi, 0.0)
    theta = SUN_HALF * np.abs(r)          # small cone: angle ~ radius on the disk
    t1 = unit(np.cross(SUN_DIR, [0.0, 0.0, 1.0]))
    t2 = np.cross(SUN_DIR, t1)
    dirs = (np.cos(theta)[:, None] * SUN_DIR
            + np.sin(theta)[:, None] * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2))
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def geometry_buffers(mi, scene_plate, scene_truth, scene_vis):
    """Sub-pixel hits of plate and truth, downsampled to plate resolution.

    Returns a dict of plate-resolution arrays: coverage per id (plate and truth), the
    sun-visible fraction (plate), the ground's texture albedo, the world position and the
    box face label (per-pixel majority) used to choose sample pixels.
    """
    import drjit as dr

    S, W, H = SUPERSAMPLE, WIDTH, HEIGHT
    hs = H * S
    sensor = scene_plate.sensors()[0]
    ground = [s for s in scene_plate.shapes() if s.id() == "a_ground"][0]
    dirs = sun_directions()
    n_sun = len(dirs)
    box_inv = np.linalg.inv(BOX_TO_WORLD)

    ids_p = np.zeros((hs, W * S), np.int32)
    ids_t = np.zeros((hs, W * S), np.int32)
    vis = np.ones((hs, W * S), np.float32)
    alb = np.zeros((hs, W * S, 3), np.float32)
    pos = np.zeros((hs, W * S, 3), np.float32)
    face = np.full((hs, W * S), -1, np.int8)        # box face: 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z
    rows_per_chunk = 32
    for r0 in range(0, hs, rows_per_chunk):
        rows = np.arange(r0, min(hs, r0 + rows_per_chunk))
        ray = primary_rays(mi, sensor, rows)
        si = scene_plate.ray_intersect(ray)
        ids = shape_ids(mi, scene_plate, si)
        ids_p[rows] = ids.reshape(len(rows), -1)
        si_t = scene_truth.ray_intersect(ray)
        ids_t[rows] = shape_ids(mi, scene_truth, si_t).reshape(len(rows), -1)
        p = np.stack([np.asarray(c) for c in si.p], -1)
        pos[rows] = p.reshape(len(rows), -1, 3)
        # the ground's texture albedo at the hit
        refl = ground.bsdf().eval_diffuse_reflectance(si)
        a = np.stack([np.asarray(c) for c in refl], -1)
        a[ids != GROUND_ID] = 0.0
        alb[rows] = a.reshape(len(rows), -1, 3)
        # box face from the hit point in the box's [-1, 1]^3 frame
        lp = (p - BOX_TO_WORLD[:3, 3]) @ box_inv[:3, :3].T
        ax = np.abs(lp).argmax(axis=1)
        f = ax * 2 + (lp[np.arange(len(lp)), ax] < 0)
        f = np.array([0, 1, 2, 3, 4, 5])[f]
        f[ids != BOX_ID] = -1
        face[rows] = f.reshape(len(rows), -1)
        # sun visibility: SUN_SAMPLES^2 shadow rays from every surface hit
        surf = np.flatnonzero(ids > 0)
        if len(surf):
            acc = np.zeros(len(surf), np.float32)
            sub = dr.gather(type(si), si, mi.UInt32(surf.astype(np.uint32)))
            for k in range(n_sun):
                dvec = mi.Vector3f(*[float(c) for c in dirs[k]])
                sray = sub.spawn_ray(dvec)
                blocked = scene_vis.ray_test(sray)
                acc += 1.0 - np.asarray(blocked, dtype=np.float32)
            vflat = np.ones(len(ids), np.float32)
            vflat[surf] = acc / n_sun
            vis[rows] = vflat.reshape(len(rows), -1)

    def down(a):
        sh = a.shape
        return a.reshape(H, S, W, S, *sh[2:]).mean(axis=(1, 3))

    out = {
        "cov_ground": down((ids_p == GROUND_ID).astype(np.float64)),
        "cov_box": down((ids_p == BOX_ID).astype(np.float64)),
        "cov_torus_truth": down((ids_t == TORUS_ID).astype(np.float64)),
        "sun": down(vis.astype(np.float64)),
        "albedo": down(alb.astype(np.float64)),
        "pos": down(pos.astype(np.float64)),
    }
    for k, name in enumerate(["px", "nx", "py", "ny", "pz", "nz"]):
        out[f"cov_face_{name}"] = down((face == k).astype(np.float64))
    return out


# --------------------------------------------------------------------------------------
# Control colours (Ch. 9.1): 5 x 5 averages of the plate PNG at chosen pixels
# --------------------------------------------------------------------------------------

def window_all(cond, k=KERNEL):
    """True at (y, x) where cond holds on the whole k x k window centred there."""
    h = k // 2
    c = np.pad(cond, h, constant_values=False)
    out = np.ones_like(cond, dtype=bool)
    for dy in range(k):
        for dx in range(k):
            out &= c[dy:dy + cond.shape[0], dx:dx + cond.shape[1]]
    return out


def window_mean(img, k=KERNEL):
    h = k // 2
    pad = [(h, h), (h, h)] + [(0, 0)] * (img.ndim - 2)
    c = np.pad(img, pad, mode="edge")
    acc = np.zeros_like(img, dtype=np.float64)
    for dy in range(k):
        for dx in range(k):
            acc += c[dy:dy + img.shape[0], dx:dx + img.shape[1]]
    return acc / (k * k)


def kernel_color(plate8, xy, k=KERNEL):
    """The n x n average around pixel (x, y), in plate-encoded units (8-bit / 255)."""
    x, y = xy
    h = k // 2
    return plate8[y - h:y + h + 1, x - h:x + h + 1, :3].reshape(-1, 3).mean(axis=0) / 255.0


def box_footprint_distance(pos):
    """Distance on the ground (xz) from each world point to the box's footprint."""
    inv = np.linalg.inv(rot_y(BOX_YAW))
    rel = (pos - BOX_CENTER) @ inv.T
    dx = np.maximum(np.abs(rel[..., 0]) - BOX_SIZE[0] / 2, 0)
    dz = np.maximum(np.abs(rel[..., 2]) - BOX_SIZE[2] / 2, 0)
    return np.hypot(dx, dz)


def choose_samples(buf, plate8, ground_albedo):
    """Pick the sample pixels a careful user would: inside one region, away from edges and
    grout (texture albedo within a few percent of the mean), in full sun or full umbra."""
    lum_w = np.array([0.2126, 0.7152, 0.0722])
    full_ground = buf["cov_ground"] > 0.999
    lit = buf["sun"] > 0.999
    umbra = buf["sun"] < 0.001
    a_rel = (buf["albedo"] @ lum_w) / (ground_albedo @ lum_w)
    albedo_ok = window_all(np.abs(a_rel - 1.0) < 0.08)
    dist = box_footprint_distance(buf["pos"])
    plate_lum = window_mean(plate8[..., :3].astype(np.float64) / 255.0) @ lum_w
    yy, xx = np.mgrid[0:HEIGHT, 0:WIDTH]
    a_err = np.abs(window_mean(a_rel) - 1.0)
    torus_far = ~window_all(buf["cov_torus_truth"] == 0.0, 41)  # near the CG object (truth)

    def pick(cands, score, what):
        if not cands.any():
            raise RuntimeError(f"no pixel qualifies for {what}")
        s = np.where(cands, score, np.inf)
        y, x = np.unravel_index(np.argmin(s), s.shape)
        return int(x), int(y)

    picks = {}
    g_lit = window_all(full_ground & lit) & albedo_ok
    # (a) ground lit (t = 1, a = 1): 0.9 to 1.6 m from the box, centre-ish of the frame
    c = g_lit & (dist > 0.9) & (dist < 1.6) & ~torus_far & (yy > 60) & (yy < 300)
    picks["ground_lit"] = pick(c, a_err + 0.002 * np.abs(xx - WIDTH / 2) / 10, "ground lit")
    g_umbra = window_all(full_ground & umbra)
    # (b) ground in the box's sun shadow far from the contact (t = 0, a = 1)
    c = g_umbra & albedo_ok
    picks["ground_shadow"] = pick(c, -dist + 0.5 * a_err, "ground shadow")
    # (c) ground contact (t = 0, a = 0): darkest umbra window next to the box
    c = g_umbra & (dist < 0.06) & window_all(np.abs(a_rel - 1.0) < 0.15)
    picks["ground_contact"] = pick(c, plate_lum, "ground contact")

    for face in ("px", "nx", "py", "pz", "nz"):
        buf[f"full_{face}"] = window_all(buf[f"cov_face_{face}"] > 0.999)
    # box faces: which visible faces are sunlit / in shadow
    faces = {}
    for face in ("px", "nx", "py", "pz", "nz"):
        full = buf[f"full_{face}"]
        if full.sum() < 50:
            continue
        faces[face] = (float(np.median(buf["sun"][full])), int(full.sum()))
    box_top = "py"
    lit_side = max((f for f in faces if f != box_top and faces[f][0] > 0.99),
                   key=lambda f: faces[f][1])
    shadow_side = max((f for f in faces if f != box_top and faces[f][0] < 0.01),
                      key=lambda f: faces[f][1])

    def face_center_pick(face, cond, what, prefer_low=False):
        full = buf[f"full_{face}"] & window_all(cond)
        ys, xs = np.nonzero(full)
        cx, cy = xs.mean(), ys.mean()
        if prefer_low:
            score = -yy + 0.2 * np.abs(xx - cx)
        else:
            score = np.hypot(xx - cx, yy - cy)
        return pick(full, score, what)

    picks["box_top_lit"] = face_center_pick(box_top, lit, "box top lit")
    picks["box_side_lit"] = face_center_pick(lit_side, lit, "box side lit")
    picks["box_side_shadow"] = face_center_pick(shadow_side, umbra, "box side shadow")
    # box contact: the darkest window low on the shaded side (where it meets its shadow)
    full = buf[f"full_{shadow_side}"] & window_all(umbra)
    ys, xs = np.nonzero(full)
    low = full & (yy >= np.percentile(ys, 85))
    picks["box_contact"] = pick(low, plate_lum, "box contact")

    colors = {k: kernel_color(plate8, v) for k, v in picks.items()}
    return picks, colors, {"lit_side": lit_side, "shadow_side": shadow_side, "faces": faces}


def object_material(colors, ground_albedo):
    """Ch. 9.3 multiplication method from the ground's C(1,1), C(0,1), C(0,0).

    The shot composites in linear light (qc:colorSpace = "linear"), so the multiplication by
    C_m (a ratio of linear albedos) happens on the decoded colours; the results are stored
    re-encoded, like every colour sampled from the plate (the compositor decodes them).
    """
    from qcusd.colour import linear_to_srgb, srgb_to_linear  # OCIO's sRGB curves

    cm = TORUS_ALBEDO / ground_albedo
    lit, shadow, contact = (srgb_to_linear(np.asarray(colors[k], np.float64))
                            for k in ("ground_lit", "ground_shadow", "ground_contact"))
    c11 = lit * cm
    c01 = shadow * cm
    # C'(0,0): keep the contact colour's HSV value V (the darkest colour of the plate must
    # not get darker), take the hue and saturation of C(0,0) * C_m (Ch. 9.3 allows it)
    _, _, v0 = rgb_to_hsv(contact)
    hm, sm, _ = rgb_to_hsv(contact * cm)
    c00 = hsv_to_rgb(hm, sm, v0)
    c10 = c11 - c01 + c00                      # the dummy, Ch. 9.2
    enc = lambda c: np.asarray(linear_to_srgb(c), np.float64)  # noqa: E731
    return {"C_m": cm, "c11": enc(c11), "c01": enc(c01), "c10": enc(c10), "c00": enc(c00)}


# --------------------------------------------------------------------------------------
# USD (through the typed layer qcusd.schema)
# --------------------------------------------------------------------------------------

def write_usd(path, *, picks, colors, material, torus_local, torus_xform, ground_albedo):
    import qcusd  # noqa: F401  (registers the schemas before any stage exists)
    from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade, Vt
    from qcusd import schema as qc

    def gf_matrix(m):
        return Gf.Matrix4d(np.asarray(m, dtype=float).T.tolist())   # USD: row vectors

    def c3(c):
        return Gf.Vec3f(*[float(v) for v in c])

    def px(xy):
        return Gf.Vec2i(int(xy[0]), int(xy[1]))

    stage, world = new_shot_stage(path, "sunlit_box: a diffuse cardboard box on paving in sunlight, a green "
                                        "torus to insert. Generated by make_shot.py (CC0).", fps=24)
    layer = stage.GetRootLayer()

    # camera: the Mitsuba sensor (pinhole, fov_x from focal / horizontal aperture, centred)
    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(FOCAL_LENGTH)
    cam.CreateHorizontalApertureAttr(H_APERTURE)
    cam.CreateVerticalApertureAttr(V_APERTURE)
    cam.CreateHorizontalApertureOffsetAttr(0.0)
    cam.CreateVerticalApertureOffsetAttr(0.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(CLIP_NEAR, CLIP_FAR))
    cam.CreateFStopAttr(0.0)
    cam.AddTransformOp().Set(gf_matrix(usd_camera_matrix()))

    plate = qc.Plate.Define(stage, "/World/Plate")
    plate.CreateFileAttr(Sdf.AssetPath("./" + OUT["plate"]))
    plate.CreateColorSpaceAttr(qc.COLOR_SPACE_LINEAR)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])

    for scope in ("/World/Lights", "/World/ShadowModels", "/World/Proxies", "/World/Looks",
                  "/Render", "/Render/Products", "/Render/Vars"):
        UsdGeom.Scope.Define(stage, scope)

    # lights
    sun = UsdLux.DistantLight.Define(stage, "/World/Lights/Sun")
    z = SUN_DIR                                   # the light shines along its local -Z
    x = unit(np.cross([0.0, 1.0, 0.0], z))
    y = np.cross(z, x)
    sun.AddTransformOp().Set(gf_matrix(affine(np.stack([x, y, z], 1), [0, 0, 0])))
    sun.CreateAngleAttr(SUN_DIAMETER)
    sun.CreateIntensityAttr(float(SUN_IRRADIANCE))
    sun.CreateColorAttr(c3(SUN_COLOR))
    sun_qc = qc.LightAPI.Apply(sun.GetPrim())
    sun_qc.CreateIndexAttr(0)
    sun_qc.CreateShadowMaskAttr(Sdf.AssetPath("./" + OUT["sun_mask"]))

    sky = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    sky.CreateIntensityAttr(float(SKY_RADIANCE))
    sky.CreateColorAttr(c3(SKY_COLOR))
    sky_qc = qc.LightAPI.Apply(sky.GetPrim())
    sky_qc.CreateGroundNormalAttr(Gf.Vec3f(0.0, 1.0, 0.0))

    # shadow models (one per region: ground; box = the faces the new shadow can fall on)
    def shadow_model(name, c0, c1, p0, p1, ca, pa, region):
        sm = qc.ShadowModel.Define(stage, f"/World/ShadowModels/{name}")
        sm.CreateLightsRel().SetTargets([sun.GetPath()])
        sm.CreateColorsAttr(Vt.Vec3fArray([c3(c0), c3(c1)]))
        sm.CreatePixelsAttr(Vt.Vec2iArray([px(p0), px(p1)]))
        sm.CreateKernelAttr(KERNEL)
        sm.CreateAmbientColorAttr(c3(ca))
        sm.CreateAmbientPixelAttr(px(pa))
        sm.CreateRegionAttr(Sdf.AssetPath("./" + region))
        return sm

    sm_ground = shadow_model("Ground", colors["ground_shadow"], colors["ground_lit"],
                             picks["ground_shadow"], picks["ground_lit"],
                             colors["ground_contact"], picks["ground_contact"], OUT["ground_mask"])
    sm_box = shadow_model("Box", colors["box_side_shadow"], colors["box_side_lit"],
                          picks["box_side_shadow"], picks["box_side_lit"],
                          colors["box_contact"], picks["box_contact"], OUT["box_mask"])
    sm_box.GetPrim().SetCustomDataByKey("qcusd:boxTopLit", c3(colors["box_top_lit"]))
    sm_box.GetPrim().SetCustomDataByKey("qcusd:boxTopLitPixel", px(picks["box_top_lit"]))

    # rough proxies: masked-3D (the masks, not the geometry, decide the edges)
    ground = UsdGeom.Plane.Define(stage, "/World/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.y)
    ground.CreateWidthAttr(40.0)
    ground.CreateLengthAttr(40.0)
    ground.AddTransformOp().Set(gf_matrix(affine(rot_x(PROXY_GROUND_TILT), [0, PROXY_GROUND_HEIGHT, 0])))
    box = UsdGeom.Cube.Define(stage, "/World/Proxies/Box")
    box.CreateSizeAttr(1.0)
    box.AddTransformOp().Set(gf_matrix(affine(rot_y(PROXY_BOX_YAW) @ np.diag(PROXY_BOX_SIZE),
                                              PROXY_BOX_CENTER)))
    # The ground is unmasked (its 40 x 40 extent covers the view) and below the box's layer:
    # where the rough box's geometry misses a pixel its mask covers, the ground receives instead
    # of nothing (a masked pixel with no proxy would not get the new shadow).
    for prim, mask, layer_id, sm in ((ground, None, 0, sm_ground),
                                     (box, OUT["box_mask"], 1, sm_box)):
        UsdGeom.Imageable(prim).CreatePurposeAttr(UsdGeom.Tokens.guide)
        p = qc.ProxyAPI.Apply(prim.GetPrim())
        if mask:
            p.CreateMaskAttr(Sdf.AssetPath("./" + mask))
        p.CreateLayerAttr(layer_id)
        p.CreateReceivesAttr(Vt.TokenArray([qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
        p.CreateShadowModelRel().SetTargets([sm.GetPath()])

    # the CG object
    obj = UsdGeom.Xform.Define(stage, "/World/Torus")
    obj.AddTransformOp().Set(gf_matrix(torus_xform))
    ins = qc.InsertAPI.Apply(obj.GetPrim())
    ins.CreateCastsShadowsAttr(True)
    pts, nrm, uv, tris = torus_local
    mesh = UsdGeom.Mesh.Define(stage, "/World/Torus/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tris.ravel().astype(np.int32)))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(nrm.astype(np.float32)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    mesh.CreateDoubleSidedAttr(False)
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray.FromNumpy(uv.astype(np.float32)))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, pts.min(axis=0))),
                                         Gf.Vec3f(*map(float, pts.max(axis=0)))]))
    mesh.CreateDisplayColorAttr(Vt.Vec3fArray([c3(srgb_encode(TORUS_ALBEDO))]))

    mat = UsdShade.Material.Define(stage, "/World/Looks/TorusDiffuse")
    bm = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    bm.CreateModelAttr(qc.MODEL_DIFFUSE)
    for key in ("c00", "c01", "c10", "c11"):
        getattr(bm, f"Create{key.capitalize()}Attr")(c3(material[key]))
    # Ch. 9.1 / Table 9.1: C(1,1) was sampled on the lit ground, whose cos θ = n_L·n_ground is
    # not 1; the book puts cos θ1 at the sampled region's value so that t = 1 there.
    cos_ground = float(np.dot(SUN_DIR, [0.0, 1.0, 0.0]))
    bm.CreateIlluminationRangeAttr(Gf.Vec2f(0.0, cos_ground))
    bm.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)  # Ch. 5: brighter than the sample facing the sun
    mat.GetPrim().SetCustomDataByKey("qcusd:albedo", c3(TORUS_ALBEDO))
    mat.GetPrim().SetCustomDataByKey("qcusd:groundMeanAlbedo", c3(ground_albedo))
    mat.GetPrim().SetCustomDataByKey("qcusd:Cm", c3(material["C_m"]))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)

    author_render_settings(stage, cam, WIDTH, HEIGHT, "sunlit_box")
    stage.SetMetadata("customLayerData", {"qcusd:generator": "shots/sunlit_box/make_shot.py"})
    layer.Save()
    return stage


# --------------------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spp", type=int, default=SPP, help=f"samples per pixel (default {SPP})")
    ap.add_argument("--out", default=HERE, help="output folder (default: this folder)")
    args = ap.parse_args(argv)
    t0 = time.time()
    out = lambda key: os.path.join(args.out, OUT[key])  # noqa: E731
    os.makedirs(args.out, exist_ok=True)

    from qcusd.backend import mitsuba

    mi = mitsuba()
    ground_albedo = make_texture(os.path.join(HERE, TEXTURE_FILE))
    if os.path.abspath(args.out) != HERE:
        make_texture(out("texture"))
    print(f"ground mean albedo (linear) {np.round(ground_albedo, 4)}")

    pts, nrm, uv, tris = torus_mesh()
    xform = torus_to_world(pts)
    pts_w = pts @ xform[:3, :3].T + xform[:3, 3]
    nrm_w = nrm @ xform[:3, :3].T
    torus = mitsuba_mesh(mi, "torus", pts_w, nrm_w, tris, TORUS_ALBEDO)

    scene_plate = mi.load_dict(scene_dict(mi, with_torus=False, spp=args.spp))
    scene_truth = mi.load_dict(scene_dict(mi, with_torus=True, spp=args.spp, torus=torus))

    t = time.time()
    plate = render_beauty(mi, scene_plate, SEED_PLATE, args.spp)
    write_png(out("plate"), encode8(plate))
    print(f"plate {time.time() - t:.1f}s")
    t = time.time()
    truth = render_beauty(mi, scene_truth, SEED_TRUTH, args.spp)
    write_png(out("truth"), encode8(truth))
    print(f"truth {time.time() - t:.1f}s")

    t = time.time()
    scene_vis = mi.load_dict(scene_dict(mi, with_torus=False, with_lights=False, spp=1))
    buf = geometry_buffers(mi, scene_plate, scene_truth, scene_vis)
    write_png(out("ground_mask"), mask8(buf["cov_ground"]))
    write_png(out("box_mask"), mask8(buf["cov_box"]))
    write_png(out("object_mask"), mask8(buf["cov_torus_truth"]))
    write_png(out("sun_mask"), mask16(buf["sun"]))
    print(f"masks + sun mask {time.time() - t:.1f}s")

    plate8 = read_png(out("plate"))
    picks, colors, sides = choose_samples(buf, plate8, ground_albedo)
    material = object_material(colors, ground_albedo)
    write_usd(out("usd"), picks=picks, colors=colors, material=material,
              torus_local=(pts, nrm, uv, tris), torus_xform=xform, ground_albedo=ground_albedo)

    report = {
        "pixels": {k: list(v) for k, v in picks.items()},
        "colors": {k: np.round(v, 4).tolist() for k, v in colors.items()},
        "colors_8bit": {k: np.round(v * 255, 1).tolist() for k, v in colors.items()},
        "material": {k: np.round(v, 4).tolist() for k, v in material.items()},
        "box_faces": {"lit_side": sides["lit_side"], "shadow_side": sides["shadow_side"],
                      "median_sun_visibility_and_pixels": sides["faces"]},
        "ground_mean_albedo": np.round(ground_albedo, 4).tolist(),
        "camera": {"eye": np.round(CAM_EYE, 5).tolist(), "target": CAM_TARGET.tolist(),
                   "fov_x_deg": FOV_X, "focal_length": FOCAL_LENGTH,
                   "horizontal_aperture": H_APERTURE, "vertical_aperture": V_APERTURE,
                   "clipping_range": [CLIP_NEAR, CLIP_FAR]},
        "sun_direction": np.round(SUN_DIR, 5).tolist(),
        "spp": args.spp,
    }
    with open(out("samples"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    print(json.dumps(report, indent=2))
    print(f"wall time {time.time() - t0:.1f}s")


if __name__ == "__main__":
    main()
