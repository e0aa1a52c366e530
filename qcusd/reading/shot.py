"""The shot as read: :class:`Shot` (every per-kind value, the frame range and every problem),
and :func:`read_stage`, which reads a stage at one time through the per-kind modules in a fixed
order (so problems are listed in the same order every time).

``read_shot(path)`` opens the stage (:mod:`qcusd.reading.layers`) and returns a Shot with every
problem found on the way (``Shot.problems``); ``open_shot`` does the same but raises
:class:`~qcusd.exceptions.ShotError` on the first problem, for the commands that render. Both
also take a ``Usd.Stage`` a host has open (saved or not, :mod:`qcusd.reading.memory`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .. import schema as qc
from ..exceptions import RenderError, ShotError
from ..frames import FrameRange, frame_label
from ..limits import MAX_PRIMS
from ..problems import Problems
from ..values import (Camera, CGMesh, LightSpec, MaterialSpec, ProxySpec, RenderProduct, RenderSettings,
                      ShadowModelSpec)
from .camera import read_camera
from .context import ReadContext
from .files import shot_files
from .frame import Frame
from .layers import open_stage
from .memory import name_of_file, stage_label, stage_name
from .lights import LightViews, read_lights
from .metadata import check_stage_metadata, read_frames, time_code_range
from .objects import CGObject, MeshMaterials, read_meshes, read_objects
from .plate import Plate, read_plate_prim
from .proxies import read_proxies
from .settings import product_problems, read_product, read_settings
from .shadow_models import note_unused_lights, read_shadow_model
from .validation import check_properties

from pxr import Usd  # noqa: E402  (after qcusd registers schemas)


@dataclass
class Shot(LightViews):
    """Everything a frame needs, read from one stage at ``time``; the stage itself stays with
    the shot for time-dependent reads. :meth:`frame` gives one frame as a plain value (a
    :class:`~qcusd.reading.frame.Frame`, no Usd.Stage inside) — what the pipeline renders."""

    path: str
    name: str
    plate: Plate | None
    camera: Camera | None
    proxies: list[ProxySpec]
    lights: list[LightSpec]
    shadow_models: list[ShadowModelSpec]
    materials: list[MaterialSpec]
    objects: list[CGObject]
    settings: RenderSettings
    frames: FrameRange
    problems: Problems
    stage: Usd.Stage | None = field(default=None, repr=False)
    material_of_mesh: dict[str, MeshMaterials] = field(default_factory=dict)
    #: prims of the camera, proxies and lights whose transform or attributes are time-sampled
    animated: list[str] = field(default_factory=list)
    #: the time code the camera, proxies, lights, shadow models and materials were read at
    time: float = 1.0
    #: the properties the first read found of the wrong type or outside their domain (it checks
    #: every time sample once per shot; a read at another time reuses this instead)
    checked: frozenset | None = field(default=None, repr=False)
    #: the UsdRender.Product that names the outputs (qcusd.batch.naming), or None
    product: RenderProduct | None = None
    #: targets of UsdRender ``products``/``orderedVars`` of the wrong kind, as messages
    #: (reported by ``check`` and ``render`` where they check the outputs, not by the reader)
    product_problems: list[str] = field(default_factory=list)
    #: the stage's authored (startTimeCode, endTimeCode); None when it has none
    time_code_range: tuple[float, float] | None = None

    def read_at(self, time: float) -> "Shot":
        """The shot read at ``time`` with every problem collected (``qcusd check``); the shot
        itself when nothing is animated."""
        if not self.animated or float(time) == self.time or self.stage is None:
            return self
        return read_stage(self.stage, self.path, time=float(time), checked=self.checked, name=self.name)

    def at(self, time: float) -> "Shot":
        """The shot with its camera, proxies and lights (and everything else) read at ``time``;
        the shot itself when none of them is animated. Raises ShotError on the first problem at
        that time (a NaN transform on one frame, a missing mask of a sequence)."""
        shot = self.read_at(time)
        if shot is not self:
            shot.problems.raise_first(f"at frame {float(time):g}")
        return shot

    def time_code(self, time: float) -> Usd.TimeCode:
        # Always a numeric time code: it returns held/interpolated time samples and, where an
        # attribute has none, its default (Usd.TimeCode.Default() would ignore time samples).
        return Usd.TimeCode(time)

    def cg_meshes(self, time: float) -> list[CGMesh]:
        """The CG object's triangulated world-space meshes at ``time`` (visible ones only)."""
        return read_meshes(self.stage, self.objects, self.material_of_mesh, time)

    def frame(self, time: float) -> Frame:
        """The frame at ``time`` as one plain value (no Usd.Stage inside): the shot read at that
        time (:meth:`at`: ShotError on its first problem), the plate (and its caustic-free plate)
        decoded (ImageError), the CG meshes read. A mesh with NaN/inf points at that time is a RenderError (the frame
        fails; the others render)."""
        shot = self.at(time)
        pixels = shot.plate.pixels(time)
        meshes = shot.cg_meshes(time)
        for m in meshes:
            if not np.all(np.isfinite(m.points)):
                raise RenderError(f"<{m.path}>.points: NaN/inf at time {time:g} (expected finite positions)")
        caustic_free = shot.plate.caustic_free_pixels()
        return Frame(float(time), shot.plate, pixels, shot.camera, shot.proxies, shot.lights, shot.shadow_models,
                     shot.materials, meshes, shot.settings, shot.animated, caustic_free)

    def files(self) -> tuple[list[str], list[str]]:
        """(layer identifiers, asset files) the shot depends on (:func:`qcusd.reading.files.shot_files`)."""
        return shot_files(self.stage, self.plate)

    def frame_name(self, time: float) -> str:
        """The frame's default output stem: ``<shot>.<frame>``."""
        return f"{self.name}.{frame_label(time)}"


