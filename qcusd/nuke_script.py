"""A Nuke script (.nk) that breaks a qcusd EXR out into its comp tree: a Read of the frame, the
composite into rgba, a Shuffle2 per light putting that light's shadow visibility into rgb, and a
chain of Merge2 multiplies of them — every light's new shadow as one matte — plus a Read of the plate.

The tree is built from the EXR's own channel names (read from its header with OpenImageIO), so
it follows whatever the file holds: ``comp.R…`` or an unprefixed ``R,G,B,A`` composite, per-light
layers named ``shadow.L0`` or after the UsdLux light (``shadow.Sun``). Node syntax: Nuke 12.1+
(Shuffle2, Merge2); channel names in Nuke are the EXR's ``layer.channel``, with R/G/B/A read as
red/green/blue/alpha.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import OpenImageIO as oiio

from .exceptions import ImageError
from .imageio import image_info

#: the layer whose channels are per-light (one channel per light: L0…, or the light's name)
SHADOW_LAYER = "shadow"
_NUKE_RGBA = {"R": "red", "G": "green", "B": "blue", "A": "alpha"}
_NAME = re.compile(r"[^A-Za-z0-9_]")


@dataclass(frozen=True)
class ExrLayout:
    """What the script needs from the EXR: its channel names (every part) and its size."""

    path: str
    channels: tuple[str, ...]
    width: int
    height: int


def exr_layout(path: str) -> ExrLayout:
    """The channel names of every part of an EXR (OpenImageIO's subimages), from its header;
    ImageError naming the file when it is no readable image."""
    info = image_info(path)  # exists, is an image, within the size limits
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise ImageError(f"{path}: not a readable image ({oiio.geterror().strip() or 'unknown format'})")
    channels: list[str] = []
    try:
        if inp.format_name() != "openexr":
            raise ImageError(f"{path}: is {inp.format_name()} (expected an EXR that qcusd render wrote)")
        sub = 0
        while inp.seek_subimage(sub, 0):
            channels += [c for c in inp.spec().channelnames if c not in channels]
            sub += 1
    finally:
        inp.close()
    return ExrLayout(path, tuple(channels), info.width, info.height)


def nuke_channel(name: str) -> str:
    """An EXR channel as Nuke names it: R/G/B/A become red/green/blue/alpha in every layer
    (``R`` → ``rgba.red``, ``obj.R`` → ``obj.red``, ``ao.A`` → ``ao.alpha``), an unprefixed ``Z``
    is ``depth.Z``; other channels keep their name (``shadow.L0``, ``fresnel.F``)."""
    layer, _, channel = name.rpartition(".")
    if not layer:
        if channel in _NUKE_RGBA:
            return f"rgba.{_NUKE_RGBA[channel]}"
        return "depth.Z" if channel == "Z" else f"other.{channel}"
    return f"{layer}.{_NUKE_RGBA.get(channel, channel)}"


#: layers every Nuke script knows; any other layer of the EXR is declared with add_layer
_BUILTIN_LAYERS = ("rgba", "depth", "other", "forward", "backward", "mask", "rotopaint_mask", "motion")


def custom_layers(channels: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """The EXR's layers Nuke does not know, each with its channels (Nuke-named), file order."""
    layers: dict[str, list[str]] = {}
    for c in channels:
        full = nuke_channel(c)
        layer = full.split(".", 1)[0]
        if layer not in _BUILTIN_LAYERS:
            layers.setdefault(layer, []).append(full)
    return {k: tuple(v) for k, v in layers.items()}


def node_name(text: str) -> str:
    """A Nuke node name (letters, digits, underscores; not starting with a digit)."""
    name = _NAME.sub("_", text) or "node"
    return f"_{name}" if name[0].isdigit() else name


def composite_channels(channels: tuple[str, ...]) -> tuple[str, ...] | None:
    """The composite's R, G, B, A channels: unprefixed (the first part's rgba) when the file has
    them, else the ``comp`` layer's; None when it has neither."""
    for prefix in ("", "comp."):
        names = tuple(f"{prefix}{c}" for c in "RGBA")
        if all(n in channels for n in names):
            return names
    return None


def light_channels(channels: tuple[str, ...]) -> tuple[str, ...]:
    """The per-light shadow channels (``shadow.<light>``), in the file's order."""
    return tuple(c for c in channels if c.startswith(SHADOW_LAYER + ".") and c.count(".") == 1)


def _quote(text: str) -> str:
    """A TCL word for a knob value: braces keep spaces and brackets literal."""
    if re.fullmatch(r"[A-Za-z0-9_./:%#-]+", text):
        return text
    return "{" + text.replace("\\", "\\\\").replace("{", "\\{").replace("}", "\\}") + "}"


def _shuffle(name: str, layer: str, mapping: list[tuple[str, str]], x: int, y: int,
             order: tuple[str, ...]) -> list[str]:
    """A Shuffle2 node from input 1 (``layer``) into rgba: (source channel or black/white, rgba.*).
    Each mapping is "source input index  target output index", the index a channel's place in its
    layer (``order``: the layer's channels, Nuke-named, as the file holds them)."""
    parts = []
    for index, (src, dst) in enumerate(mapping):
        if src in ("black", "white"):
            parts.append(f"{src} -1 -1 {dst} 0 {index}")
        else:
            parts.append(f"{src} 0 {order.index(src)} {dst} 0 {index}")
    return ["Shuffle2 {", " fromInput1 {{0} B}", f" in1 {_quote(layer)}", " fromInput2 {{0} B}", " out1 rgba",
            f" mappings \"{len(mapping)} {' '.join(parts)}\"", f" name {node_name(name)}",
            f" xpos {x}", f" ypos {y}", "}"]


def _layer_order(channels: tuple[str, ...], layer: str) -> tuple[str, ...]:
    return tuple(nuke_channel(c) for c in channels if c.rpartition(".")[0] == layer)


def nuke_script(exr: ExrLayout, *, plate: str | None = None, first: int | None = None, last: int | None = None,
                sequence: str | None = None, light_names: dict[str, str] | None = None) -> str:
    """The .nk text. ``sequence``: the Read's file with a ``%04d`` frame token (default: the EXR
    itself) over ``first``…``last``; ``plate``: the plate file for a second Read;
    ``light_names``: a node name per shadow channel (``shadow.L0`` → ``Sun``).

    The tree: Read (the frame) → Shuffle2 ``Composite`` (the composite into rgba; a Dot when it
    already is rgba) and one Shuffle2 ``Shadow_<light>`` per light (its visibility into rgb) →
    a chain of two-input Merge2 multiplies ``Shadows`` (every light's new shadow as one matte;
    Merge2's third input is its mask, so the chain never uses more than two)."""
    fmt = f"\"{exr.width} {exr.height} 0 0 {exr.width} {exr.height} 1 qcusd\""
    lines = ["#! nuke script written by qcusd (Nuke 12.1+: Shuffle2, Merge2)", "version 12.1",
             "Root {", " inputs 0", f" format {fmt}", "}"]
    lines += [f"add_layer {{{layer} {' '.join(chans)}}}" for layer, chans in custom_layers(exr.channels).items()]
    read = ["Read {", " inputs 0", f" file {_quote(sequence or exr.path)}", f" format {fmt}"]
    if first is not None and last is not None:
        read += [f" first {first}", f" last {last}", f" origfirst {first}", f" origlast {last}"]
    lines += read + [" origset true", " name QcusdFrame", " xpos 0", " ypos -200", "}", "set QcusdFrame [stack 0]"]
    comp = composite_channels(exr.channels)
    if comp is not None:
        if comp[0] == "R":  # already rgba: a Dot stands for the composite branch
            lines += ["Dot {", " name Composite", " xpos 34", " ypos -100", "}"]
        else:
            lines += _shuffle("Composite", "comp", [(nuke_channel(c), f"rgba.{_NUKE_RGBA[c[-1]]}") for c in comp],
                              0, -100, _layer_order(exr.channels, "comp"))
    lights = light_channels(exr.channels)
    names = light_names or {}
    for i, channel in enumerate(lights):
        label = names.get(channel) or channel.split(".", 1)[1]
        src = nuke_channel(channel)
        lines += ["push $QcusdFrame"] + _shuffle(f"Shadow_{label}", SHADOW_LAYER,
                                                 [(src, "rgba.red"), (src, "rgba.green"), (src, "rgba.blue"),
                                                  ("white", "rgba.alpha")], 150 * (i + 1), 0,
                                                 _layer_order(exr.channels, SHADOW_LAYER))
        if i > 0:  # the matte so far (below on the stack) times this light's visibility
            last_merge = i == len(lights) - 1
            lines += ["Merge2 {", " inputs 2", " operation multiply",
                      f" name {'Shadows' if last_merge else f'Shadows_{i}'}",
                      f" xpos {150 * (i + 1)}", f" ypos {100 * i}", "}"]
    if plate:
        lines += ["Read {", " inputs 0", f" file {_quote(plate)}", " name Plate", " xpos -150", " ypos -200", "}"]
    return "\n".join(lines) + "\n"
