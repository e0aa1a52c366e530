"""The output stage: a frame's AOVs and composite → the multi-part EXR and the preview PNG.

The layers, their channels, precision and lossiness come from the AOV table (:mod:`qcusd.aovs`);
this module turns a frame (qcusd.pipeline.FrameResult and the shot's G-buffer) into
``layer.channel`` images, splits them into the EXR's parts (lossy "beauty" / lossless "data",
:func:`qcusd.imageio.write_exr`) and writes the preview.

Colour (:mod:`qcusd.colour`): the colour layers of the AOV table (``Layer.colour``: comp, obj,
refl, refr in the plate's colour space; bounce, bleed in its scene-linear space) are converted
by OCIO to the render's scene-linear working space (:class:`~qcusd.colour.OutputColour`, default linear Rec.709), which
the header names (``chromaticities``, ``oiio:ColorSpace``); the preview is the composite in the
plate's own colour space, or through an OCIO display/view.
"""

from __future__ import annotations

import os
import time as _time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from . import aovs as _table
from .colour import OutputColour, convert, convert_premultiplied, exr_metadata, plate_spaces
from .exceptions import QcusdError
from .imageio import write_exr, write_png
from .values import GBuffer, Receives

if TYPE_CHECKING:
    from .pipeline import FrameResult

#: Channels stored as float32 (all others half).
FULL_FLOAT: tuple[str, ...] = tuple(f"{layer.name}.{c}" for layer in _table.LAYERS for c in layer.full_float)
#: Layers that may take a lossy compression (DWAA); all others are written losslessly.
LOSSY_LAYERS: tuple[str, ...] = tuple(layer.name for layer in _table.LAYERS if layer.lossy)


def _resolve(path: str, result: "FrameResult", gbuffer: GBuffer):
    """The array a table ``source`` path names (``a or b``: b where a is None)."""
    roots = {"aovs": result.aovs, "result": result, "gbuffer": gbuffer}
    value = None
    for alt in path.split(" or "):
        root, _, attr = alt.strip().partition(".")
        value = getattr(roots[root], attr)
        if value is not None:
            break
    return value


def _secondary(result: "FrameResult", gbuffer: GBuffer) -> bool:
    """The shot has mirrors or glass (else: this frame's G-buffer has a reflection/refraction receiver)."""
    if result.secondary is not None:
        return result.secondary
    bits = int(Receives.REFLECTION) | int(Receives.REFRACTION)
    return bool(np.any(np.asarray(gbuffer.receives) & bits))


def frame_layers(result: "FrameResult", gbuffer: GBuffer) -> dict[str, np.ndarray]:
    """The frame's AOVs and composite as ``layer.channel`` images, in table order."""
    layers: dict[str, np.ndarray] = {}
    for layer in _table.LAYERS:
        if layer.when == _table.WITH_MIRRORS_OR_GLASS and not _secondary(result, gbuffer):
            continue
        for channels, path in layer.sources():
            img = _resolve(path, result, gbuffer)
            if img is None and layer.when != _table.ALWAYS:
                break  # an optional layer the frame does not have
            if channels == (_table.PER_LIGHT,):
                for i in range(img.shape[0]):
                    layers[f"{layer.name}.L{i}"] = img[i]
            elif len(channels) == 1:
                layers[f"{layer.name}.{channels[0]}"] = img
            else:
                for c, ch in enumerate(channels):
                    layers[f"{layer.name}.{ch}"] = img[..., c]
    return layers


def in_working_space(result: "FrameResult", working: str) -> "FrameResult":
    """``result`` with the arrays of the table's colour layers (``Layer.colour``) in the
    scene-linear space ``working``: premultiplied points (RGBA) by
    :func:`~qcusd.colour.convert_premultiplied`, colours (RGB) by :func:`~qcusd.colour.convert`,
    from the plate's space (PLATE_COLOUR) or its scene-linear one (LINEAR_LIGHT)."""
    spaces = plate_spaces(result.color_space)
    converted = {}
    for layer in _table.LAYERS:
        if layer.colour is None:
            continue
        src = spaces.plate if layer.colour == _table.PLATE_COLOUR else spaces.light
        for channels, path in layer.sources():
            if channels[:3] != ("R", "G", "B"):
                continue  # obj.Z beside obj.RGBA
            root, _, field = path.partition(".")
            if root != "result" or not field.isidentifier():
                raise ValueError(f"AOV table: colour layer {layer.name} from {path!r} (expected result.<field>)")
            img = getattr(result, field)
            if img is not None:
                converted[field] = (convert_premultiplied if len(channels) == 4 else convert)(img, src, working)
    return replace(result, **converted)


def write_preview(result: "FrameResult", path: str, colour: OutputColour | None = None) -> None:
    """The preview PNG: the composite's colour, in the plate's own colour space (untouched pixels
    equal the plate's) or through ``colour``'s display/view."""
    colour = colour or OutputColour()
    write_png(path, colour.preview(result.comp[..., :3], plate_spaces(result.color_space)))


def write_frame(result: "FrameResult", gbuffer: GBuffer, out_dir: str, name: str, *,
                compression: str = "dwaa", preview: bool = True, metadata: dict | None = None,
                layers: tuple[str, ...] | None = None, colour: OutputColour | None = None) -> list[str]:
    """Write ``<out_dir>/<name>.exr`` (and ``.png``) atomically; returns the paths written.
    ``layers``: the layers/channels to keep (a RenderProduct's orderedVars), None = all;
    ``colour``: the EXR's working space and the preview's view (None: linear Rec.709, the
    plate's own space)."""
    from .batch.naming import keep_layers

    exr = os.path.join(out_dir, f"{name}.exr")
    t0 = _time.perf_counter()
    colour = colour or OutputColour.from_options()
    # a compositor takes an EXR as scene-linear: the colour layers are, and the header says which space
    meta = {"qcusd:time": float(result.time)}
    meta.update(exr_metadata(colour.working_space, plate_spaces(result.color_space)))
    meta.update(metadata or {})
    chosen = keep_layers(frame_layers(in_working_space(result, colour.working_space), gbuffer), layers)
    if not chosen:
        raise QcusdError(f"the RenderProduct's orderedVars {list(layers)} name no layer qcusd writes "
                         f"(expected sourceNames like comp, shadow.L0, ao.A, fresnel.F)")
    write_exr(exr, chosen, compression=compression, full_float=tuple(k for k in chosen if _table.full_float(k)),
              metadata=meta, lossy_layers=LOSSY_LAYERS)
    paths = [exr]
    if preview:
        png = os.path.join(out_dir, f"{name}.png")
        write_preview(result, png, colour)
        paths.append(png)
    result.seconds["write"] = _time.perf_counter() - t0
    return paths
