"""A light direction in a user's terms: elevation over the ground and azimuth around it.

Elevation is the angle between the direction toward the light and the ground plane (90° =
overhead). Azimuth is measured in the ground plane from the camera's viewing direction projected
onto it (0° = the light is straight ahead of the camera, behind the scene, so the scene is
back-lit; 180° = behind the camera), positive toward the camera's right (90° = light from the
right, shadows fall to the left).
"""

from __future__ import annotations

import numpy as np


def elevation_azimuth(direction, ground_normal, camera_forward, camera_right) -> tuple[float, float]:
    """(elevation, azimuth) in degrees of ``direction`` (toward the light, world) over the plane
    with unit normal ``ground_normal``, the azimuth from ``camera_forward`` toward ``camera_right``
    (both projected into the plane)."""
    n = np.asarray(ground_normal, np.float64)
    n = n / np.linalg.norm(n)
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    elevation = float(np.degrees(np.arcsin(np.clip(d @ n, -1.0, 1.0))))
    f = np.asarray(camera_forward, np.float64)
    f = f - (f @ n) * n
    if np.linalg.norm(f) < 1e-9:  # looking straight down: measure from the camera's up instead
        f = np.cross(n, camera_right)
    f = f / np.linalg.norm(f)
    r = np.cross(f, n)  # the camera's right, in the plane (f, n, r right-handed as x = y × z)
    if np.dot(r, camera_right) < 0:
        r = -r
    flat = d - (d @ n) * n
    if np.linalg.norm(flat) < 1e-12:
        return elevation, 0.0
    azimuth = float(np.degrees(np.arctan2(flat @ r, flat @ f)))
    return elevation, azimuth
