"""Output names and layers per frame, from the shot's UsdRender.Product (the first product of
the QcRenderSettingsAPI settings, else of any UsdRender.Settings):

* ``productName`` names the files: its frame tokens (``####``, ``<F>``, ``<F4>``) are
  expanded; a name without tokens is used as it is for a one-frame shot and gets ``.####``
  before its extension for a shot of several frames. Without a product: ``<shot>.<frame:04d>``.
  A relative product name is relative to the output folder; the EXR is ``<stem>.exr``, the
  preview ``<stem>.png`` and the sidecar ``<stem>.json``.
* ``orderedVars``: the RenderVars whose ``sourceName`` (a layer, "comp", or a channel,
  "fresnel.F") the EXR keeps; without them, every layer.
"""

from __future__ import annotations

import os

from ..exceptions import QcusdError
from ..shot import Plate, Shot


def product_problems(shot: Shot) -> list[str]:
    """Every RenderSettings' ``products`` target that is no UsdRender.Product, and every
    Product's ``orderedVars`` target that is no UsdRender.Var (a missing prim, or another kind):
    the render would otherwise ignore what the shot asks for (read by
    :func:`qcusd.reading.settings.product_problems`)."""
    return list(shot.product_problems)


def product_where(shot: Shot) -> str:
    """``</Render/Product>.productName``: where a problem with the output names is, for messages."""
    product = shot.product
    return f"<{product.path}>.productName" if product else f"{shot.path}: output name"


def output_stems(shot: Shot, out_dir: str, times, *, allow_absolute: bool = False) -> dict[float, str]:
    """Every frame's output stem, resolved and confined to ``out_dir`` (qcusd.batch.outputs);
    OutputError naming the RenderProduct's productName and the resolved path otherwise, and
    when two frames would share a name."""
    from .outputs import OutputError, confine, reserved_names

    pattern = product_pattern(shot)
    where = product_where(shot)
    stems = {}
    for t in times:
        try:
            stem = frame_stem(shot, out_dir, t, pattern)
        except QcusdError as exc:  # a frame token too wide to expand
            raise OutputError(f"{where}: {exc}") from None
        stems[t] = confine(out_dir, stem, allow_absolute=allow_absolute, where=where)
    if len(set(stems.values())) != len(stems):
        raise OutputError(f"{where}: frames do not get distinct output names (expected frame tokens such as "
                          "#### in the RenderProduct's productName)")
    reserved = reserved_names(out_dir, shot.name)
    for stem in list(stems.values())[:1] + list(stems.values())[-1:]:
        for ext in (".exr", ".png", ".json"):
            target = stem + ext
            for name in reserved:
                if target == name or target.startswith(name + os.sep):
                    raise OutputError(f"{where}: resolves to {target}, which the batch's own "
                                      f"{os.path.basename(name)} takes (expected another name)")
    return stems


def product_pattern(shot: Shot) -> str | None:
    """The file-name pattern of the shot's RenderProduct (see the module docstring), or None."""
    product = shot.product
    name = product.name if product else None
    if not name:
        return None
    stem, ext = os.path.splitext(name)
    if ext.lower() in (".png", ".jpg", ".jpeg", ".tif", ".tiff"):  # qcusd writes an EXR (+ a preview)
        name = stem + ".exr"
    if Plate.has_frame_tokens(name) or len(shot.frames) <= 1:
        return name
    stem, ext = os.path.splitext(name)
    return f"{stem}.####{ext}"


def product_layers(shot: Shot) -> tuple[str, ...] | None:
    """The ``sourceName`` of every RenderVar in the product's ``orderedVars``, or None (all)."""
    product = shot.product
    if not product:
        return None
    return product.sources or None


#: The layers qcusd writes (the AOV table, qcusd.aovs.LAYERS), for checking orderedVars up front.
from ..aovs import LAYER_NAMES as KNOWN_LAYERS  # noqa: E402


def check_product_layers(wanted: tuple[str, ...] | None) -> None:
    """Raise QcusdError for an orderedVars sourceName that names no layer qcusd writes."""
    from ..exceptions import QcusdError

    bad = [w for w in (wanted or ()) if w.split(".", 1)[0] not in KNOWN_LAYERS]
    if bad:
        raise QcusdError(f"RenderProduct orderedVars: sourceName {', '.join(map(repr, bad))} names no layer "
                         f"qcusd writes (expected one of {', '.join(KNOWN_LAYERS)}, or a channel such as "
                         "shadow.L0, ao.A, fresnel.F)")


def keep_layers(layers: dict, wanted: tuple[str, ...] | None) -> dict:
    """The channels of ``layers`` (``layer.channel`` names) that ``wanted`` names — a whole layer
    ("comp") or one channel ("fresnel.F"); all of them when ``wanted`` is None."""
    if not wanted:
        return layers
    return {k: v for k, v in layers.items() if k in wanted or k.split(".", 1)[0] in wanted}


def frame_stem(shot: Shot, out_dir: str, time: float, pattern: str | None = None) -> str:
    """The output path without extension for frame ``time``."""
    if pattern:
        name = Plate.expand_frame(pattern, time)
        if name.lower().endswith(".exr"):
            name = name[:-4]
        return os.path.join(out_dir, name)
    return os.path.join(out_dir, shot.frame_name(time))
