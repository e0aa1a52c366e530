"""Output names and channels per frame, from the shot's UsdRender.Products (every product of the
QcRenderSettingsAPI settings, else of any UsdRender.Settings; each is written):

* ``productName`` names the files, read at each frame's time (a time-sampled name, as Solaris
  writes it, holds from one sample to the next): its frame tokens (``####``, ``<F>``,
  ``<F4>``) are expanded; a name without tokens is used as it is for a one-frame shot or when
  its time samples hold several names (names per frame), and gets ``.####`` before its
  extension otherwise. Without a product:
  ``<shot>.<frame:04d>``. A relative product name is relative to the output folder; the EXR is
  ``<stem>.exr``, the preview ``<stem>.png`` and the sidecar ``<stem>.json``.
* ``orderedVars``: the RenderVars whose ``sourceName`` (a layer, "rgba"/"comp", or a channel,
  "fresnel.F", "shadow.Sun") the EXR keeps, under their names (:mod:`qcusd.exr_channels`);
  without them, every layer.
* ``resolution`` (the product's, else its settings') must be the plate's: qcusd renders at the
  plate's pixels and does not resample it.
"""

from __future__ import annotations

import os

from .. import __version__
from .. import aovs as _table
from ..exceptions import QcusdError
from ..exr_channels import VarRequest, channel_names, source_problem
from ..exr_header import FrameInfo
from ..shot import Plate, Shot
from ..values import RenderProduct

#: The layers qcusd writes (the AOV table, qcusd.aovs.LAYERS), for checking orderedVars up front.
KNOWN_LAYERS = _table.LAYER_NAMES


def light_names(shot) -> tuple[str, ...]:
    """The channel name of each indexed light of ``shot`` (a Shot or Frame), L0 first."""
    return tuple(_table.light_channel_names([light.path for light in shot.indexed_lights]))


def product_requests(product: RenderProduct | None) -> tuple[VarRequest, ...] | None:
    """The product's RenderVars as the output stage takes them (None: every channel). A Var's
    prim name names what it writes only when it differs from its sourceName; an authored
    ``driver:parameters:aov:name`` always does."""
    if product is None or not product.vars:
        return None
    return tuple(VarRequest(v.source, v.name if v.explicit_name or v.name != v.source else None, v.path)
                 for v in product.vars)


def product_problems(shot: Shot) -> list[str]:
    """Every problem with the shot's products: targets of the wrong kind and settings qcusd cannot
    honour (:func:`qcusd.reading.settings.product_problems`), a resolution other than the
    plate's, and RenderVars that name nothing qcusd writes or that clash."""
    out = list(shot.product_problems)
    names = light_names(shot)
    for product in shot.products:
        if product.resolution is not None and shot.plate is not None:
            w, h = product.resolution
            if (w, h) != (shot.plate.width, shot.plate.height):
                out.append(f"<{product.path}>.resolution: {w}x{h} (expected the plate's {shot.plate.width}x"
                           f"{shot.plate.height}: qcusd renders at the plate's pixels and does not resample it)")
        bad = False
        for var in product.vars:
            problem = source_problem(var.source, names)
            if problem:
                out.append(f"<{var.path}>.sourceName: {problem}")
                bad = True
        if not bad:
            keys = [c for layer in _table.LAYERS for c in layer.channel_names(len(names))]
            try:
                channel_names(keys, product_requests(product), names)
            except QcusdError as exc:
                out.append(str(exc))
    return out


def product_where(shot: Shot, product: RenderProduct | None = None) -> str:
    """``</Render/Product>.productName``: where a problem with the output names is, for messages."""
    product = product if product is not None else shot.product
    return f"<{product.path}>.productName" if product else f"{shot.path}: output name"


