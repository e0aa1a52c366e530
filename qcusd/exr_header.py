"""The EXR header attributes that describe a frame beyond its pixels, from plain values
(:class:`FrameInfo`; no pxr): OpenEXR's standard ``worldToCamera``/``worldToNDC`` (M44f, see
:mod:`qcusd.camera_matrices`), ``framesPerSecond`` (Rational), ``timeCode`` (SMPTE, see
:func:`time_code`) and ``software``, and qcusd's own ``qcusd:time`` (the frame's USD time code,
i.e. its frame number), ``qcusd:shot`` (the shot file) and
:data:`qcusd.aovs.LIGHTS_ATTRIBUTE` (index name → light channel name).

``qcusd:shot`` is the shot's absolute path on the machine that rendered it: it tells a
pipeline where a frame came from, and it also tells whoever receives the file the folder
names (a user name, a project's name) — strip it (``oiiotool in.exr --eraseattrib qcusd:shot
-o out.exr``) before sending frames outside.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from fractions import Fraction

import OpenEXR

from . import aovs as _table
from .camera_matrices import world_to_camera, world_to_ndc
from .values import Camera

#: the 1000/1001 ("NTSC") rates written as their exact fractions
_NTSC = (24, 30, 48, 60, 120)


@dataclass(frozen=True)
class FrameInfo:
    """What the output stage writes about a frame besides its AOVs (plain values)."""

    #: the USD time code of the frame
    time: float
    #: the plate camera at that time (None: no camera attributes)
    camera: Camera | None = None
    #: the stage's framesPerSecond (None or ≤ 0: not written)
    fps: float | None = None
    #: the shot file's absolute path (None: not written)
    shot_path: str | None = None
    #: the channel name of each indexed light, L0 first (:func:`qcusd.aovs.light_channel_names`)
    light_names: tuple[str, ...] = field(default_factory=tuple)
    #: the ``software`` attribute, e.g. "qcusd 0.1.0"
    software: str | None = None


#: OpenEXR's Rational is an int numerator over an unsigned denominator
_INT_MAX = 2**31 - 1


def frame_rate(fps: float) -> Fraction | None:
    """``fps`` as OpenEXR's Rational: 23.976 → 24000/1001 (the 1000/1001 rates), else the
    nearest fraction with a denominator ≤ 1001; None where no Rational holds it (not finite,
    ≤ 0, above 2^31 − 1, or rounding to 0)."""
    if not (math.isfinite(fps) and 0 < fps <= _INT_MAX):
        return None
    for n in _NTSC:
        if abs(fps - n * 1000 / 1001) < 5e-4:
            return Fraction(n * 1000, 1001)
    rate = Fraction(fps).limit_denominator(1001)
    return rate if 0 < rate.numerator <= _INT_MAX else None


def time_code(time: float, fps: float) -> tuple[int, int, int, int] | None:
    """(hours, minutes, seconds, frame) of SMPTE non-drop time code for USD frame ``time`` at
    ``fps``: frame 0 is 00:00:00:00, counted at the nominal rate (round(fps): 23.976 counts
    24 frames a second, as non-drop time code does); hours wrap at 24. None where SMPTE time code
    has no value: a fractional or negative frame, or a nominal rate outside 1…30 (SMPTE 12M)."""
    if not (math.isfinite(fps) and math.isfinite(time)):
        return None
    rate = round(fps)
    if not (1 <= rate <= 30) or time < 0 or time != int(time):
        return None
    total_seconds, frame = divmod(int(time), rate)
    minutes, seconds = divmod(total_seconds, 60)
    hours, minutes = divmod(minutes, 60)
    return hours % 24, minutes, seconds, frame


def header_attributes(info: FrameInfo) -> dict:
    """The header attributes of :class:`FrameInfo` (name → value as the OpenEXR binding takes it:
    a (4, 4) float32 array is an M44f, a Fraction a Rational, an OpenEXR.TimeCode a TimeCode)."""
    out: dict = {"qcusd:time": float(info.time)}
    if info.software:
        out["software"] = info.software
    if info.camera is not None:
        out["worldToCamera"] = world_to_camera(info.camera)
        out["worldToNDC"] = world_to_ndc(info.camera)
    rate = frame_rate(float(info.fps)) if info.fps is not None else None
    if rate is not None:  # the stage's framesPerSecond is untrusted: 1e300 is no Rational
        out["framesPerSecond"] = rate
        tc = time_code(float(info.time), float(info.fps))
        if tc is not None:
            out["timeCode"] = OpenEXR.TimeCode(*tc, *([0] * 14))
    if info.shot_path:
        out["qcusd:shot"] = str(info.shot_path)
    if info.light_names:
        out[_table.LIGHTS_ATTRIBUTE] = json.dumps({_table.index_name(i): n for i, n in enumerate(info.light_names)})
    return out


def _alias_name(name: str) -> str | None:
    """The table name an earlier version's channel name stands for (``comp.R`` → ``R``,
    ``obj.Z`` → ``depth.Z``), or None."""
    if name in _table.ALIASES:
        return _table.ALIASES[name]
    layer, dot, ch = name.partition(".")
    if dot and layer in _table.ALIASES and "." not in _table.ALIASES[layer]:
        return _table.LAYER[_table.ALIASES[layer]].full_name(ch)
    return None


def index_channels(channels: dict, header: dict) -> dict:
    """An EXR's channels (as read) under the AOV table's names, for qcusd's own readers
    (``report --exr``, ``eval``): per-light channels renamed back to their index names
    (``shadow.Sun`` → ``shadow.L0``) with the header's light map, and the names of earlier
    versions (``comp.R``, ``obj.Z``) as today's (``R``, ``depth.Z``) where those are absent.
    The channels themselves when there is nothing to rename."""
    mapping = header.get(_table.LIGHTS_ATTRIBUTE)
    try:
        lights = json.loads(mapping) if isinstance(mapping, str) else {}
    except ValueError:
        lights = {}
    by_name = {str(v): str(k) for k, v in lights.items()} if isinstance(lights, dict) else {}
    old = {name: new for name in channels if (new := _alias_name(name)) is not None and new not in channels}
    if not by_name and not old:
        return channels
    out = {}
    for name, img in channels.items():
        layer, dot, ch = name.rpartition(".")
        row = _table.LAYER.get(layer) if dot else None
        if row is not None and _table.PER_LIGHT in row.channels and ch in by_name:
            name = f"{layer}.{by_name[ch]}"
        out[old.get(name, name)] = img
    return out
