"""Pinhole intrinsics (fx, fy, cx, cy in pixels) from the files calibration tools write.

=================  =========================================================  ==============
source             what is read                                                pixel centres
=================  =========================================================  ==============
OpenCV YAML/JSON   ``camera_matrix``/``K`` (an ``!!opencv-matrix`` or a list   integer
(FileStorage),     of 9 / 3×3), ``image_width``/``image_height``
ROS camera_info    (``width``/``height``)
COLMAP             ``cameras.txt``: the first camera line, models               half
                   SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, …
flat YAML/JSON     keys ``fx fy cx cy`` (ClearGrasp, RealSense dumps) and       half
                   ``width/height`` (or ``xres/yres``, ``image_width/…``)
=================  =========================================================  ==============

qcusd's pixels have their centres at +0.5 (DESIGN.md "Conventions": the top-left pixel's centre is
(0.5, 0.5)), as COLMAP's; OpenCV and ROS put it at (0, 0), so their principal point is moved by
+0.5 px ("integer" centres). A flat file says nothing, and is taken as qcusd's (override with
``pixel_centres``). Lens distortion is not modelled by a USD camera: its coefficients are
reported (``Intrinsics.distortion``) and ignored.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, replace

import numpy as np
import yaml

from ..exceptions import AuthoringError

#: where the pixel centres are in a file's principal point: "half" (qcusd, COLMAP) or "integer" (OpenCV, ROS)
PIXEL_CENTRES = ("half", "integer")

#: non-square pixels beyond this relative fx/fy difference cannot be written to a USD camera
MAX_ASPECT_DIFFERENCE = 0.01

# COLMAP camera models: (number of parameters, whether the focal length is one value)
_COLMAP_MODELS = {
    "SIMPLE_PINHOLE": (3, True), "PINHOLE": (4, False), "SIMPLE_RADIAL": (4, True), "RADIAL": (5, True),
    "OPENCV": (8, False), "FULL_OPENCV": (12, False), "SIMPLE_RADIAL_FISHEYE": (4, True),
    "RADIAL_FISHEYE": (5, True), "OPENCV_FISHEYE": (8, False), "FOV": (5, False), "THIN_PRISM_FISHEYE": (12, False),
}


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera in qcusd's pixels (centres at +0.5): focal lengths ``fx, fy`` and principal
    point ``cx, cy`` in pixels of a ``width`` × ``height`` image (None when the source gives no size)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int | None = None
    height: int | None = None
    source: str = "command line"
    distortion: tuple[float, ...] = ()

    def __post_init__(self):
        for name in ("fx", "fy", "cx", "cy"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise AuthoringError(f"{self.source}: {name} = {v} (expected a finite number)")
        if not (self.fx > 0 and self.fy > 0):
            raise AuthoringError(f"{self.source}: fx = {self.fx}, fy = {self.fy} (expected focal lengths > 0)")
        for name in ("width", "height"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise AuthoringError(f"{self.source}: {name} = {v} (expected a size > 0)")

    def at_size(self, width: int, height: int) -> "Intrinsics":
        """The same camera for a ``width`` × ``height`` plate: scaled when the calibration was made at
        another resolution of the same aspect; AuthoringError when the aspects differ."""
        if self.width is None or self.height is None or (self.width, self.height) == (width, height):
            return replace(self, width=width, height=height)
        sx, sy = width / self.width, height / self.height
        if abs(sx / sy - 1.0) > 1e-3:
            raise AuthoringError(f"{self.source}: calibrated at {self.width}x{self.height}, the plate is "
                                  f"{width}x{height} (expected the same aspect, to scale the intrinsics)")
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, width, height,
                          self.source, self.distortion)

    def square(self) -> tuple[float, float]:
        """The one focal length a USD camera (square pixels) can hold — the mean of fx and fy —
        and the relative difference it hides; AuthoringError beyond :data:`MAX_ASPECT_DIFFERENCE`."""
        diff = abs(self.fx - self.fy) / max(self.fx, self.fy)
        if diff > MAX_ASPECT_DIFFERENCE:
            raise AuthoringError(f"{self.source}: fx = {self.fx:g} and fy = {self.fy:g} differ by {diff:.1%} "
                                  f"(expected square pixels within {MAX_ASPECT_DIFFERENCE:.0%}: a USD camera "
                                  "has one focal length)")
        return 0.5 * (self.fx + self.fy), diff


def shift_centres(cx: float, cy: float, centres: str) -> tuple[float, float]:
    """A principal point moved into qcusd's pixels (centres at +0.5) from a source whose pixel
    centres are at ``centres`` ("half": unchanged; "integer": +0.5 px)."""
    if centres not in PIXEL_CENTRES:
        raise AuthoringError(f"pixel centres {centres!r} (expected one of {', '.join(PIXEL_CENTRES)})")
    return (cx + 0.5, cy + 0.5) if centres == "integer" else (cx, cy)


def read_intrinsics(path: str, *, pixel_centres: str | None = None) -> Intrinsics:
    """The intrinsics in a calibration file (see the module docstring); ``pixel_centres``
    overrides the convention the file's kind implies."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read(1 << 20)
    except (OSError, UnicodeDecodeError) as exc:
        raise AuthoringError(f"{path}: cannot read ({exc.__class__.__name__}: {exc})") from None
    if _looks_like_colmap(path, text):
        return _colmap(path, text, pixel_centres or "half")
    data = _load_mapping(path, text)
    return _from_mapping(path, data, pixel_centres)