def product_stems(shot: Shot, out_dir: str, times, *, allow_absolute: bool = False) -> list[dict[float, str]]:
    """Every product's output stem of every frame (one dict per product, ``shot.products``'
    order; one dict of the default names without a product), resolved and confined to
    ``out_dir`` (qcusd.batch.outputs); OutputError naming the RenderProduct's productName and
    the resolved path otherwise, and when two frames or two products would share a name."""
    from .outputs import OutputError, confine, reserved_names

    products = shot.products or [None]
    reserved = reserved_names(out_dir, shot.name)
    taken: dict[str, str] = {}
    out = []
    for product in products:
        where = product_where(shot, product) if product is not None else product_where(shot)
        stems = {}
        for t in times:
            try:
                stem = frame_stem(shot, out_dir, t, product_pattern(shot, product, t))
            except QcusdError as exc:  # a frame token too wide to expand
                raise OutputError(f"{where}: {exc}") from None
            stems[t] = confine(out_dir, stem, allow_absolute=allow_absolute, where=where)
        if len(set(stems.values())) != len(stems):
            raise OutputError(f"{where}: frames do not get distinct output names (expected frame tokens such as "
                              "#### in the RenderProduct's productName)")
        for stem in stems.values():
            if stem in taken:
                raise OutputError(f"{where}: resolves to {stem}.exr, which {taken[stem]} names too (expected "
                                  "distinct names for the products)")
        taken.update({stem: where for stem in stems.values()})
        for stem in list(stems.values())[:1] + list(stems.values())[-1:]:
            for ext in (".exr", ".png", ".json"):
                target = stem + ext
                for name in reserved:
                    if target == name or target.startswith(name + os.sep):
                        raise OutputError(f"{where}: resolves to {target}, which the batch's own "
                                          f"{os.path.basename(name)} takes (expected another name)")
        out.append(stems)
    return out


def output_stems(shot: Shot, out_dir: str, times, *, allow_absolute: bool = False) -> dict[float, str]:
    """Every frame's output stem of the first product (:func:`product_stems` checks them all)."""
    return product_stems(shot, out_dir, times, allow_absolute=allow_absolute)[0]


def product_pattern(shot: Shot, product: RenderProduct | None = None, time: float | None = None) -> str | None:
    """The file-name pattern of a RenderProduct (default: the shot's first) at ``time`` (default:
    the shot's first frame), see the module docstring, or None."""
    product = product if product is not None else shot.product
    if not product:
        return None
    name = product.name_at(float(shot.frames[0] if time is None else time))
    if not name:
        return None
    stem, ext = os.path.splitext(name)
    if ext.lower() in (".png", ".jpg", ".jpeg", ".tif", ".tiff"):  # qcusd writes an EXR (+ a preview)
        name = stem + ".exr"
    # time samples of several names are names per frame already (Solaris writes them so)
    per_frame = len({n for _, n in product.name_samples}) > 1
    if Plate.has_frame_tokens(name) or len(shot.frames) <= 1 or per_frame:
        return name
    stem, ext = os.path.splitext(name)
    return f"{stem}.####{ext}"


def frame_stem(shot: Shot, out_dir: str, time: float, pattern: str | None = None) -> str:
    """The output path without extension for frame ``time``."""
    if pattern:
        name = Plate.expand_frame(pattern, time)
        if name.lower().endswith(".exr"):
            name = name[:-4]
        return os.path.join(out_dir, name)
    return os.path.join(out_dir, shot.frame_name(time))


def frame_info(shot: Shot, time: float, shot_path: str | None = None) -> FrameInfo:
    """What the EXR header says about frame ``time`` of ``shot`` (the shot read at that time,
    as the pipeline rendered it): its camera, the stage's framesPerSecond, the shot file's
    absolute path, the lights' channel names and the qcusd version (:mod:`qcusd.exr_header`)."""
    fps = shot.stage.GetFramesPerSecond() if shot.stage is not None else None
    where = shot_path or shot.path
    # a shot file's absolute path; an in-memory stage's label as it is
    where = os.path.abspath(where) if os.path.isfile(where) else where
    return FrameInfo(float(time), shot.camera, float(fps) if fps else None, where, light_names(shot),
                     f"qcusd {__version__}")
