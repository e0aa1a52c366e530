"""FrameRenderer: one shot's static scene (G-buffer, proxy BVH, lights, compiled kernels) and a
``render()`` per frame that only moves the CG object (DESIGN.md "Data flow", "AOVs").

Passes, each one Dr.Jit kernel over its candidate pixels (culled with the CG object's bounding
sphere; ``cull=False`` traces every receiving pixel and gives bit-identical results):

1. ``shadow`` (n, H, W) — :mod:`.shadow_pass`
2. ``ao`` (H, W) — :mod:`.ao_pass`
3. the object's primary pass (obj_alpha, obj_depth, obj_material, objlight, objlight_a: the AOV
   table's ``qcusd.aovs.SAMPLES``) — :mod:`.object_pass` driving the ``qc_aov`` integrator
   (:mod:`.aov_integrator`)
4. / 5. reflection and refraction (refl_hits, refr_hits; fresnel, thickness) for receivers with
   ``reflection`` / ``refraction`` — :mod:`.secondary_pass`, the same ``qc_aov`` at the secondary
   hit (the compositor shades them into refl.RGBA / refr.RGBA)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from qcusd.aovs import SAMPLES
from qcusd.backend import mitsuba
from qcusd.values import AOVs, Camera, CGMesh, GBuffer, LightSpec, ProxyMesh, RealRadiance, ReceiverPasses, RenderSettings

from . import aov_integrator  # noqa: F401  (registers qc_aov)
from .ao_pass import trace_ao
from .bleed_pass import trace_bleed
from .camera_rays import view_depth_plane
from .candidates import Candidates
from .gbuffer_arrays import GBufferArrays
from .lights import LightModel, shot_lights
from .mirror_lights import camera_projection, find_mirrors, mirror_image_spec
from .object_pass import trace_object
from .rng import (
    PASS_AO,
    PASS_AO_UNDER,
    PASS_BLEED,
    PASS_OBJECT,
    PASS_REFLECT,
    PASS_REFRACT,
    PASS_SHADOW,
    PASS_SHADOW_UNDER,
    stream_key,
)
from .secondary_pass import SecondaryPass
from .scenes import CGScenes, FrameGeometry, ProxyScene
from .shadow_pass import ShadowKernel

mi = mitsuba()

from qcusd.vocabulary import MAX_SAMPLES  # noqa: E402  (stratum permutations use 32-bit a·k)
from qcusd.exceptions import RendererParameterError

#: the most rays per receiver pixel of the bleed pass (its light is smooth; the ambient pass has the
#: shot's qc:render:aoSamples)
BLEED_SAMPLES = 16
#: the object pass's per-pixel outputs, stored in AOVs (the AOV table's qc_aov samples with a pixel value)
OBJECT_AOVS = tuple(s for s in SAMPLES if s.key is not None)


def _check_settings(s: RenderSettings) -> None:
    for name in ("shadow_samples", "ao_samples", "spp"):
        v = getattr(s, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0 or v > MAX_SAMPLES:
            raise RendererParameterError(f"RenderSettings.{name} must be an integer in [0, {MAX_SAMPLES}], got {v!r}")
    if s.spp < 1:
        raise RendererParameterError(f"RenderSettings.spp must be >= 1, got {s.spp!r}")
    if not (float(s.ao_radius) >= 0.0) or not np.isfinite(s.ao_radius):
        raise RendererParameterError(f"RenderSettings.ao_radius must be finite and >= 0, got {s.ao_radius!r}")


def _ranges_per_shape(shape_material: np.ndarray, ranges) -> np.ndarray:
    """(cos θ0, cos θ1) per shape from its material (−1 → (−1, 1))."""
    table = np.asarray(ranges, dtype=np.float64).reshape(-1, 2) if len(ranges) else np.zeros((0, 2))
    bad = ~(table[:, 0] <= table[:, 1])
    if np.any(bad):
        m = int(np.flatnonzero(bad)[0])
        raise RendererParameterError(f"illumination_ranges[{m}] = {tuple(table[m])}: need cos θ0 <= cos θ1")
    out = np.tile(np.array([-1.0, 1.0]), (len(shape_material), 1))
    for s, m in enumerate(shape_material):
        if m >= len(table):
            raise RendererParameterError(f"CGMesh.material {m} has no entry in illumination_ranges "
                             f"(length {len(table)})")
        if m >= 0:
            out[s] = table[m]
    return out


@dataclass
class FramePasses:
    """A frame between :meth:`FrameRenderer.begin` and :meth:`FrameRenderer.finish`."""

    geo: FrameGeometry
    shape_range: np.ndarray
    shape_ray: np.ndarray | None
    ao_radius: float
    frame_seed: int
    stats: dict
    started: float
    receivers: ReceiverPasses


class FrameRenderer:
    """Renders the AOVs of one shot, frame by frame.

    ``FrameRenderer(camera, gbuffer, proxy_mesh, lights, settings, cull=True)`` builds the static
    part once; ``render(meshes, illumination_ranges, frame_seed, ambient_ranges=None)`` renders
    one frame. ``illumination_ranges[m]`` / ``ambient_ranges[m]`` are (cos θ0, cos θ1) of material
    m's lights / hemispherical light (CGMesh.material; −1 or None → (−1, 1)).
    """

    def __init__(self, camera: Camera, gbuffer: GBuffer, proxy_mesh: ProxyMesh | None,
                 lights: list[LightSpec], settings: RenderSettings, *, cull: bool = True):
        _check_settings(settings)
        if tuple(gbuffer.shape) != (camera.height, camera.width):
            raise RendererParameterError(f"GBuffer shape {tuple(gbuffer.shape)} does not match the camera "
                             f"({camera.height}, {camera.width})")
        t0 = time.perf_counter()
        self.camera = camera
        self.settings = settings
        self.cull = bool(cull)
        self.lights = shot_lights(lights)
        self.gbuffer = GBufferArrays(gbuffer)
        self.proxy = ProxyScene(proxy_mesh)
        self.cg = CGScenes()
        self.candidates = Candidates(camera, self.gbuffer, self.lights, self.cull)
        # the under layer at anti-aliased mask edges gets its own shadow and ambient passes
        self.under = self.under_candidates = None
        if gbuffer.under is not None:
            self.under = GBufferArrays(gbuffer.under)
            self.under_candidates = Candidates(camera, self.under, self.lights, self.cull)
        self._shadow_kernel = ShadowKernel(self.lights)
        ao_per_sample = -(-settings.ao_samples // settings.spp) if settings.ao_samples > 0 else 0
        self.integrator = mi.load_dict({"type": "qc_aov", "ao_samples": int(ao_per_sample)})
        self.mirrors = []
        mirror_cfg = None
        if getattr(settings, "mirror_lights", False):
            self.mirrors = find_mirrors(gbuffer)
            images = []
            for i, model in enumerate(self.lights.models):
                for m in self.mirrors:
                    spec = mirror_image_spec(model.spec, m)
                    if spec is not None:
                        images.append((i, LightModel(spec, ground_normal=self.lights.ground_normal), m))
            mirror_cfg = (images, camera_projection(camera), np.asarray(gbuffer.proxy_id))
            self.mirror_images = images
        self.integrator.configure(lights=self.lights, proxy_scene=self.proxy.scene,
                                  depth_plane=view_depth_plane(camera), mirror_lights=mirror_cfg)
        self.secondary = SecondaryPass(camera, gbuffer, self.gbuffer)
        self.projection = camera_projection(camera)
        self.setup_seconds = time.perf_counter() - t0

    @property
    def shape(self) -> tuple[int, int]:
        return self.camera.height, self.camera.width

    # ------------------------------------------------------------------ one frame

    def render(self, meshes: list[CGMesh], illumination_ranges: list[tuple[float, float]],
               frame_seed: int = 0, *, ambient_ranges: list[tuple[float, float]] | None = None,
               ray_forms: list[bool] | None = None) -> AOVs:
        """One frame's AOVs, without bounce light (:meth:`begin` then :meth:`finish`)."""
        return self.finish(self.begin(meshes, illumination_ranges, frame_seed, ambient_ranges=ambient_ranges,
                                      ray_forms=ray_forms))

    def begin(self, meshes: list[CGMesh], illumination_ranges: list[tuple[float, float]],
              frame_seed: int = 0, *, ambient_ranges: list[tuple[float, float]] | None = None,
              ray_forms: list[bool] | None = None) -> "FramePasses":
        """The frame's receiver passes (shadow, ao and their under layers): what the real scene's
        new light depends on. ``ray_forms[m]``: material m has the "ray" illumination form."""
        h, w = self.shape
        n = self.lights.count
        stats: dict = {"width": w, "height": h, "lights": n, "cull": self.cull}
        t_frame = time.perf_counter()

        t0 = time.perf_counter()
        geo = self.cg.update(list(meshes))
        if ambient_ranges is None:
            ambient_ranges = [(-1.0, 1.0)] * len(illumination_ranges)
        shape_range = np.concatenate([_ranges_per_shape(geo.shape_material, illumination_ranges),
                                      _ranges_per_shape(geo.shape_material, ambient_ranges)], axis=1)
        shape_ray = None
        if ray_forms is not None and any(ray_forms):
            forms = np.asarray(list(ray_forms) + [False], dtype=bool)  # material −1 → the trailing False
            m = np.asarray(geo.shape_material, dtype=np.int64)
            shape_ray = forms[np.where((m >= 0) & (m < len(forms) - 1), m, len(forms) - 1)]
        s = self.settings
        casters = geo.bounds_casters
        if s.ao_radius > 0:
            ao_radius = float(s.ao_radius)
        else:
            ao_radius = 2.0 * casters.radius if not casters.empty else 0.0
        stats.update(scene_update_seconds=time.perf_counter() - t0, scene_rebuilt=geo.rebuilt,
                     ao_radius=ao_radius)

        shadow = self._shadow(geo, frame_seed, stats)
        ao = self._ao(geo, ao_radius, frame_seed, stats)
        shadow_under = ao_under = None
        if self.under is not None:
            shadow_under = self._shadow(geo, frame_seed, stats, self.under, self.under_candidates,
                                        PASS_SHADOW_UNDER, "shadow_under").reshape(n, h, w)
            ao_under = self._ao(geo, ao_radius, frame_seed, stats, self.under, self.under_candidates,
                                PASS_AO_UNDER, "ao_under").reshape(h, w)
        return FramePasses(geo, shape_range, shape_ray, ao_radius, frame_seed, stats, t_frame,
                           ReceiverPasses(shadow.reshape(n, h, w), ao.reshape(h, w), shadow_under, ao_under))

    def finish(self, frame: "FramePasses", bounce: RealRadiance | None = None) -> AOVs:
        """The object's passes (its primary pass, reflection, refraction) after :meth:`begin`;
        ``bounce``: the real scene's light for the object's bounce rays (None = no bounce.RGB)."""
        h, w = self.shape
        n = self.lights.count
        stats = frame.stats
        bounce_cfg = None
        if bounce is not None:
            bounce_cfg = (bounce.image, bounce.ground, self.projection)
        args = (frame.geo, frame.shape_range, frame.ao_radius, frame.frame_seed, stats)
        obj = self._object(*args, shape_ray=frame.shape_ray, bounce=bounce_cfg)
        refl = self._secondary("reflection", PASS_REFLECT, *args, shape_ray=frame.shape_ray, bounce=bounce_cfg)
        refr = self._secondary("refraction", PASS_REFRACT, *args, shape_ray=frame.shape_ray, bounce=bounce_cfg)

        total = time.perf_counter() - frame.started
        stats["total_seconds"] = total
        stats["rays"] = (stats["shadow_rays"] + stats["ao_rays"] + stats["object_rays"]
                         + stats["reflection_rays"] + stats["refraction_rays"]
                         + stats.get("shadow_under_rays", 0) + stats.get("ao_under_rays", 0))
        stats["rays_per_s"] = stats["rays"] / total if total > 0 else 0.0
        fields = {a.field: obj[a.key].reshape((n, h, w) if a.per_light else (h, w, len(a.channels)) if a.channels
                                              else (h, w)) for a in OBJECT_AOVS}
        if bounce is None:
            fields["bounce"] = None
        rec = frame.receivers
        return AOVs(shadow=rec.shadow, ao=rec.ao, **fields,
                    refl_hits=refl, refr_hits=refr,
                    fresnel=self.secondary.fresnel, thickness=self.secondary.thickness,
                    shadow_under=rec.shadow_under, ao_under=rec.ao_under, stats=stats)

    def bleed(self, frame: "FramePasses", colour: np.ndarray, depth: np.ndarray, hidden) -> np.ndarray | None:
        """Pass 6 (:mod:`.bleed_pass`, beyond the book): the light (H, W, 3) the object sends to
        the ambient receivers near it, from its straight linear ``colour`` (H, W, 3) and view
        ``depth`` (H, W) as the compositor shaded them, ``hidden`` for the points the camera does
        not see: (3,), or (unlit, lit) colours (2, 3) chosen by whether the point faces a light. None when nothing can receive it (no casters, no ambient samples)."""
        t0 = time.perf_counter()
        s = self.settings
        geo, radius, stats = frame.geo, frame.ao_radius, frame.stats
        out = None
        sel = np.zeros(0, np.int64)
        n_rays = min(s.ao_samples, BLEED_SAMPLES)
        if n_rays > 0 and geo.scene_casters is not None and radius > 0:
            h, w = self.shape
            out = np.zeros((h * w, 3), np.float32)
            sel = self.candidates.ao_pixels(geo.bounds_casters, radius)
            # only where the ambient pass's rays met the object: elsewhere it covers less than one
            # of qc:render:aoSamples cosine-weighted rays, and its light is negligible
            sel = sel[frame.receivers.ao.reshape(-1)[sel] < 1.0]
            if len(sel):
                out[sel] = trace_bleed(geo.scene_casters, n_rays, radius,
                                       stream_key(s.seed, frame.frame_seed, PASS_BLEED), self.gbuffer.dr(), sel,
                                       colour, depth, hidden, self.projection, view_depth_plane(self.camera),
                                       self.lights.models)
            out = out.reshape(h, w, 3)
        stats["bleed_pixels"] = int(len(sel))
        self._stat(stats, "bleed", time.perf_counter() - t0, n_rays * len(sel))
        return out

    # ------------------------------------------------------------------ the passes

    def _shadow(self, geo: FrameGeometry, frame_seed: int, stats: dict, arrays=None, candidates=None,
                pass_id: int = PASS_SHADOW, name: str = "shadow") -> np.ndarray:
        t0 = time.perf_counter()
        s = self.settings
        arrays = self.gbuffer if arrays is None else arrays
        candidates = self.candidates if candidates is None else candidates
        shadow = np.ones((self.lights.count, arrays.height * arrays.width), np.float32)
        pix = np.zeros(0, np.int64)
        rays = 0
        if self.lights.count and s.shadow_samples > 0 and geo.scene_casters is not None:
            pix, lit = candidates.shadow_pairs(geo.bounds_casters)
            if len(pix):
                shadow[lit, pix], rays = self._shadow_kernel.trace(
                    geo.scene_casters, s.shadow_samples, stream_key(s.seed, frame_seed, pass_id),
                    arrays.dr(), pix, lit, adaptive=s.adaptive, shape=(arrays.height, arrays.width))
        stats[f"{name}_pixels"] = int(len(np.unique(pix)))
        stats[f"{name}_pairs"] = int(len(pix))
        self._stat(stats, name, time.perf_counter() - t0, rays)
        return shadow

    def _ao(self, geo: FrameGeometry, radius: float, frame_seed: int, stats: dict, arrays=None, candidates=None,
            pass_id: int = PASS_AO, name: str = "ao") -> np.ndarray:
        t0 = time.perf_counter()
        s = self.settings
        arrays = self.gbuffer if arrays is None else arrays
        candidates = self.candidates if candidates is None else candidates
        ao = np.ones(arrays.height * arrays.width, np.float32)
        sel = np.zeros(0, np.int64)
        if s.ao_samples > 0 and geo.scene_casters is not None and radius > 0:
            sel = candidates.ao_pixels(geo.bounds_casters, radius)
            if len(sel):
                ao[sel] = trace_ao(geo.scene_casters, s.ao_samples, radius,
                                   stream_key(s.seed, frame_seed, pass_id), arrays.dr(), sel)
        stats[f"{name}_pixels"] = int(len(sel))
        self._stat(stats, name, time.perf_counter() - t0, s.ao_samples * len(sel))
        return ao

    def _object(self, geo: FrameGeometry, shape_range: np.ndarray, ao_radius: float,
                frame_seed: int, stats: dict, *, shape_ray=None, bounce=None) -> dict:
        t0 = time.perf_counter()
        n, size = self.lights.count, self.gbuffer.height * self.gbuffer.width
        out = {a.key: np.full((n, size) if a.per_light else (size, len(a.channels)) if a.channels else size,
                              a.miss, a.dtype) for a in OBJECT_AOVS}
        rays, pixels = 0, np.zeros(0, np.int64)
        if geo.scene_all is not None:
            pixels = self.candidates.object_pixels(geo.bounds_all)
            if len(pixels):
                self.integrator.set_frame(geo.scene_casters, geo.shape_material, shape_range, ao_radius,
                                          shape_ray, bounce)
                s = self.settings
                res, rays = trace_object(self.integrator, geo.scene_all, self.camera, s.spp,
                                         stream_key(s.seed, frame_seed, PASS_OBJECT), self.gbuffer.dr(),
                                         pixels, n)
                for a in OBJECT_AOVS:
                    if a.per_light:
                        for i in range(n):
                            out[a.key][i, pixels] = res[a.key][i]
                    else:
                        out[a.key][pixels] = res[a.key]
        stats["object_pixels"] = int(len(pixels))
        self._stat(stats, "object", time.perf_counter() - t0, rays)
        return out

    def _secondary(self, kind: str, pass_id: int, geo: FrameGeometry, shape_range: np.ndarray,
                   ao_radius: float, frame_seed: int, stats: dict, *, shape_ray=None, bounce=None):
        t0 = time.perf_counter()
        s = self.settings
        hits, st = None, {"pixels": 0, "rays": 0}
        if geo.scene_all is not None:
            self.integrator.set_frame(geo.scene_casters, geo.shape_material, shape_range, ao_radius, shape_ray, bounce)
            hits, st = self.secondary.trace(kind, self.integrator, geo.scene_all, self.proxy.scene, geo.bounds_all,
                                            s.spp, stream_key(s.seed, frame_seed, pass_id), self.lights.count)
        stats[f"{kind}_pixels"] = st["pixels"]
        self._stat(stats, kind, time.perf_counter() - t0, st["rays"])
        return hits

    @staticmethod
    def _stat(stats: dict, name: str, seconds: float, rays: int) -> None:
        stats[f"{name}_seconds"] = seconds
        stats[f"{name}_rays"] = int(rays)
        stats[f"{name}_rays_per_s"] = rays / seconds if seconds > 0 else 0.0