# --------------------------------------------------------------------------------------------
# YAML / JSON mappings
# --------------------------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads OpenCV's ``!!opencv-matrix`` (a mapping rows/cols/dt/data)."""


_Loader.add_constructor("tag:yaml.org,2002:opencv-matrix", lambda loader, node: loader.construct_mapping(node, deep=True))


def _load_mapping(path: str, text: str) -> dict:
    if path.lower().endswith(".json") or text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise AuthoringError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from None
    else:
        # OpenCV's FileStorage writes "%YAML:1.0", which PyYAML refuses (it reads YAML 1.1 documents)
        text = re.sub(r"^%YAML[: ]1\.0\s*$", "", text, count=1, flags=re.M)
        try:
            data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
        except yaml.YAMLError as exc:
            raise AuthoringError(f"{path}: not YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise AuthoringError(f"{path}: expected a mapping of calibration values, got {type(data).__name__}")
    return data


def _number(path: str, data: dict, *keys: str):
    for k in keys:
        if k in data:
            v = data[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise AuthoringError(f"{path}: {k} = {v!r} (expected a number)")
            return float(v)
    return None


def _matrix(path: str, value, name: str) -> np.ndarray:
    if isinstance(value, dict):  # !!opencv-matrix / ROS {rows, cols, data}
        value = value.get("data")
    try:
        k = np.asarray(value, dtype=np.float64).reshape(3, 3)
    except (TypeError, ValueError):
        raise AuthoringError(f"{path}: {name} (expected 9 numbers, a 3x3 camera matrix)") from None
    if not (k[0, 1] == 0 and k[1, 0] == 0 and k[2, 0] == 0 and k[2, 1] == 0 and k[2, 2] == 1):
        raise AuthoringError(f"{path}: {name} = {k.ravel().tolist()} (expected [fx 0 cx; 0 fy cy; 0 0 1], no skew)")
    return k


def _from_mapping(path: str, data: dict, pixel_centres: str | None) -> Intrinsics:
    width = _number(path, data, "image_width", "width", "xres", "w")
    height = _number(path, data, "image_height", "height", "yres", "h")
    size = dict(width=None if width is None else int(width), height=None if height is None else int(height))
    for name in ("camera_matrix", "cameraMatrix", "K", "k"):
        if name in data:
            k = _matrix(path, data[name], name)
            cx, cy = shift_centres(k[0, 2], k[1, 2], pixel_centres or "integer")
            dist = _distortion(data)
            return Intrinsics(float(k[0, 0]), float(k[1, 1]), cx, cy, source=path, distortion=dist, **size)
    values = [_number(path, data, key) for key in ("fx", "fy", "cx", "cy")]
    if values[1] is None and values[0] is not None:
        values[1] = values[0]
    missing = [key for key, v in zip(("fx", "cx", "cy"), (values[0], values[2], values[3])) if v is None]
    if missing:
        raise AuthoringError(f"{path}: no {', '.join(missing)} (expected camera_matrix/K, or fx, fy, cx, cy)")
    cx, cy = shift_centres(values[2], values[3], pixel_centres or "half")
    return Intrinsics(values[0], values[1], cx, cy, source=path, distortion=_distortion(data), **size)


def _distortion(data: dict) -> tuple[float, ...]:
    for name in ("distortion_coefficients", "dist_coeffs", "D", "d"):
        if name in data:
            v = data[name]
            v = v.get("data") if isinstance(v, dict) else v
            try:
                return tuple(float(x) for x in np.ravel(np.asarray(v, dtype=np.float64)))
            except (TypeError, ValueError):
                return ()
    return ()


# --------------------------------------------------------------------------------------------
# COLMAP cameras.txt
# --------------------------------------------------------------------------------------------


def _looks_like_colmap(path: str, text: str) -> bool:
    if os.path.basename(path).lower() == "cameras.txt":
        return True
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return bool(lines) and lines[0].split()[1:2] != [] and lines[0].split()[1] in _COLMAP_MODELS


def _colmap(path: str, text: str, pixel_centres: str) -> Intrinsics:
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = line.split()
        model = parts[1] if len(parts) > 1 else ""
        if model not in _COLMAP_MODELS:
            raise AuthoringError(f"{path}:{number}: camera model {model!r} (expected one of "
                                  f"{', '.join(_COLMAP_MODELS)})")
        count, single = _COLMAP_MODELS[model]
        try:
            width, height = int(parts[2]), int(parts[3])
            params = [float(v) for v in parts[4:]]
        except (IndexError, ValueError):
            raise AuthoringError(f"{path}:{number}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS…") from None
        if len(params) != count:
            raise AuthoringError(f"{path}:{number}: {model} has {len(params)} parameters (expected {count})")
        if single:
            fx = fy = params[0]
            cx, cy, rest = params[1], params[2], params[3:]
        else:
            fx, fy, cx, cy, rest = params[0], params[1], params[2], params[3], params[4:]
        cx, cy = shift_centres(cx, cy, pixel_centres)
        return Intrinsics(fx, fy, cx, cy, width, height, source=f"{path}:{number} ({model})", distortion=tuple(rest))
    raise AuthoringError(f"{path}: no camera line (expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS…)")
