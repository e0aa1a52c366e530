"""The Python API for DCC sessions and scripts: the same stages as the console tool, on a shot
file or on a ``Usd.Stage`` a host has open — saved or not.

::

    import qcusd                          # before any stage, or start the host with `qcusd env`
    from pxr import Usd

    stage = Usd.Stage.Open("shots/sunlit_box/shot.usda")   # or a DCC's live / in-memory stage
    shot = qcusd.open_shot(stage)         # validated as `qcusd check` does; ShotError otherwise
    frame = qcusd.render_frame(shot, 1, spp=4)
    frame.composite                       # (H, W, 4) float32, premultiplied
    frame.layers["shadow.L0"]             # every AOV, named as in the EXR
    qcusd.write_frame(frame, "out/sunlit_box")   # EXR + preview PNG, inside that folder

Every error is a subclass of :class:`~qcusd.exceptions.QcusdError` with the console tool's
one-line message. A stage given to :func:`render_frame` is read again at each call (a host's
edits are seen); a :class:`~qcusd.reading.Shot` from :func:`open_shot` keeps the shot's static
work (G-buffer, proxy BVH, kernels) between calls, for the last shot rendered.
"""

from __future__ import annotations

import math
import os
import threading
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType

import numpy as np

from .batch import BatchOptions, run_batch
from .batch.naming import check_product_layers, keep_layers, output_stems, product_layers
from .batch.outputs import check_output_folder, confine
from .batch.runner import check_options
from .exceptions import QcusdError, SettingsError, ShotError
from .log import fields as log_fields
from .log import get_logger
from .output import frame_layers
from .output import write_frame as _write_frame
from .pipeline import FrameResult, ShotContext
from .reading import Shot
from .reading import open_shot as _open_shot
from .reading.memory import anchored, is_in_memory
from .values import GBuffer

from pxr import Usd  # noqa: E402  (after qcusd registers schemas)

__all__ = ["FrameOutput", "open_shot", "render_frame", "write_frame", "render_batch", "RENDER_SETTINGS",
           "BATCH_OPTIONS"]

log = get_logger("api")

#: the settings :func:`render_frame` takes (the console tool's render options that change pixels)
RENDER_SETTINGS = ("spp",)
#: the options :func:`render_batch` takes: the fields of :class:`qcusd.batch.BatchOptions`
BATCH_OPTIONS = tuple(f.name for f in fields(BatchOptions) if f.name != "out_dir")

