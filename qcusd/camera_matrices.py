"""The plate camera's ``worldToCamera`` and ``worldToNDC`` matrices as OpenEXR's standard
attributes hold them (Imath M44f, row-vector convention: ``p' = [x, y, z, 1] · M``, then divide
by the fourth coordinate), computed from the plain :class:`qcusd.values.Camera` the renderer
projects with, so the matrices describe exactly the pixels written.

* Camera space is USD's (and Arnold's and Karma's): +X right, +Y up, the camera looks down −Z;
  the camera's transform without scale (as :func:`qcusd.usdgeom.plate_camera` reads it).
* NDC is OpenEXR's (and RenderMan's): (0, 0) the display window's top-left corner, (1, 1) its
  bottom-right, y down; so ``ndc · (width, height)`` is the plate pixel position (pixel centres
  at +0.5). Its z is 0 at the near and 1 at the far clipping distance (perspective: like a
  GL depth buffer, 1 − near/depth scaled; orthographic: linear), for readers that want one.
"""

from __future__ import annotations

import numpy as np

from .values import Camera


def world_to_camera(camera: Camera) -> np.ndarray:
    """(4, 4) float32 row-vector matrix: world → camera space."""
    # C order: the OpenEXR binding copies the buffer as laid out, whatever the strides
    return np.ascontiguousarray(np.linalg.inv(np.asarray(camera.cam_to_world, np.float64)).T, np.float32)


def _depth_rows(near: float, far: float, perspective: bool) -> tuple[float, float]:
    """(a, b) with z_ndc = (a · d + b) / w for view depth d (w = d in perspective, 1 otherwise)."""
    near = max(float(near), 0.0)
    if not (np.isfinite(far) and far > near):
        return (1.0, -near) if perspective else (0.0, 0.0)
    if perspective:  # z_ndc = far / (far − near) · (1 − near / d)
        k = far / (far - near)
        return k, -k * near
    return 1.0 / (far - near), -near / (far - near)


def camera_to_ndc(camera: Camera) -> np.ndarray:
    """(4, 4) float64 column-vector matrix: camera space → homogeneous NDC."""
    w, h = float(camera.width), float(camera.height)
    m = np.zeros((4, 4))
    perspective = camera.projection == "perspective"
    a, b = _depth_rows(camera.near, camera.far, perspective)
    if perspective:  # u = cx + fx·x/d, v = cy − fy·y/d with d = −z
        m[0] = [camera.fx / w, 0.0, -camera.cx / w, 0.0]
        m[1] = [0.0, -camera.fy / h, -camera.cy / h, 0.0]
        m[2] = [0.0, 0.0, -a, b]
        m[3] = [0.0, 0.0, -1.0, 0.0]
    else:  # u = cx + fx·x, v = cy − fy·y
        m[0] = [camera.fx / w, 0.0, 0.0, camera.cx / w]
        m[1] = [0.0, -camera.fy / h, 0.0, camera.cy / h]
        m[2] = [0.0, 0.0, -a, b]
        m[3] = [0.0, 0.0, 0.0, 1.0]
    return m


def world_to_ndc(camera: Camera) -> np.ndarray:
    """(4, 4) float32 row-vector matrix: world → OpenEXR NDC (module docstring)."""
    column = camera_to_ndc(camera) @ np.linalg.inv(np.asarray(camera.cam_to_world, np.float64))
    return np.ascontiguousarray(column.T, np.float32)
