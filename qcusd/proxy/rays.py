"""Camera rays through plate pixel centres, and the per-pixel quantities derived from them.

Every proxy kind starts from the same rays: the ray of pixel (x, y) passes through the plate
position (x + 0.5, y + 0.5) (DESIGN.md "Conventions"). Both projections of
:class:`~qcusd.values.Camera` are handled, including the book's default parallel projection
``Camera.default`` (orthographic, 1 world unit = 1 pixel, centred on the origin, E = (0, 0, 1)).

All arrays here are float64: the G-buffer is rounded to float32 only when it is assembled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..values import Camera
from ..algebra.vec import dot

__all__ = ["PlateRays", "plate_rays", "view_depth", "pixel_centres", "look_at"]


@dataclass(frozen=True)
class PlateRays:
    """One world-space ray per plate pixel (an internal value of qcusd.proxy, not of values.py).

    ``origin``/``direction`` are (H, W, 3) float64, ``direction`` unit length. ``eye`` is the unit
    eye vector E (from the surface toward the camera) along each ray, i.e. ``-direction``: for
    the orthographic camera it is the constant −forward, for the pinhole it is the direction to
    the camera centre, so it equals ``Camera.view_vectors`` at any point on the ray.
    ``cos_axis`` = dot(direction, camera forward) > 0, the factor turning ray distance t into
    view depth (depth = t · cos_axis, plus the origin's own depth, 0 for both projections).
    """

    camera: Camera
    origin: np.ndarray
    direction: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.origin.shape[:2]

    @property
    def eye(self) -> np.ndarray:
        return -self.direction

    @property
    def cos_axis(self) -> np.ndarray:
        return dot(self.direction, self.camera.forward)

    def point_at(self, t: np.ndarray) -> np.ndarray:
        """World points o + t·d for a (H, W) ray parameter t (NaN/inf propagate)."""
        return self.origin + self.direction * t[..., None]

    def t_of_depth(self, depth: np.ndarray) -> np.ndarray:
        """The ray parameter of the point at view depth ``depth`` on each ray."""
        return depth / self.cos_axis


def pixel_centres(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) continuous plate coordinates px = x + 0.5, py = y + 0.5 of every pixel centre."""
    px, py = np.meshgrid(np.arange(width, dtype=np.float64) + 0.5,
                         np.arange(height, dtype=np.float64) + 0.5)
    return px, py


def plate_rays(camera: Camera) -> PlateRays:
    """The camera ray through every pixel centre of the plate (``Camera.pixel_rays``)."""
    px, py = pixel_centres(camera.width, camera.height)
    o, d = camera.pixel_rays(px, py)
    return PlateRays(camera, np.ascontiguousarray(o), np.ascontiguousarray(d))


def view_depth(camera: Camera, points: np.ndarray) -> np.ndarray:
    """View depth of world points: the distance along the camera's viewing axis (−Z in camera
    space) from the camera centre (perspective) or from the camera plane (orthographic)."""
    p = np.asarray(points, dtype=np.float64)
    return dot(p - camera.position, camera.forward)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """A camera-to-world matrix (4x4, column vectors) at ``eye`` looking at ``target``: camera
    −Z toward the target, +Y as close to ``up`` as possible, +X = Y × Z (right-handed, USD)."""
    eye = np.asarray(eye, np.float64)
    z = eye - np.asarray(target, np.float64)
    z /= np.linalg.norm(z)
    x = np.cross(np.asarray(up, np.float64), z)
    if np.linalg.norm(x) < 1e-12:
        raise ValueError("look_at: up is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m
