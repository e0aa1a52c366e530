"""``qcusd eval``: how close a composite is to ground truth, against two baselines.

PSNR over the whole frame and over the *changed region* — pixels where the truth differs from
the plate by more than 3/255 in any channel, dilated by 2 px, plus the CG object's pixels. The
baselines are the plate unchanged and a "paste" (the truth's object pixels over the plate, no
shadows): what a composite without global illumination would give.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from .exceptions import ImageError
from .imageio import read_image
from .imageops import dilate

CHANGE_THRESHOLD = 3.0 / 255.0
DILATION = 2


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio in dB for encoded values in [0, 1] (peak 1)."""
    diff = (np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2
    if mask is not None:
        diff = diff[mask]
    mse = float(np.mean(diff)) if diff.size else 0.0
    return math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)


def changed_region(truth: np.ndarray, plate: np.ndarray, object_mask: np.ndarray | None) -> np.ndarray:
    changed = np.any(np.abs(truth - plate) > CHANGE_THRESHOLD, axis=-1)
    changed = dilate(changed, DILATION)
    if object_mask is not None:
        changed |= object_mask
    return changed


@dataclass
class EvalRow:
    name: str
    psnr_frame: float
    psnr_changed: float


@dataclass
class EvalResult:
    rows: list[EvalRow]
    changed_pixels: int
    total_pixels: int

    def row(self, name: str) -> EvalRow:
        return next(r for r in self.rows if r.name == name)


def evaluate(composite: np.ndarray, truth: np.ndarray, plate: np.ndarray,
             object_mask: np.ndarray | None = None) -> EvalResult:
    """PSNR rows for the composite, the plate and (with an object mask) the paste baseline."""
    region = changed_region(truth, plate, object_mask)
    candidates = [("composite", composite), ("plate", plate)]
    if object_mask is not None:
        paste = np.where(object_mask[..., None], truth, plate)
        candidates.append(("paste", paste))
    rows = [EvalRow(name, psnr(img, truth), psnr(img, truth, region)) for name, img in candidates]
    return EvalResult(rows, int(region.sum()), int(region.size))


def _load_rgb(path: str, shape=None) -> np.ndarray:
    if path.lower().endswith(".exr"):  # a qcusd EXR: its composite is the comp layer, by name
        from .imageio import read_exr

        chans, _ = read_exr(path)
        if all(f"comp.{c}" in chans for c in "RGB"):
            img = np.stack([chans[f"comp.{c}"] for c in "RGB"], -1).astype(np.float32)
        else:
            img = read_image(path, channels=3)
    else:
        img = read_image(path, channels=3)
    if shape is not None and img.shape[:2] != shape:
        raise ImageError(f"{path}: {img.shape[1]}x{img.shape[0]} differs from the truth's "
                         f"{shape[1]}x{shape[0]} (expected the same resolution)")
    return img


def run_eval(composite_path, truth_path, plate_path, *, object_mask=None, as_json=False, out=None) -> int:
    truth = _load_rgb(truth_path)
    composite = _load_rgb(composite_path, truth.shape[:2])
    plate = _load_rgb(plate_path, truth.shape[:2])
    mask = None
    if object_mask:
        mask = read_image(object_mask)[..., 0] > 0.5
        if mask.shape != truth.shape[:2]:
            raise ImageError(f"{object_mask}: resolution differs from the truth's (expected the same)")
    result = evaluate(composite, truth, plate, mask)
    if as_json:
        print(json.dumps(asdict(result), indent=2), file=out)
    else:
        print(f"changed region: {result.changed_pixels} of {result.total_pixels} pixels", file=out)
        print(f"{'image':<10} {'PSNR frame':>11} {'PSNR changed':>13}", file=out)
        for r in result.rows:
            print(f"{r.name:<10} {r.psnr_frame:>10.2f}  {r.psnr_changed:>12.2f}", file=out)
    return 0
