"""The plate camera on the Dr.Jit side: Camera.pixel_rays as a traced function, view depth,
and each pixel's footprint cone (for culling primary rays).

``camera_rays`` is the exact formula of :meth:`qcusd.values.Camera.pixel_rays` (same operation
order, float32), so the primary pass and Camera.project agree to float precision.
"""

from __future__ import annotations

import numpy as np

from qcusd.backend import mitsuba
from qcusd.values import Camera
from qcusd.exceptions import RendererParameterError

mi = mitsuba()
import drjit as dr  # noqa: E402


def _rows(m: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(m, dtype=np.float64)]


def camera_rays(camera: Camera, px, py) -> "mi.Ray3f":
    """World-space rays through continuous plate positions (px, py) (Float arrays)."""
    px = mi.Float(px)
    py = mi.Float(py)
    rot = _rows(camera.cam_to_world[:3, :3])
    pos = [float(v) for v in camera.position]
    a = (px - camera.cx) / camera.fx
    b = -(py - camera.cy) / camera.fy
    if camera.projection == "perspective":
        d = mi.Vector3f(
            rot[0][0] * a + rot[0][1] * b - rot[0][2],
            rot[1][0] * a + rot[1][1] * b - rot[1][2],
            rot[2][0] * a + rot[2][1] * b - rot[2][2],
        )
        d = dr.normalize(d)
        o = mi.Point3f(pos[0], pos[1], pos[2])
        o = dr.zeros(mi.Point3f, dr.width(px)) + o
    elif camera.projection == "orthographic":
        o = mi.Point3f(
            rot[0][0] * a + rot[0][1] * b + pos[0],
            rot[1][0] * a + rot[1][1] * b + pos[1],
            rot[2][0] * a + rot[2][1] * b + pos[2],
        )
        f = camera.forward
        d = dr.zeros(mi.Vector3f, dr.width(px)) + mi.Vector3f(float(f[0]), float(f[1]), float(f[2]))
    else:
        raise RendererParameterError(f"Camera.projection must be 'perspective' or 'orthographic', got {camera.projection!r}")
    return mi.Ray3f(o, d)


def view_depth_plane(camera: Camera) -> tuple[tuple[float, float, float], float]:
    """(a, b) with view depth = a·p + b for world points p (Camera.project's depth)."""
    w2c = camera.world_to_cam
    return (float(-w2c[2, 0]), float(-w2c[2, 1]), float(-w2c[2, 2])), float(-w2c[2, 3])


def view_depth(plane, p: "mi.Point3f") -> "mi.Float":
    a, b = plane
    return dr.fma(a[0], p.x, dr.fma(a[1], p.y, dr.fma(a[2], p.z, b)))


def pixel_cones(camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each pixel's bundle of rays as a cone: (apex, axis, half_angle, apex_radius), float64.

    Every ray through a point of the pixel square starts within ``apex_radius`` of ``apex`` and
    has a direction within ``half_angle`` of ``axis`` (the centre ray). Shapes (H, W, 3) and (H, W).
    """
    h, w = camera.height, camera.width
    xs = np.arange(w + 1, dtype=np.float64)
    ys = np.arange(h + 1, dtype=np.float64)
    cx, cy = np.meshgrid(xs, ys)
    oc, dc = camera.pixel_rays(cx, cy)  # corners (H+1, W+1, 3)
    px, py = np.meshgrid(xs[:-1] + 0.5, ys[:-1] + 0.5)
    o, d = camera.pixel_rays(px, py)
    half = np.zeros((h, w))
    rad = np.zeros((h, w))
    for sy, sx in ((0, 0), (0, 1), (1, 0), (1, 1)):
        dcor = dc[sy:sy + h, sx:sx + w]
        ocor = oc[sy:sy + h, sx:sx + w]
        cosang = np.clip(np.sum(dcor * d, axis=-1), -1.0, 1.0)
        half = np.maximum(half, np.arccos(cosang))
        rad = np.maximum(rad, np.linalg.norm(ocor - o, axis=-1))
    return o, d, half, rad
