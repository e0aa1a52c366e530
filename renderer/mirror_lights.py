"""Reflected light sources (Akleman Ch. 14): a real flat mirror adds, for the CG object's own
illumination, the mirror image of each light (``qc:render:mirrorLights``).

The mirrors are found in the G-buffer: every proxy that receives ``reflection`` and whose
normals are all within :data:`PLANAR_DEGREES` of their mean is a flat mirror, its plane fitted to
its positions (least squares through the centroid along the mean normal). Cylinders and other
curved mirrors are skipped (a curved mirror spreads a light; the book's case is the flat one).

For a light in front of a mirror (a distant light whose direction has n·d > 0; a sphere light
whose centre is on the mirror's front side) the image is the light reflected in the plane:
d′ = d − 2(n·d)n, c′ = c − 2((c − p0)·n)n; cone axes are reflected too. Light from the image
reaches a CG point only through the mirror: the ray toward the image must cross the mirror plane
in front of the point, at a point whose plate pixel belongs to that mirror in the G-buffer, and
nothing (CG casters or proxy mesh) may block it before the plane. Its contribution is added to
its light's t_i with the mirror's ``qc:proxy:reflectance`` as weight: t_i + r·t′_i — the same
light colour model, so the object's Barycentric shading needs no new control colours.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from qcusd.light_kinds import light
from qcusd.values import Camera, GBuffer, Receives

PLANAR_DEGREES = 2.0


@dataclasses.dataclass(frozen=True)
class Mirror:
    proxy_id: int
    normal: np.ndarray      # unit, toward the camera side
    point: np.ndarray       # a point of the plane
    reflectance: float


def find_mirrors(gbuffer: GBuffer) -> list[Mirror]:
    """The flat mirrors of a G-buffer (see the module docstring)."""
    out = []
    pid = np.asarray(gbuffer.proxy_id)
    refl = gbuffer.receives_mask(Receives.REFLECTION)
    for i in np.unique(pid[refl & (pid >= 0)]):
        sel = (pid == i) & refl
        p = np.asarray(gbuffer.position, np.float64)[sel]
        n = np.asarray(gbuffer.normal, np.float64)[sel]
        ok = np.all(np.isfinite(p), axis=1) & np.all(np.isfinite(n), axis=1)
        p, n = p[ok], n[ok]
        if len(p) < 3:
            continue
        m = n.mean(axis=0)
        m /= np.linalg.norm(m)
        if np.degrees(np.arccos(np.clip(n @ m, -1, 1))).max() > PLANAR_DEGREES:
            continue
        r = float(np.median(np.asarray(gbuffer.reflectance)[sel]))
        out.append(Mirror(int(i), m, p.mean(axis=0), r))
    return out


def mirror_image_spec(spec, mirror: Mirror):
    """The LightSpec of a light's image in ``mirror`` (its kind's :meth:`~qcusd.light_kinds.Light.mirrored`,
    named ``<path>@mirror<proxy id>``), or None when the light is behind it."""
    image = light(spec).mirrored(mirror.normal, mirror.point)
    return None if image is None else dataclasses.replace(image, path=f"{spec.path}@mirror{mirror.proxy_id}")


def camera_projection(camera: Camera):
    """(rows of world→camera, fx, fy, cx, cy, perspective) for the traced pixel lookup."""
    w2c = camera.world_to_cam
    return ([[float(v) for v in row] for row in w2c[:3, :4]], float(camera.fx), float(camera.fy),
            float(camera.cx), float(camera.cy), camera.projection == "perspective",
            int(camera.width), int(camera.height))
