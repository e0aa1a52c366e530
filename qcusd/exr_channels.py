"""Which channels an EXR holds and under which names: the AOV table's channels (:mod:`qcusd.aovs`,
index names ``shadow.L0`` inside qcusd) → the names written, chosen by a RenderProduct's
RenderVars and the lights' names.

* Every per-light channel is written under its light's name (``shadow.Sun``; the names of
  :func:`qcusd.aovs.light_channel_names`); its index name (``shadow.L0``) stays a sourceName.
* Without RenderVars every channel the frame has is written.
* A RenderVar's ``sourceName`` selects a layer (``shadow``, ``rgba``) or one channel
  (``fresnel.F``, ``shadow.Sun``, ``shadow.L0``); an alias of the table (``comp``, ``obj.Z``) is
  the layer or channel it stands for. Its name (``driver:parameters:aov:name``, else the Var
  prim's name) names what it writes when it differs from the sourceName: a name with a dot is
  the channel's full name (one channel only), a name without one replaces the layer part
  (Var ``depth`` with sourceName ``obj.Z`` writes ``depth.Z``; Var ``beauty`` with sourceName
  ``comp`` writes ``beauty.R`` …), and the name of an unprefixed layer (``rgba``) writes its
  channels bare (``R`` …).

Pure functions of names (no arrays), so ``qcusd check`` can validate a product before anything
is rendered and the output stage names the channels the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import aovs as _table
from .exceptions import QcusdError


@dataclass(frozen=True)
class VarRequest:
    """One RenderVar as the output stage uses it: what it selects and what it is called."""

    source: str
    #: ``driver:parameters:aov:name``, else the Var prim's name; None = the sourceName's own names
    name: str | None = None
    #: the RenderVar prim, for messages
    path: str = ""


def _valid_name(name: str) -> bool:
    parts = name.split(".")
    return bool(name) and all(p and all((c.isascii() and c.isalnum()) or c == "_" for c in p) for p in parts)


def written_name(key: str, light_names) -> str:
    """The name the table channel ``key`` (index names) is written under by default: per-light
    channels take their light's name."""
    row = _table.layer_of(key)
    if row is None or _table.PER_LIGHT not in row.channels:
        return key
    ch = key.rpartition(".")[2]
    if ch[:1] == "L" and ch[1:].isdigit() and int(ch[1:]) < len(light_names):
        return row.full_name(light_names[int(ch[1:])])
    return key


def _selected(source: str, keys, light_names) -> list[str]:
    """The table keys ``source`` selects among ``keys`` (a whole layer, or one channel)."""
    source = _table.ALIASES.get(source, source)
    if source in _table.LAYER:
        return [k for k in keys if _table.layer_of(k) is _table.LAYER[source]]
    if source in keys:
        return [source]
    by_written = {written_name(k, light_names): k for k in keys}
    return [by_written[source]] if source in by_written else []


def source_problem(source: str, light_names) -> str | None:
    """Why ``source`` names nothing qcusd writes (None when it names a layer or channel), for
    ``qcusd check`` before rendering: the per-light channels of every indexed light count."""
    n = len(light_names)
    keys = [c for layer in _table.LAYERS for c in layer.channel_names(max(n, 1))]
    if _selected(source, keys, light_names):
        return None
    names = ", ".join(_table.LAYER_NAMES + tuple(_table.ALIASES))
    return (f"sourceName {source!r} names no layer or channel qcusd writes (expected one of {names}, or a "
            "channel such as shadow.L0 or shadow.<light name>, ao.A, fresnel.F, depth.Z)")


def channel_names(keys, requests: tuple[VarRequest, ...] | None, light_names) -> dict[str, str]:
    """Written name → table key for the channels ``keys`` a frame has (index names, table order),
    chosen and named by ``requests`` (every channel when None or empty). QcusdError naming the
    RenderVar when a name is not a valid channel name or two channels would share one."""
    out: dict[str, str] = {}
    if not requests:
        for k in keys:
            out[written_name(k, light_names)] = k
        return out
    for req in requests:
        picked = _selected(req.source, keys, light_names)
        rename = req.name if req.name and req.name != req.source and req.name not in _table.ALIASES else None
        if rename is not None and _table.ALIASES.get(req.source) == rename:
            rename = None
        where = f"<{req.path}>" if req.path else f"RenderVar {req.source!r}"
        if rename is not None and not _valid_name(rename):
            raise QcusdError(f"{where}: name {rename!r} is not a valid channel name (expected letters, digits "
                             "and _, layers separated by dots)")
        if rename is not None and "." in rename and len(picked) > 1:
            raise QcusdError(f"{where}: name {rename!r} names one channel but sourceName {req.source!r} has "
                             f"{len(picked)} (expected a layer name without a dot)")
        for k in picked:
            default = written_name(k, light_names)
            if rename is None:
                name = default
            elif "." in rename:
                name = rename
            elif rename in _table.LAYER and _table.LAYER[rename].unprefixed:
                name = default.rpartition(".")[2]
            else:
                name = f"{rename}.{default.rpartition('.')[2]}"
            if name in out and out[name] != k:
                raise QcusdError(f"{where}: writes {name}, which another RenderVar of the product writes too "
                                 "(expected distinct names)")
            out[name] = k
    return out
