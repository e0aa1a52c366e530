"""The output stage: a frame's AOVs and composite → the multi-part EXR and the preview PNG.

The layers, their channels, precision and lossiness come from the AOV table (:mod:`qcusd.aovs`);
this module turns a frame (qcusd.pipeline.FrameResult and the shot's G-buffer) into images under
the table's names, names them as written (:mod:`qcusd.exr_channels`: RenderVars, light names),
adds the header (:mod:`qcusd.exr_header`), splits them into the EXR's parts (lossy "beauty" /
lossless "data", :func:`qcusd.imageio.write_exr`) and writes the preview.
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
from .exr_channels import VarRequest, channel_names
from .exr_header import FrameInfo, header_attributes
from .imageio import write_exr, write_png
from .values import GBuffer, Receives

if TYPE_CHECKING:
    from .pipeline import FrameResult

#: Channels stored as float32 (all others half).
FULL_FLOAT: tuple[str, ...] = tuple(layer.full_name(c) for layer in _table.LAYERS for c in layer.full_float)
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


def far_value(info: FrameInfo | None) -> float:
    """The depth layer's value where no object is: the plate camera's far clipping distance
    (finite and positive), else :data:`qcusd.aovs.FAR_DEFAULT`."""
    far = info.camera.far if info is not None and info.camera is not None else None
    return float(far) if far is not None and np.isfinite(far) and far > 0 else _table.FAR_DEFAULT


def frame_layers(result: "FrameResult", gbuffer: GBuffer, *, far: float = _table.FAR_DEFAULT) -> dict[str, np.ndarray]:
    """The frame's AOVs and composite as images named by the table (``layer.channel``, index
    names ``shadow.L0``; the composite unprefixed), in table order. The depth layer's
    non-finite pixels (no object) hold ``far``."""
    layers: dict[str, np.ndarray] = {}
    for layer in _table.LAYERS:
        if layer.when == _table.WITH_MIRRORS_OR_GLASS and not _secondary(result, gbuffer):
            continue
        for channels, path in layer.sources():
            img = _resolve(path, result, gbuffer)
            if img is None and layer.when != _table.ALWAYS:
                break  # an optional layer the frame does not have
            if layer.far_background:
                img = np.where(np.isfinite(img), img, np.float32(far)).astype(np.float32)
            if channels == (_table.PER_LIGHT,):
                for i in range(img.shape[0]):
                    layers[layer.full_name(f"L{i}")] = img[i]
            elif len(channels) == 1:
                layers[layer.full_name(channels[0])] = img
            else:
                for c, ch in enumerate(channels):
                    layers[layer.full_name(ch)] = img[..., c]
    return layers


def exr_channels(result: "FrameResult", gbuffer: GBuffer, info: FrameInfo | None = None,
                 requests: tuple[VarRequest, ...] | None = None) -> tuple[dict[str, np.ndarray], tuple, tuple]:
    """The EXR's channels under their written names (:mod:`qcusd.exr_channels`: the RenderVars'
    choice and names, per-light channels under the lights' names), and which of them are
    float32 and which may be lossy (from their table rows, whatever they are called)."""
    layers = frame_layers(result, gbuffer, far=far_value(info))  # result: colour layers already converted
    names = channel_names(list(layers), requests, info.light_names if info is not None else ())
    chosen = {name: layers[key] for name, key in names.items()}
    full = tuple(name for name, key in names.items() if _table.full_float(key))
    lossy = tuple(name for name, key in names.items()
                  if (row := _table.layer_of(key)) is not None and row.lossy and name not in full)
    return chosen, full, lossy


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
                layers: tuple[str, ...] | None = None, info: FrameInfo | None = None,
                requests: tuple[VarRequest, ...] | None = None, colour: OutputColour | None = None) -> list[str]:
    """Write ``<out_dir>/<name>.exr`` (and ``.png``) atomically; returns the paths written.
    ``requests``: a RenderProduct's RenderVars (what to keep and how to name it); ``layers``:
    the same as bare sourceNames; both None = every channel. ``info``: the frame's camera, frame
    rate, shot and light names for the header (:mod:`qcusd.exr_header`). ``colour``: the EXR's
    working space and the preview's view (None: linear Rec.709, the plate's own space)."""
    exr = os.path.join(out_dir, f"{name}.exr")
    t0 = _time.perf_counter()
    colour = colour or OutputColour.from_options()
    # a compositor takes an EXR as scene-linear: the colour layers are, and the header says which space
    meta = {"qcusd:time": float(result.time)}
    meta.update(exr_metadata(colour.working_space, plate_spaces(result.color_space)))
    if info is not None:
        meta.update(header_attributes(info))
    meta.update(metadata or {})
    if requests is None and layers:
        requests = tuple(VarRequest(source) for source in layers)
    chosen, full, lossy = exr_channels(in_working_space(result, colour.working_space), gbuffer, info, requests)
    if not chosen:
        wanted = [r.source for r in requests or ()]
        raise QcusdError(f"the RenderProduct's orderedVars {wanted} name no layer qcusd writes "
                         f"(expected sourceNames like rgba, comp, shadow.L0, ao.A, fresnel.F)")
    write_exr(exr, chosen, compression=compression, full_float=full, metadata=meta, lossy_layers=lossy)
    paths = [exr]
    if preview:
        png = os.path.join(out_dir, f"{name}.png")
        write_preview(result, png, colour)
        paths.append(png)
    result.seconds["write"] = _time.perf_counter() - t0
    return paths


def write_products(result: "FrameResult", gbuffer: GBuffer, stems, requests, *, info: FrameInfo | None = None,
                   compression: str = "dwaa", preview: bool = True, metadata: dict | None = None,
                   colour: OutputColour | None = None) -> list[str]:
    """Write the frame once per RenderProduct: ``stems[i]`` (a path without extension) with the
    RenderVars ``requests[i]`` (None: every channel); every path written, in order."""
    paths: list[str] = []
    for stem, req in zip(stems, requests, strict=True):
        out_dir, name = os.path.split(stem)
        paths += write_frame(result, gbuffer, out_dir, name, compression=compression, preview=preview,
                             metadata=metadata, info=info, requests=req, colour=colour)
    return paths
