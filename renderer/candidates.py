"""Which pixels each pass traces: the receivers of the G-buffer, culled against the CG object's
bounding sphere (:mod:`.culling`). Static data (per-pixel light cones, tiles, the camera's pixel
cones) is built once per shot; per frame only the sphere changes.
"""

from __future__ import annotations

import numpy as np

from qcusd.values import Camera

from .bounds import Sphere
from .camera_rays import pixel_cones
from .culling import Tiles, cone_may_hit_sphere, near_sphere
from .gbuffer_arrays import GBufferArrays
from .lights import ShotLights


class Candidates:
    def __init__(self, camera: Camera, gbuffer: GBufferArrays, lights: ShotLights, cull: bool = True):
        self.camera = camera
        self.g = gbuffer
        self.lights = lights
        self.cull = cull
        g = gbuffer
        rec, amb = g.shadow_receivers, g.ambient_receivers
        if cull:
            # each light's shadow rays start at its own positions (they differ only on Ch. 7.1
            # "lightPath" normal maps)
            shared = Tiles(rec, camera.width, g.position[rec], g.rho[rec])
            self._light_cones, self._shadow_tiles = [], []
            for i, m in enumerate(lights.models):
                p = g.shadow_position(i, rec)
                self._light_cones.append(m.direction_cone(p, g.rho[rec]))
                self._shadow_tiles.append(shared if g.light_slot is None else Tiles(rec, camera.width, p, g.rho[rec]))
            self._tile_light_cones = [m.direction_cone(t.center, t.radius)
                                      for m, t in zip(lights.models, self._shadow_tiles)]
            self._ao_tiles = Tiles(amb, camera.width, g.position[amb], g.rho[amb])
        self._pixel_cones = None
        self._pixel_tiles = None

    def shadow_pairs(self, casters: Sphere) -> tuple[np.ndarray, np.ndarray]:
        """(pixel, light) pairs whose light cone may meet the casters' sphere, light-major."""
        g, rec = self.g, self.g.shadow_receivers
        pix, lit = [], []
        for i in range(self.lights.count):
            if self.cull:
                t = self._shadow_tiles[i]
                axis, half = self._tile_light_cones[i]
                sub = t.members(cone_may_hit_sphere(t.center, axis, half, casters.center,
                                                    casters.radius + t.radius))
                axis, half = self._light_cones[i]
                sub = sub[cone_may_hit_sphere(g.shadow_position(i, rec[sub]), axis[sub], half[sub],
                                              casters.center, casters.radius + g.rho[rec[sub]])]
                sel = rec[sub]
            else:
                sel = rec
            pix.append(sel)
            lit.append(np.full(len(sel), i, np.uint32))
        if not pix:
            return np.zeros(0, np.int64), np.zeros(0, np.uint32)
        return np.concatenate(pix), np.concatenate(lit)

    def ao_pixels(self, casters: Sphere, radius: float) -> np.ndarray:
        """Ambient receivers within ``radius`` (+ footprint) of the casters' sphere."""
        g, amb = self.g, self.g.ambient_receivers
        if not self.cull:
            return amb
        t = self._ao_tiles
        sub = t.members(near_sphere(t.center, casters, radius + t.radius))
        return amb[sub[near_sphere(g.position[amb[sub]], casters, radius + g.rho[amb[sub]])]]

    def object_pixels(self, bounds: Sphere) -> np.ndarray:
        """Pixels whose bundle of camera rays may meet the object's sphere."""
        h, w = self.camera.height, self.camera.width
        if not self.cull:
            return np.arange(h * w)
        if self._pixel_cones is None:
            o, d, half, rad = pixel_cones(self.camera)
            self._pixel_cones = (o.reshape(-1, 3), d.reshape(-1, 3), half.ravel(), rad.ravel())
            self._pixel_tiles = Tiles(np.arange(h * w), w, self._pixel_cones[0], self._pixel_cones[3],
                                      self._pixel_cones[1], self._pixel_cones[2])
        o, d, half, rad = self._pixel_cones
        t = self._pixel_tiles
        sub = t.members(cone_may_hit_sphere(t.center, t.axis, t.half, bounds.center, bounds.radius + t.radius))
        return sub[cone_may_hit_sphere(o[sub], d[sub], half[sub], bounds.center, bounds.radius + rad[sub])]
