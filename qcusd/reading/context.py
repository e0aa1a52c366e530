"""The reader's state while it reads one stage at one time: the problems found so far, the
time code, the plate's size (masks and maps must match it), the properties found of the wrong
type or outside their domain, and the prims found animated; plus the accessors every
per-kind module reads attributes through (each reports a bad value once, as a problem)."""

from __future__ import annotations

import os

import numpy as np

from ..frames import FrameRange
from ..imageio import image_info, read_matte
from ..exceptions import ImageError
from ..problems import Problems
from .assets import asset_exists, package_escape, read_asset

from pxr import Usd  # noqa: E402  (after qcusd registers schemas)


class ReadContext:
    """One read of ``stage`` at ``time`` (default: its first frame). ``checked``: the bad
    properties a first read of the shot found (every time sample is checked once per shot)."""

    def __init__(self, stage: Usd.Stage, path: str, frames: FrameRange, problems: Problems, *,
                 time: float | None = None, checked: frozenset | None = None):
        self.stage = stage
        self.path = path
        self.problems = problems
        self.frames = frames
        self.time = float(self.frames[0] if time is None else time)
        self.tc = Usd.TimeCode(self.time)  # numeric: time samples count even without a range
        self.animated: list[str] = []
        self.width = self.height = 0
        self.bad_attrs: set = set(checked or ())  # properties of the wrong type or outside their domain
        self.checked = checked  # set: the shot's first read already checked every time sample

    def asset(self, attr, prim, time=None) -> str | None:
        """Resolved path of an asset attribute, or None (with a problem when authored but bad)."""
        if not attr or not attr.HasAuthoredValue() or attr.GetPath() in self.bad_attrs:
            return None
        value = attr.Get(self.tc if time is None else time)
        if value is None:
            return None
        if not value.path:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              "an empty asset path @@ (expected a file, relative to the layer that authors it)")
            return None
        resolved = value.resolvedPath
        if not asset_exists(resolved):
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"cannot resolve @{value.path}@ (expected an existing file, relative to "
                              "the layer that authors it)")
            return None
        stack = attr.GetPropertyStack(self.tc if time is None else time)
        package = package_escape(stack[0].layer, resolved) if stack else None
        if package is not None:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"@{value.path}@ resolves to {resolved}, outside the package {package} that "
                              "authors it (expected an asset packaged with the shot)")
            return None
        return resolved

    def image(self, attr, prim, *, what: str) -> np.ndarray | None:
        """A single-channel plate-sized image from an asset attribute (mask, shadow mask, region)."""
        path = self.asset(attr, prim)
        if path is None:
            return None
        try:
            source = read_asset(path)
            info = image_info(source)
        except ImageError as exc:
            self.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a {what} image)")
            return None
        if self.width and (info.width, info.height) != (self.width, self.height):
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"{os.path.basename(path)} is {info.width}x{info.height} "
                              f"(expected the plate's {self.width}x{self.height})")
            return None
        try:
            matte = read_matte(source)
        except ImageError as exc:
            self.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a {what} image)")
            return None
        bad = int(np.count_nonzero(~np.isfinite(matte)))
        if bad:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"{bad} NaN/inf pixels in {os.path.basename(path)} (expected a finite {what} image)")
            return None
        if not np.any(matte > 0) and self.time == self.frames[0]:
            self.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {os.path.basename(path)} is zero "
                               f"everywhere (an empty {what}: it selects no pixel)")
        return matte

    def authored(self, attr):
        """An authored attribute's value at the shot's time; None when it is not authored or was
        reported as of the wrong type or outside its domain (never a value of the wrong kind)."""
        if not attr or not attr.HasAuthoredValue() or attr.GetPath() in self.bad_attrs:
            return None
        return attr.Get(self.tc)

    def has_bad_attrs(self, prim) -> bool:
        """Whether one of the prim's attributes was reported as of the wrong type or outside
        its domain (its geometry is then not built from it)."""
        return any(a.GetPath() in self.bad_attrs for a in prim.GetAuthoredAttributes())

    def targets(self, rel, prim, *, expect: str) -> list[Usd.Prim]:
        if not rel:
            return []
        out = []
        for target in rel.GetForwardedTargets():
            tp = self.stage.GetPrimAtPath(target.GetPrimPath())
            if not tp:
                self.problems.add(prim.GetPath(), rel.GetName(),
                                  f"target <{target}> does not exist (expected {expect})")
                continue
            out.append(tp)
        return out

    def value(self, attr, default=None):
        """An attribute's value at the shot's time, or ``default`` when it is missing or has the
        wrong type (that problem is reported once, by :func:`qcusd.reading.validation.check_properties`)."""
        if not attr:
            return default
        if attr.GetPath() in self.bad_attrs:
            return default
        v = attr.Get(self.tc)
        return default if v is None else v
