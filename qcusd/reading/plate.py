"""The plate (QcPlate): its file — one, time-sampled, or a sequence with frame tokens — checked
from headers (size, channels, bit depth; every frame's file the same size), its colour space,
its caustic-free plate and caustic light (Ch. 17). Pixels are decoded per frame, by
:meth:`Plate.pixels`."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np

from .. import schema as qc
from ..exceptions import ImageError, ShotError
from ..imageio import ImageInfo, read_image
from ..limits import MAX_FRAMES
from .assets import asset_exists, asset_header, read_asset
from .context import ReadContext

from pxr import Usd  # noqa: E402  (after qcusd registers schemas)


@dataclass
class Plate:
    """The photograph: resolved file (per frame when ``qc:file`` is time-sampled)."""

    prim: str
    path: str
    width: int
    height: int
    color_space: str = qc.COLOR_SPACE_ENCODED
    caustic_free_path: str | None = None
    files_by_time: dict[float, str] = field(default_factory=dict)
    caustic_light_index: int = 0  # the light index of qc:causticLight (Ch. 17); L0 when unset
    #: an absolute path with frame tokens (``####``, ``<F>``, ``<F4>``) when qc:file is a sequence
    pattern: str | None = None

    FRAME_TOKENS = re.compile(r"#+|<F(\d{0,9})>")
    MAX_TOKEN_WIDTH = 32  # a frame number padded wider than this is no file name anyone means

    @staticmethod
    def has_frame_tokens(path: str) -> bool:
        return bool(Plate.FRAME_TOKENS.search(path or ""))

    @staticmethod
    def expand_frame(path: str, time: float) -> str:
        """``path`` with every ``####`` (zero-padded to the number of #), ``<F>`` (unpadded) and
        ``<F4>`` (padded to 4) replaced by the frame ``time`` (3 decimals if not integral)."""
        def sub(m: re.Match) -> str:
            width = len(m.group(0)) if m.group(0).startswith("#") else int(m.group(1) or 0)
            if width > Plate.MAX_TOKEN_WIDTH:
                raise ShotError(f"{path[:80]!r}: a frame token {m.group(0)[:40]!r} of width {width} (expected at most "
                                f"{Plate.MAX_TOKEN_WIDTH} digits)")
            if float(time).is_integer():
                return f"{int(time):0{width}d}"
            return f"{time:0{width + 4 if width else 0}.3f}"
        return Plate.FRAME_TOKENS.sub(sub, path)

    def file_at(self, time: float) -> str:
        if self.pattern:
            return self.expand_frame(self.pattern, time)
        if not self.files_by_time:
            return self.path
        keys = sorted(self.files_by_time)
        held = [k for k in keys if k <= time]  # held (step) interpolation, like USD's for assets
        return self.files_by_time[held[-1] if held else keys[0]]

    def files_at(self, times) -> list[str]:
        """The distinct files that the frames ``times`` read, in order (a plate that is one
        file, or a long range of held time samples, without walking every frame)."""
        if not self.pattern and not self.files_by_time:
            return [self.path]
        if not self.pattern and len(times) > MAX_FRAMES:
            return list(dict.fromkeys(self.files_by_time.values()))
        return list(dict.fromkeys(self.file_at(t) for t in times))

    def pixels(self, time: float) -> np.ndarray:
        """The plate at ``time`` as (H, W, 3) float32 encoded values; ImageError naming the file
        and the count when some are NaN or inf (a band of them in an EXR plate)."""
        return read_plate(self.file_at(time))

    def caustic_free_pixels(self) -> np.ndarray | None:
        """The caustic-free plate (Ch. 17) as (H, W, 3) float32, or None when there is none."""
        return read_image(read_asset(self.caustic_free_path), channels=3) if self.caustic_free_path else None

    @staticmethod
    def header(path: str) -> ImageInfo:
        """The header of one of the plate's files (read through USD's resolver)."""
        return asset_header(path)


def read_plate(path: str) -> np.ndarray:
    """A plate file as (H, W, 3) float32; ImageError naming the file (and the count of bad
    pixels when some are NaN or inf)."""
    rgb = read_image(read_asset(path), channels=3)
    bad = int(np.count_nonzero(~np.all(np.isfinite(rgb), axis=-1)))
    if bad:
        raise ImageError(f"{path}: {bad} NaN/inf pixels (expected finite plate colours)")
    return rgb


def read_plate_prim(ctx: ReadContext, prims) -> Plate | None:
    """The shot's one QcPlate, its files checked from their headers (the plate's size is then
    ctx.width × ctx.height, which every mask and map must match); None with a problem."""
    plates = [p for p in prims if qc.Plate(p)]
    if not plates:
        ctx.problems.add(ctx.path, None, "no QcPlate prim (expected one, with qc:file)")
        return None
    if len(plates) > 1:
        ctx.problems.add(plates[1].GetPath(), None,
                         f"a second QcPlate (expected one; <{plates[0].GetPath()}> is used)")
    prim = plates[0]
    sch = qc.Plate(prim)
    attr = sch.GetFileAttr()
    files: dict[float, str] = {}
    pattern = None
    samples = attr.GetTimeSamples() if attr and attr.GetPath() not in ctx.bad_attrs else []
    if samples:
        for t in samples:
            resolved = ctx.asset(attr, prim, Usd.TimeCode(t))
            if resolved:
                files[float(t)] = resolved
        path = files[min(files)] if files else None
    else:
        value = ctx.authored(attr)
        if value is not None and Plate.has_frame_tokens(value.path):
            # a plate sequence (plate.####.png, plate.<F4>.png): one file per frame, relative
            # to the layer that authors qc:file
            pattern = attr.GetPropertyStack(Usd.TimeCode.Default())[0].layer.ComputeAbsolutePath(value.path)
            # a range too long for one batch: the frames a render names are checked then
            wanted = ctx.frames if len(ctx.frames) <= MAX_FRAMES else ctx.frames[:1]
            missing = []
            try:
                for t in wanted:
                    f = Plate.expand_frame(pattern, t)
                    if asset_exists(f):
                        files[t] = f
                    else:
                        missing.append((t, f))
            except ShotError as exc:
                ctx.problems.add(prim.GetPath(), attr.GetName(), str(exc))
                wanted, missing = (), []
            if missing:  # once, with the count: a sequence of thousands missing is one problem
                t, f = missing[0]
                more = (f" and {len(missing) - 1} other frames' files do not exist" if len(missing) > 1
                        else " does not exist")
                ctx.problems.add(prim.GetPath(), attr.GetName(),
                                 f"frame {t:g}: {os.path.basename(f)}{more} (expected one "
                                 f"file per frame of the sequence @{value.path}@)")
            path = files[min(files)] if wanted and len(files) == len(wanted) else None
        else:
            path = ctx.asset(attr, prim)
        if path is None and not (attr and attr.HasAuthoredValue()):
            ctx.problems.add(prim.GetPath(), qc.Tokens.qcFile,
                             "not authored (expected the plate image file)")
    if path is None:
        return None
    try:
        info = Plate.header(path)
    except ImageError as exc:
        ctx.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a readable image)")
        return None
    ctx.width, ctx.height = info.width, info.height
    if ctx.time == ctx.frames[0]:
        name = os.path.basename(path)
        if len(info.channels) < 3:
            ctx.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {name} has {len(info.channels)} channel"
                              f"{'s' if len(info.channels) != 1 else ''} {info.channels}: read as a gray plate "
                              "(its first channel repeated into R, G and B)")
        if info.format in ("uint16", "int16", "uint", "int", "uint32", "int32"):
            bits = 16 if "16" in info.format else 32
            ctx.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {name} is {bits}-bit: its values are read "
                              f"as encoded colours in [0, 1] (value / {2 ** bits - 1}), like an 8-bit plate's")
    for t, f in files.items():
        try:
            fi = Plate.header(f)
        except ImageError as exc:
            ctx.problems.add(prim.GetPath(), attr.GetName(), f"at time {t:g}: {exc}")
            continue
        if (fi.width, fi.height) != (info.width, info.height):
            ctx.problems.add(prim.GetPath(), attr.GetName(),
                             f"at time {t:g}: {os.path.basename(f)} is {fi.width}x{fi.height} "
                             f"(expected {info.width}x{info.height} like the first frame)")
    color_space = str(ctx.value(sch.GetColorSpaceAttr(), qc.COLOR_SPACE_ENCODED))
    if color_space not in qc.COLOR_SPACES:
        ctx.problems.add(prim.GetPath(), sch.GetColorSpaceAttr().GetName(),
                         f"{color_space!r} (expected one of {', '.join(qc.COLOR_SPACES)})")
    caustic_free = ctx.asset(sch.GetCausticFreeFileAttr(), prim)
    if caustic_free is not None:
        attr_name = sch.GetCausticFreeFileAttr().GetName()
        try:
            cf = Plate.header(caustic_free)
        except ImageError as exc:
            ctx.problems.add(prim.GetPath(), attr_name, f"{exc} (expected the caustic-free plate image)")
            caustic_free = None
        else:
            if (cf.width, cf.height) != (info.width, info.height):
                ctx.problems.add(prim.GetPath(), attr_name,
                                 f"{os.path.basename(caustic_free)} is {cf.width}x{cf.height} "
                                 f"(expected the plate's {info.width}x{info.height})")
                caustic_free = None
    caustic_index = 0
    for light in ctx.targets(sch.GetCausticLightRel(), prim, expect="a light with QcLightAPI")[:1]:
        index_attr = qc.LightAPI(light).GetIndexAttr() if qc.LightAPI(light) else None
        if not index_attr or not index_attr.HasAuthoredValue():
            ctx.problems.add(prim.GetPath(), sch.GetCausticLightRel().GetName(),
                             f"target <{light.GetPath()}> has no {qc.Tokens.qcLightIndex} (expected "
                             "a light with QcLightAPI that casts shadows)")
        else:
            caustic_index = int(ctx.authored(index_attr) or 0)
    return Plate(str(prim.GetPath()), path, info.width, info.height, color_space, caustic_free, files,
                 caustic_index, pattern)