def open_shot(source: "str | os.PathLike | Usd.Stage", *, name: str | None = None) -> Shot:
    """Read a shot and raise ShotError naming the first problem, if there is any."""
    shot = read_shot(source, name=name)
    shot.problems.raise_first()
    return shot


def read_shot(source: "str | os.PathLike | Usd.Stage", *, name: str | None = None) -> Shot:
    """Read a shot, collecting every problem instead of stopping at the first. ``source``: the
    shot's file, opened safely (:func:`~qcusd.reading.layers.open_stage`), or a stage a host has
    open, read as it is now (unsaved edits included). ``name``: the shot's name (default: from
    its file, or from an in-memory root layer's display name)."""
    if isinstance(source, Usd.Stage):
        return read_stage(source, stage_label(source), name=name or stage_name(source))
    if not isinstance(source, (str, os.PathLike)):
        raise ShotError(f"{source!r}: expected a USD shot's path or a Usd.Stage")
    path = os.fspath(source)
    return read_stage(open_stage(path), path, name=name)


def read_stage(stage: Usd.Stage, path: str, *, time: float | None = None, checked: frozenset | None = None,
               name: str | None = None) -> Shot:
    """The shot on ``stage`` (``path``: its file, for messages and its name) read at ``time``
    (default: its first frame). ``checked``: what a first read found (see ``Shot.checked``);
    without it every property is validated, at every time sample. ``name``: the shot's name
    (default: from ``path``)."""
    problems = Problems()
    ctx = ReadContext(stage, path, read_frames(stage, path, problems), problems, time=time, checked=checked)
    prims = []
    for p in ctx.stage.Traverse():
        prims.append(p)
        if len(prims) > MAX_PRIMS:
            ctx.problems.add(ctx.path, None, f"more than {MAX_PRIMS} prims (expected a shot of at most "
                                             f"{MAX_PRIMS}: plate, camera, proxies, lights and CG objects)")
            prims = prims[:0]
            break
    if ctx.checked is None:  # time-independent (every sample): once per shot, not per frame
        check_stage_metadata(ctx)
        check_properties(ctx, prims)
    plate = read_plate_prim(ctx, prims)
    camera = read_camera(ctx, plate)
    shadow_model_prims = [p for p in prims if qc.ShadowModel(p)]
    sm_index = {str(p.GetPath()): i for i, p in enumerate(shadow_model_prims)}
    lights = read_lights(ctx, prims)
    shadow_models = [read_shadow_model(ctx, p, lights) for p in shadow_model_prims]
    note_unused_lights(ctx, lights, shadow_models)
    proxies = read_proxies(ctx, prims, camera, sm_index)
    materials, objects, mat_of_mesh = read_objects(ctx, prims, sm_index)
    settings = read_settings(ctx, prims)
    name = name or name_of_file(ctx.path)
    return Shot(ctx.path, name, plate, camera, proxies, lights, shadow_models, materials, objects,
                settings, ctx.frames, ctx.problems, ctx.stage, mat_of_mesh, ctx.animated, ctx.time,
                frozenset(ctx.bad_attrs), read_product(stage), product_problems(stage), time_code_range(stage))
