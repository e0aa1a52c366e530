"""Frame-range expressions (``"1-240"``, ``"1-240x4"``, ``"1,5,9"``, ``"7"`` and mixes of them)
and the stage's frame range, both lazy: a range is never materialised, so ``endTimeCode =
1e9`` costs nothing until its frames are asked for (:mod:`qcusd.limits` bounds a batch)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from .exceptions import QcusdError
from .limits import MAX_FRAMES, MAX_TIME_CODE, MIN_FRAME_STEP

_NUMBER = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*({_NUMBER})\s*(?:-\s*({_NUMBER})\s*(?:x\s*({_NUMBER}))?)?\s*$")


@dataclass(frozen=True)
class FrameRange(Sequence):
    """The time codes ``start, start + step, …`` up to ``end`` inclusive, computed on demand."""

    start: float
    end: float
    step: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.start) and math.isfinite(self.end) and math.isfinite(self.step)):
            raise ValueError(f"FrameRange({self.start}, {self.end}, {self.step}): expected finite numbers")
        if self.step <= 0:
            raise ValueError(f"FrameRange step {self.step}: expected > 0")

    def __len__(self) -> int:
        if self.end < self.start:
            return 0
        n = int((self.end - self.start) / self.step + 1e-9) + 1  # a step's rounding error is no gap
        if self.start + (n - 1) * self.step > self.end + 1e-12 * max(1.0, abs(self.end)):
            n -= 1  # …but the last frame never lies past the end
        return n

    def __getitem__(self, index):
        n = len(self)
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(n))]
        index = int(index)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError("frame index out of range")
        return float(self.start + index * self.step)

    def __iter__(self):
        for k in range(len(self)):
            yield float(self.start + k * self.step)

    def __contains__(self, time) -> bool:
        try:
            t = float(time)
        except (TypeError, ValueError):
            return False
        k = round((t - self.start) / self.step)
        return 0 <= k < len(self) and float(self.start + k * self.step) == t

    def __repr__(self) -> str:
        return f"FrameRange({self.start:g}, {self.end:g}, {self.step:g}; {len(self)} frames)"


def parse_frames(expr: str, *, limit: int = MAX_FRAMES) -> list[float]:
    """The time codes an expression names, in order, without repeats.

    ``"A-B"`` is inclusive, ``"A-BxS"`` steps by S; ranges are joined by commas. The count is
    worked out before any frame is listed: more than ``limit`` frames, or a step below the
    time-code resolution of the output names (:data:`qcusd.limits.MIN_FRAME_STEP`), is bad input.
    """
    parts = []
    total = 0
    for part in str(expr).split(","):
        match = _RANGE.match(part)
        if not match:
            raise QcusdError(f"--frames {expr!r}: cannot read {part.strip()!r} (expected A, A-B or A-BxS)")
        start = float(match.group(1))
        end = float(match.group(2)) if match.group(2) is not None else start
        step = float(match.group(3)) if match.group(3) is not None else 1.0
        if not all(math.isfinite(v) and abs(v) <= MAX_TIME_CODE for v in (start, end, step)):
            raise QcusdError(f"--frames {expr!r}: {part.strip()!r} is out of range (expected frame numbers "
                             f"within ±{MAX_TIME_CODE:g})")
        if step <= 0 or end < start:
            raise QcusdError(f"--frames {expr!r}: {part.strip()!r} is empty (expected A <= B and step > 0)")
        if end > start and step < MIN_FRAME_STEP:
            raise QcusdError(f"--frames {expr!r}: step {step:g} is below the time-code resolution "
                             f"(expected a step ≥ {MIN_FRAME_STEP:g}: output names carry 3 decimals)")
        rng = FrameRange(start, end, step)
        total += len(rng)
        if total > limit:
            raise QcusdError(f"--frames {expr!r}: names more than {limit} frames (expected at most {limit} "
                             "in one batch: render a long range in parts)")
        parts.append(rng)
    frames: list[float] = []
    seen: set[float] = set()
    for rng in parts:
        for t in rng:
            if t not in seen:
                seen.add(t)
                frames.append(t)
    return frames


def frame_label(time: float) -> str:
    """A frame number for file names: integral time codes print as 0001, others as 0001.500."""
    if float(time).is_integer():
        return f"{int(time):04d}"
    return f"{time:08.3f}"
