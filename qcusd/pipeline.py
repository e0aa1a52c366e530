"""One frame through proxy → renderer → compositor; the output stage (:mod:`qcusd.output`) writes
its EXR + preview.

Static work (the G-buffer, the proxy mesh and its BVH, compiled kernels) is done once per
shot (per worker) in :class:`ShotContext`; per frame only the CG object's geometry changes.
"""

from __future__ import annotations

import hashlib
import pickle
import time as _time
from dataclasses import dataclass, field, replace

import numpy as np

from .composite import (composite_frame, hidden_colour, object_linear, real_radiance, relit_plate_linear,
                        remove_caustics)
from .exceptions import QcusdError
from .output import write_frame  # noqa: F401  (moved to qcusd.output; benchmarks/render_frame.py imports it here)
from .proxy import build_gbuffer, build_proxy_mesh
from .shot import Frame, Shot
from .values import AOVs, GBuffer, ProxyMesh, Receives
from .vocabulary import ILLUMINATION_FORM_RAY


@dataclass
class FrameResult:
    """Everything one frame produced (arrays at plate resolution)."""

    time: float
    plate: np.ndarray
    aovs: AOVs
    comp: np.ndarray  # (H, W, 4) premultiplied, α = 1
    obj: np.ndarray  # (H, W, 4) premultiplied
    seconds: dict = field(default_factory=dict)
    #: the shot has mirrors or glass (a proxy receiving reflection/refraction): the EXR carries
    #: fresnel.F on every frame of the shot, whether or not that proxy is in view (None: decide
    #: from the frame's G-buffer)
    secondary: bool | None = None
    #: (H, W, 4) the object in real mirrors / through real glass, premultiplied (the compositor's)
    refl: np.ndarray | None = None
    refr: np.ndarray | None = None
    #: (H, W, 3) linear light the object added to the real scene (colour bleeding; the compositor's)
    bleed: np.ndarray | None = None
    #: (H, W, 3) linear light the object gathered from the real scene, filtered as its shading used it
    bounce: np.ndarray | None = None
    #: the plate's declared colour space (qcusd.colour.plate_spaces): comp, obj, refl and refr are
    #: in its space, bounce and bleed in its scene-linear one
    color_space: str = "encoded"


def frame_seed(time: float) -> int:
    """A per-frame seed that depends on the time code only (bit-identical reruns, any order)."""
    digest = hashlib.blake2b(repr(float(time)).encode(), digest_size=4).digest()
    return int.from_bytes(digest, "little")


def _digest(*values) -> str:
    h = hashlib.blake2b(digest_size=16)
    h.update(pickle.dumps(values, protocol=4))
    return h.hexdigest()


def _gbuffer_key(shot: Shot) -> str:
    """What the G-buffer and proxy mesh are made of: the camera and proxies (and the lights
    when a "lightPath" normal map gives each light its own heights, Ch. 7.1)."""
    light_path = any(getattr(p, "normal_positions", "plane") == "lightPath" for p in shot.proxies)
    return _digest(shot.camera, shot.proxies, shot.indexed_lights if light_path else None)


def _renderer_key(shot: Shot) -> str:
    """What the renderer's scenes and light tables are made of, beyond the G-buffer."""
    return _digest(shot.lights)