@dataclass(frozen=True)
class FrameOutput:
    """One rendered frame: every AOV and the composite, named as the EXR names them.

    ``layers`` maps ``layer.channel`` names (:func:`qcusd.output.frame_layers`, the EXR's own
    names, in its order) to (H, W) float32 arrays; ``frame["ao.A"]`` is ``frame.layers["ao.A"]``.
    ``composite`` is the composite as (H, W, 4) premultiplied RGBA, whatever its layer is called.
    The arrays are the renderer's own: copy before changing them."""

    time: float
    layers: Mapping[str, np.ndarray]
    composite: np.ndarray
    shot: Shot = field(repr=False)
    result: FrameResult = field(repr=False)
    gbuffer: GBuffer = field(repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.layers[name]
        except KeyError:
            raise KeyError(f"{name!r}: no such layer.channel in this frame (it has {', '.join(self.layers)})") from None

    @property
    def names(self) -> tuple[str, ...]:
        """The ``layer.channel`` names, in the EXR's order."""
        return tuple(self.layers)


def open_shot(stage_or_path: "str | os.PathLike | Usd.Stage", *, base_dir: "str | os.PathLike | None" = None,
              name: str | None = None) -> Shot:
    """The shot, validated as ``qcusd check`` validates it; the first problem raises
    :class:`~qcusd.exceptions.ShotError` (or a subclass) with the console tool's message.

    ``stage_or_path``: a shot file (opened safely, as the console tool opens it, through USD's
    layer registry: a layer this process already has open — edited in the host, say — is read
    as it is, as ``Usd.Stage.Open`` would), or a ``Usd.Stage`` read as it is now, unsaved edits
    included. Relative asset paths of a saved
    stage resolve against its layers, as USD resolves them. Those of an in-memory stage
    (anonymous root layer) resolve against ``base_dir`` when given — qcusd then reads a
    flattened copy anchored there — and otherwise against the current working directory, as USD
    itself resolves them. ``name``: the shot's name, for output names (default: from its file,
    or an in-memory root layer's display name)."""
    if isinstance(stage_or_path, Usd.Stage):
        stage = stage_or_path
        if base_dir is not None:
            folder = os.path.abspath(os.fspath(base_dir))
            if not os.path.isdir(folder):
                raise ShotError(f"base_dir {folder}: not a folder (expected the folder an in-memory stage's "
                                "relative asset paths resolve against)")
            if is_in_memory(stage):
                stage = anchored(stage, folder)
        shot = _open_shot(stage, name=name)
    elif isinstance(stage_or_path, (str, os.PathLike)):
        if base_dir is not None:
            raise SettingsError("base_dir: only for a Usd.Stage (a shot file's paths resolve against its folder)")
        shot = _open_shot(stage_or_path, name=name)
    else:
        raise ShotError(f"{stage_or_path!r}: expected a USD shot's path or a Usd.Stage")
    log.debug("%s: shot %s read", shot.path, shot.name, extra=log_fields(shot=shot.path))
    return shot


# The static part of the last Shot rendered (one shot per process at a time, as batch workers
# keep it): held for the Shot object itself, so a new open_shot() — a host's edits — rebuilds it.
_cache_lock = threading.Lock()
_cache: dict[str, object] = {}


def _context(shot: Shot, spp: int | None, time: float) -> ShotContext:
    with _cache_lock:
        ref, key, ctx = _cache.get("shot", (None, None, None))
        if ref is not None and ref() is shot and key == spp:
            return ctx
        _cache.clear()
        ctx = ShotContext(shot, spp=spp, time=time)
        _cache["shot"] = (weakref.ref(shot), spp, ctx)
        return ctx


def _settings(settings: dict) -> dict:
    unknown = sorted(set(settings) - set(RENDER_SETTINGS))
    if unknown:
        raise SettingsError(f"{', '.join(unknown)}: not a render setting (expected {', '.join(RENDER_SETTINGS)})")
    spp = settings.get("spp")
    if spp is not None and (isinstance(spp, bool) or not isinstance(spp, (int, np.integer))):
        raise SettingsError(f"spp {spp!r}: expected an integer")
    try:
        check_options(BatchOptions(spp=None if spp is None else int(spp)))  # the console tool's ranges
    except QcusdError as exc:
        raise SettingsError(str(exc).replace("--spp", "spp")) from None
    return settings


def _time_of(shot: Shot, time) -> float:
    if isinstance(time, Usd.TimeCode):  # a host's current time (usdview's usdviewApi.frame)
        time = None if time.IsDefault() else time.GetValue()
    if time is None:
        return float(shot.frames[0]) if len(shot.frames) else 1.0
    try:
        t = float(time)
    except (TypeError, ValueError):
        raise SettingsError(f"time {time!r}: expected a time code (a number)") from None
    if not math.isfinite(t):
        raise SettingsError(f"time {time!r}: expected a finite time code")
    if shot.time_code_range is not None:
        lo, hi = shot.time_code_range
        if not lo <= t <= hi:
            raise SettingsError(f"time {t:g}: outside the shot's frames {lo:g}-{hi:g} (expected a time within the "
                                "stage's start/end time codes)")
    return t


def render_frame(stage: "str | os.PathLike | Usd.Stage | Shot", time: "float | Usd.TimeCode | None" = None, *,
                 base_dir: "str | os.PathLike | None" = None, **settings: int) -> FrameOutput:
    """Render one frame: every AOV and the composite, in memory (nothing is written).

    ``stage``: a ``Usd.Stage`` (saved or in-memory; read now, :func:`open_shot` with
    ``base_dir``), a shot file, or a Shot from :func:`open_shot` (whose static work is kept for
    the next frame). ``time``: the frame's time code, a number or a ``Usd.TimeCode`` (default,
    or ``Usd.TimeCode.Default()``: the shot's first frame).
    ``settings``: the render options of ``qcusd render``, checked by the same code —
    ``spp`` (object samples per pixel, 1…, overriding ``qc:render:spp``)."""
    settings = _settings(settings)
    shot = stage if isinstance(stage, Shot) else open_shot(stage, base_dir=base_dir)
    t = _time_of(shot, time)
    ctx = _context(shot, settings.get("spp"), t) if isinstance(stage, Shot) else \
        ShotContext(shot, spp=settings.get("spp"), time=t)
    result = ctx.render(t)
    layers = frame_layers(result, ctx.gbuffer)
    log.debug("%s: frame %g rendered (%s)", shot.path, t, ", ".join(f"{k} {v:.2f} s" for k, v in result.seconds.items()),
              extra=log_fields(shot=shot.path, frame=t, seconds=result.seconds))
    return FrameOutput(t, MappingProxyType(layers), result.comp, shot, result, ctx.gbuffer)


def write_frame(frame: FrameOutput, folder: "str | os.PathLike", name: str | None = None, *,
                compression: str = "dwaa", preview: bool = True,
                allow_absolute_output: bool = False) -> list[str]:
    """Write a rendered frame as ``qcusd render`` writes it — the multi-part EXR and the preview
    PNG, atomically — inside ``folder`` (made if missing); returns the paths written.

    ``name``: the files' stem (default: what the shot's RenderProduct names, else
    ``<shot>.<frame>``); it must land inside ``folder``, as every product name must (unless
    ``allow_absolute_output``). The RenderProduct's orderedVars choose the layers, as they do
    for the console tool. ``compression``: the EXR compression (default ``dwaa``)."""
    if not isinstance(frame, FrameOutput):
        raise SettingsError(f"{type(frame).__name__}: expected the FrameOutput of qcusd.render_frame")
    try:
        check_options(BatchOptions(compression=compression))
    except QcusdError as exc:
        raise SettingsError(str(exc).replace("--compression", "compression")) from None
    out_dir = check_output_folder(os.fspath(folder), os.fspath(folder), what="folder")
    if name is None:
        stem = output_stems(frame.shot, out_dir, [frame.time], allow_absolute=allow_absolute_output)[frame.time]
    else:
        stem = confine(out_dir, os.path.join(out_dir, str(name)), allow_absolute=allow_absolute_output,
                       where=f"name {name!r}")
    wanted = product_layers(frame.shot)
    check_product_layers(wanted)
    if not keep_layers(dict(frame.layers), wanted):
        raise QcusdError(f"the RenderProduct's orderedVars {list(wanted)} name no layer this frame has")
    os.makedirs(os.path.dirname(stem), exist_ok=True)
    paths = _write_frame(frame.result, frame.gbuffer, os.path.dirname(stem), os.path.basename(stem),
                         compression=compression, preview=preview, layers=wanted)
    log.info("qcusd: wrote %s", ", ".join(paths), extra=log_fields(frame=frame.time, files=paths))
    return paths


def render_batch(stage: "str | os.PathLike | Usd.Stage", out_dir: "str | os.PathLike | None" = None, *,
                 base_dir: "str | os.PathLike | None" = None, **options) -> int:
    """Render a shot's frames as ``qcusd render`` does (EXR, preview, sidecar per frame; the
    summary ``<out_dir>/<shot>.summary.json``): 0 when every frame is complete, 1 when some
    failed (listed in the summary). A ``Usd.Stage`` goes to the workers as its flattened layer
    string, unsaved edits included — local processes and Dask workers alike.

    ``options``: :data:`BATCH_OPTIONS` (``frames="1-24x2"``, ``spp``, ``workers``,
    ``dask_local``, ``scheduler``, ``resume``, …), checked as the console tool checks them."""
    unknown = sorted(set(options) - set(BATCH_OPTIONS))
    if unknown:
        raise SettingsError(f"{', '.join(unknown)}: not a batch option (expected {', '.join(BATCH_OPTIONS)})")
    options.setdefault("progress", False)
    opts = BatchOptions(out_dir=None if out_dir is None else os.fspath(out_dir), **options)
    source = stage
    if isinstance(stage, Usd.Stage) and base_dir is not None and is_in_memory(stage):
        source = open_shot(stage, base_dir=base_dir).stage  # anchored where its paths resolve
    elif base_dir is not None:
        raise SettingsError("base_dir: only for an in-memory Usd.Stage")
    return run_batch(source, opts)
