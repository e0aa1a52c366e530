"""Stage metadata: upAxis, metersPerUnit and the time-code rates checked, and the stage's frame
range (start/end time codes, finite and ordered) read into a lazy FrameRange."""

from __future__ import annotations

import math

from ..frames import FrameRange
from ..limits import MAX_FRAMES, MAX_TIME_CODE
from ..problems import Problems
from .context import ReadContext

from pxr import Usd, UsdGeom  # noqa: E402  (after qcusd registers schemas)


def check_stage_metadata(ctx: ReadContext) -> None:
    """upAxis, metersPerUnit and the time-code rates: what USD itself would take on trust."""
    axis = UsdGeom.GetStageUpAxis(ctx.stage)
    if axis not in (UsdGeom.Tokens.y, UsdGeom.Tokens.z):
        ctx.problems.add(ctx.path, None, f"upAxis {str(axis)!r} (expected \"Y\" or \"Z\")")
    values = (("metersPerUnit", UsdGeom.GetStageMetersPerUnit(ctx.stage)),
              ("timeCodesPerSecond", ctx.stage.GetTimeCodesPerSecond()),
              ("framesPerSecond", ctx.stage.GetFramesPerSecond()))
    for name, value in values:
        if not (math.isfinite(value) and value > 0):
            ctx.problems.add(ctx.path, None, f"{name} = {value:g} (expected a finite number > 0)")


def read_frames(stage: Usd.Stage, path: str, problems: Problems) -> FrameRange:
    """The stage's frames: every integral time code from start to end (one frame, 1, if unset),
    lazily (a range of a billion frames costs nothing until its frames are asked for)."""
    if not stage.HasAuthoredTimeCodeRange():
        return FrameRange(1.0, 1.0)
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    bad = False
    for name, value in (("startTimeCode", start), ("endTimeCode", end)):
        if not math.isfinite(value) or abs(value) > MAX_TIME_CODE:
            problems.add(path, None, f"{name} = {value:g} (expected a finite time code within ±{MAX_TIME_CODE:g})")
            bad = True
    if bad:
        t = start if math.isfinite(start) and abs(start) <= MAX_TIME_CODE else 1.0
        return FrameRange(t, t)
    if end < start:
        problems.add(path, None, f"endTimeCode {end:g} is before startTimeCode {start:g} (expected end ≥ start)")
        return FrameRange(float(start), float(start))
    frames = FrameRange(float(start), float(end), 1.0)
    if len(frames) > MAX_FRAMES:
        problems.note(f"the stage's range {start:g}-{end:g} has {len(frames)} frames, more than one render batch "
                      f"takes ({MAX_FRAMES}): render it in parts with --frames; check reads frame {start:g} only")
    return frames


def time_code_range(stage: Usd.Stage) -> tuple[float, float] | None:
    """The stage's authored (startTimeCode, endTimeCode), as authored; None when unset."""
    if not stage.HasAuthoredTimeCodeRange():
        return None
    return stage.GetStartTimeCode(), stage.GetEndTimeCode()