class ShotContext:
    """What stays the same across a shot's frames: built once per shot (per worker).

    When the shot's camera, proxies, lights, shadow models or materials are animated
    (``Shot.animated``), each frame reads the shot at its own time; the G-buffer and proxy mesh
    are rebuilt when the camera or proxies differ from the frame before, the renderer (proxy
    BVH, light tables) when they or the lights do — a held value costs nothing, and a frame is
    the same whatever was rendered before it. ``time``: the first frame this context will
    render (the static part is built for it; default the shot's first frame)."""

    def __init__(self, shot: Shot, *, spp: int | None = None, time: float | None = None):
        self.shot = shot
        settings = shot.settings
        if spp is not None:
            if spp < 1:
                raise QcusdError(f"--spp {spp}: expected ≥ 1")
            settings = replace(settings, spp=spp)
        self.settings = settings
        self.builds = 0
        self.gbuffer_builds = 0
        first = shot if time is None else shot.at(time)
        self._build(first, gbuffer=True)

    def _build(self, shot: Shot, *, gbuffer: bool) -> None:
        t0 = _time.perf_counter()
        if gbuffer:
            self.gbuffer: GBuffer = build_gbuffer(shot.camera, shot.proxies, lights=shot.indexed_lights)
            self.proxy_mesh: ProxyMesh = build_proxy_mesh(self.gbuffer)
            self.gbuffer_builds += 1
        t1 = _time.perf_counter()
        # the one lazy import: Mitsuba (and the renderer built on it) loads on the first frame to
        # render, so reading and checking shots never pays for it (nor needs an LLVM)
        from .backend import mitsuba

        mitsuba()
        from .renderer import FrameRenderer

        self.renderer = FrameRenderer(shot.camera, self.gbuffer, self.proxy_mesh, shot.lights, self.settings)
        self.static_seconds = {"gbuffer": t1 - t0, "bvh": _time.perf_counter() - t1}
        self.current = shot
        self.keys = (_gbuffer_key(shot), _renderer_key(shot)) if shot.animated else None
        self.builds += 1

    def shot_at(self, time: float) -> Shot:
        """The shot read at ``time``, with the static part rebuilt where it changed."""
        shot = self.shot.at(time)
        if shot is not self.current:
            if shot.animated:
                keys = (_gbuffer_key(shot), _renderer_key(shot))
                if self.keys is None or keys != self.keys:
                    self._build(shot, gbuffer=self.keys is None or keys[0] != self.keys[0])
            self.current = shot
        return shot

    def frame_at(self, time: float) -> Frame:
        """The frame at ``time`` as one plain value (:class:`~qcusd.reading.Frame`: plate pixels,
        CG meshes, no Usd.Stage), with the static part rebuilt where it changed."""
        return self.shot_at(time).frame(time)

    def render(self, time: float) -> FrameResult:
        t0 = _time.perf_counter()
        builds = self.builds
        frame = self.frame_at(time)
        rebuilt = self.builds > builds
        plate = frame.pixels
        meshes = frame.meshes
        t1 = _time.perf_counter()
        # the frame's own materials (their ranges may be time-sampled)
        passes = self.renderer.begin(meshes, [m.illumination_range for m in frame.materials], frame_seed(time),
                                     ambient_ranges=[m.ambient_range for m in frame.materials],
                                     ray_forms=[m.illumination_form == ILLUMINATION_FORM_RAY for m in frame.materials])
        if frame.caustic_free is not None:  # Ch. 17: the CG object's shadow removes existing caustics
            plate = remove_caustics(plate, frame.caustic_free, self.gbuffer, passes.receivers,
                                    frame.plate.caustic_light_index)
        bounce = None
        light_between = self.settings.bounce
        if light_between and any(m.bounce_gain > 0 for m in frame.materials):  # the object gathers the re-lit plate
            bounce = real_radiance(relit_plate_linear(plate, self.gbuffer, passes.receivers, frame.lights,
                                                      frame.shadow_models, frame.proxies,
                                                      color_space=frame.plate.color_space),
                                   self.gbuffer, frame.lights)
        aovs = self.renderer.finish(passes, bounce)
        # the light the shaded object sends to the real scene around it (beyond the book)
        colour, alpha = object_linear(aovs, frame.materials, frame.shadow_models, color_space=frame.plate.color_space)
        bleed = self.renderer.bleed(passes, colour, np.where(alpha > 0, aovs.obj_depth, np.inf),
                                    hidden_colour(colour, alpha, aovs.objlight)) if light_between else None
        t2 = _time.perf_counter()
        result = composite_frame(plate, self.gbuffer, aovs, frame.lights, frame.shadow_models, frame.materials,
                                 frame.proxies, color_space=frame.plate.color_space, bleed=bleed)
        t3 = _time.perf_counter()
        seconds = {"read": t1 - t0, "render": t2 - t1, "composite": t3 - t2}
        if rebuilt:  # an animated camera, proxy or light moved: the read includes the rebuild
            seconds["rebuild"] = sum(self.static_seconds.values())
        secondary = any(int(p.receives) & (int(Receives.REFLECTION) | int(Receives.REFRACTION)) for p in frame.proxies)
        return FrameResult(time, plate, aovs, result.comp, result.obj, seconds, secondary, result.refl, result.refr,
                           result.bleed, result.bounce, frame.plate.color_space)
