"""``qcusd eval``: how close a composite is to ground truth, against two baselines, and where
its error lies.

PSNR over the whole frame and over the *changed region* — pixels where the truth differs from
the plate by more than 3/255 in any channel, dilated by 2 px, plus the CG object's pixels. The
baselines are the plate unchanged and a "paste" (the truth's object pixels over the plate, no
shadows): what a composite without global illumination would give.

The error budget (beyond the book; issue 13 part 4) splits the changed region into disjoint
parts defined from geometry — the truth's object mask and the AOVs ``qcusd render`` writes into
its EXR — never from the composite's colours. Each changed pixel goes to the first part of this
list whose condition it meets:

1. ``object``: the truth's object mask (> 0.5) eroded by :data:`EDGE_RADIUS` px (a square
   footprint): the object's own pixels, its shading.
2. ``edges``: within :data:`EDGE_RADIUS` px of the object mask's boundary (the mask dilated by
   it, minus the eroded mask): anti-aliasing, mask and silhouette mismatches.
3. ``reflection``: pixels of proxies receiving reflection or refraction (``fresnel.F`` > 0; an
   EXR without a ``fresnel`` layer has no such receivers, as qcusd writes it for every shot
   with mirrors or glass): the object seen in mirrors and glass.
4. ``shadow``: a new shadow, ``shadow.L_i`` < 1 − :data:`AOV_EPS` for some light i.
5. ``contact``: contact / ambient darkening, ``ao.A`` < 1 − :data:`AOV_EPS`.
6. ``rest``: every other changed pixel (colour bleeding beyond the ambient radius, caustics,
   the truth's noise above the change threshold).

Without an object mask there are no ``object``/``edges`` parts; without the EXR (``--exr``, or
the composite itself when it is a qcusd EXR) ``reflection``, ``shadow`` and ``contact`` are
unavailable. An unavailable part's pixels fall into the later parts (``rest`` at the latest),
and the result lists each unavailable part with the reason. Per part: its pixel count, the PSNR of the composite and of each baseline over it
(``None`` for an empty part), and its share of that image's total squared error over the
changed region (the shares of the parts sum to 1).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .aovs import channel, light_count
from .colour import exr_colour_space, from_exr
from .exceptions import ImageError
from .exr_header import index_channels
from .imageio import read_image
from .imageops import dilate, erode

CHANGE_THRESHOLD = 3.0 / 255.0
DILATION = 2
#: the width (px) of the object's edge band on each side of its mask's boundary
EDGE_RADIUS = 2
#: an AOV value below 1 − AOV_EPS marks a new shadow (shadow.L_i) or contact darkening (ao.A)
AOV_EPS = 1e-3
#: the error-budget parts, in their priority order (module docstring)
PARTS = ("object", "edges", "reflection", "shadow", "contact", "rest")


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
class Geometry:
    """The AOVs the error budget's parts are defined from (None: not available).

    ``shadow`` (n, H, W) the fraction of light i reaching the proxy point past the CG object;
    ``ao`` (H, W) its ambient visibility; ``receivers`` (H, W) bool, the pixels of proxies
    receiving reflection or refraction. ``missing`` names, per unavailable part, why."""

    shadow: np.ndarray | None = None
    ao: np.ndarray | None = None
    receivers: np.ndarray | None = None
    missing: dict = field(default_factory=dict)


@dataclass
class PartRow:
    """One part of the changed region: its pixels, and per image (composite, plate, paste) the
    PSNR over it (None when it is empty) and its share of the image's squared error over the
    changed region (None when that error is 0)."""

    name: str
    pixels: int
    psnr: dict
    share: dict


@dataclass
class EvalResult:
    rows: list[EvalRow]
    changed_pixels: int
    total_pixels: int
    parts: list[PartRow] = field(default_factory=list)
    unavailable: dict = field(default_factory=dict)

    def row(self, name: str) -> EvalRow:
        return next(r for r in self.rows if r.name == name)

    def part(self, name: str) -> PartRow:
        return next(p for p in self.parts if p.name == name)


def split_parts(region: np.ndarray, object_mask: np.ndarray | None,
                geometry: Geometry | None = None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The changed region split into the disjoint parts of :data:`PARTS` (module docstring):
    ({part: (H, W) bool}, {unavailable part: reason}). The parts cover ``region`` exactly."""
    # beyond the book (issue 13 part 4): an error budget by geometry, first condition wins
    region = np.asarray(region, bool)
    g = geometry or Geometry(missing={p: "no EXR of the frame (--exr)" for p in ("reflection", "shadow", "contact")})
    unavailable = dict(g.missing)
    cond: dict[str, np.ndarray | None] = {}
    if object_mask is None:
        cond["object"] = cond["edges"] = None
        unavailable.setdefault("object", "no object mask (--object-mask)")
        unavailable.setdefault("edges", "no object mask (--object-mask)")
    else:
        obj = np.asarray(object_mask, bool)
        inner = erode(obj, EDGE_RADIUS)
        cond["object"] = inner
        cond["edges"] = dilate(obj, EDGE_RADIUS) & ~inner
    cond["reflection"] = None if g.receivers is None else np.asarray(g.receivers, bool)
    cond["shadow"] = None if g.shadow is None else np.any(np.asarray(g.shadow) < 1.0 - AOV_EPS, axis=0)
    cond["contact"] = None if g.ao is None else np.asarray(g.ao) < 1.0 - AOV_EPS
    for name in ("reflection", "shadow", "contact"):
        if cond[name] is None:
            unavailable.setdefault(name, "not available")
    parts: dict[str, np.ndarray] = {}
    left = region.copy()
    for name in PARTS[:-1]:
        if cond[name] is None:
            continue
        parts[name] = left & cond[name]
        left &= ~cond[name]
    parts["rest"] = left
    return parts, {k: v for k, v in unavailable.items() if k not in parts}


def part_rows(images: list[tuple[str, np.ndarray]], truth: np.ndarray, region: np.ndarray,
              parts: dict[str, np.ndarray]) -> list[PartRow]:
    """Per part: pixels, PSNR of each image over it, its share of the image's squared error
    over ``region`` (pure numpy)."""
    err = {name: np.sum((np.asarray(img, np.float64) - np.asarray(truth, np.float64)) ** 2, axis=-1)
           for name, img in images}
    total = {name: float(e[region].sum()) for name, e in err.items()}
    channels = np.asarray(truth).shape[-1]
    rows = []
    for part in PARTS:
        if part not in parts:
            continue
        m = parts[part]
        n = int(m.sum())
        ps, sh = {}, {}
        for name, _ in images:
            sse = float(err[name][m].sum())
            ps[name] = None if n == 0 else (math.inf if sse == 0.0 else 10.0 * math.log10(channels * n / sse))
            sh[name] = None if total[name] == 0.0 else sse / total[name]
        rows.append(PartRow(part, n, ps, sh))
    return rows


def evaluate(composite: np.ndarray, truth: np.ndarray, plate: np.ndarray,
             object_mask: np.ndarray | None = None, geometry: Geometry | None = None) -> EvalResult:
    """PSNR rows for the composite, the plate and (with an object mask) the paste baseline,
    and the error budget by part (module docstring)."""
    region = changed_region(truth, plate, object_mask)
    candidates = [("composite", composite), ("plate", plate)]
    if object_mask is not None:
        paste = np.where(object_mask[..., None], truth, plate)
        candidates.append(("paste", paste))
    rows = [EvalRow(name, psnr(img, truth), psnr(img, truth, region)) for name, img in candidates]
    parts, unavailable = split_parts(region, object_mask, geometry)
    return EvalResult(rows, int(region.sum()), int(region.size), part_rows(candidates, truth, region, parts),
                      unavailable)


def geometry_from_exr(path: str, shape=None) -> Geometry:
    """The error budget's AOVs from an EXR ``qcusd render`` wrote (layers shadow.L*, ao.A,
    fresnel.F; see :mod:`qcusd.aovs`). A missing layer makes its part unavailable."""
    from .imageio import read_exr

    chans = index_channels(*read_exr(path))  # per-light channels by index (shadow.Sun → shadow.L0)
    some = next(iter(chans.values()), None)
    if shape is not None and some is not None and some.shape != tuple(shape):
        raise ImageError(f"{path}: {some.shape[1]}x{some.shape[0]} differs from the truth's "
                         f"{shape[1]}x{shape[0]} (expected the same resolution)")
    g = Geometry()
    n = light_count(chans, "shadow")
    if n:
        g.shadow = np.stack([chans[channel("shadow", f"L{i}")] for i in range(n)])
    else:
        g.missing["shadow"] = f"{path} has no shadow.L0 layer"
    if channel("ao", "A") in chans:
        g.ao = chans[channel("ao", "A")]
    else:
        g.missing["contact"] = f"{path} has no ao.A layer"
    if channel("fresnel", "F") in chans:
        g.receivers = chans[channel("fresnel", "F")] > 0.0
    elif n or g.ao is not None:  # a qcusd EXR without mirror or glass receivers
        g.receivers = np.zeros(some.shape, bool)
    else:
        g.missing["reflection"] = f"{path} has no fresnel.F layer"
    return g


def _load_rgb(path: str, shape=None) -> np.ndarray:
    if path.lower().endswith(".exr"):  # a qcusd EXR: its composite is the rgba layer (R, G, B), by name
        from .imageio import read_exr

        raw, header = read_exr(path)
        chans = index_channels(raw, header)  # comp.R of an earlier version → R
        names = [channel("rgba", c) for c in "RGB"]
        if all(n in chans for n in names):
            img = np.stack([chans[n] for n in names], -1).astype(np.float32)
            # scores are in the plate's values: back from the EXR's scene-linear working space
            _, plate_space = exr_colour_space(header)
            if plate_space is not None:
                img = from_exr(img, header, plate_space)
        else:
            img = read_image(path, channels=3)
    else:
        img = read_image(path, channels=3)
    if shape is not None and img.shape[:2] != shape:
        raise ImageError(f"{path}: {img.shape[1]}x{img.shape[0]} differs from the truth's "
                         f"{shape[1]}x{shape[0]} (expected the same resolution)")
    return img


def _is_qcusd_exr(path: str) -> bool:
    if not path.lower().endswith(".exr"):
        return False
    from .imageio import read_exr

    chans, header = read_exr(path)
    return "ao.A" in chans or "shadow.L0" in index_channels(chans, header)


def run_eval(composite_path, truth_path, plate_path, *, object_mask=None, exr=None, as_json=False,
             out=None) -> int:
    truth = _load_rgb(truth_path)
    composite = _load_rgb(composite_path, truth.shape[:2])
    plate = _load_rgb(plate_path, truth.shape[:2])
    mask = None
    if object_mask:
        mask = read_image(object_mask)[..., 0] > 0.5
        if mask.shape != truth.shape[:2]:
            raise ImageError(f"{object_mask}: resolution differs from the truth's (expected the same)")
    if exr is None and _is_qcusd_exr(composite_path):
        exr = composite_path
    geometry = geometry_from_exr(exr, truth.shape[:2]) if exr else None
    result = evaluate(composite, truth, plate, mask, geometry)
    if as_json:
        print(json.dumps(asdict(result), indent=2), file=out)
        return 0
    print(f"changed region: {result.changed_pixels} of {result.total_pixels} pixels", file=out)
    print(f"{'image':<10} {'PSNR frame':>11} {'PSNR changed':>13}", file=out)
    for r in result.rows:
        print(f"{r.name:<10} {r.psnr_frame:>10.2f}  {r.psnr_changed:>12.2f}", file=out)
    for line in format_parts(result):
        print(line, file=out)
    return 0


def format_parts(result: EvalResult) -> list[str]:
    """The error budget as text lines: one per part (PSNR dB and share of the squared error)."""
    names = [r.name for r in result.rows]
    f = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    lines = ["error budget over the changed region (PSNR dB / share of the squared error):",
             f"{'part':<11} {'pixels':>7} " + " ".join(f"{n:>16}" for n in names)]
    for p in result.parts:
        cells = [f"{f(p.psnr[n]):>7} / {'-' if p.share[n] is None else f'{100 * p.share[n]:.1f}%':>6}"
                 for n in names]
        lines.append(f"{p.name:<11} {p.pixels:>7} " + " ".join(f"{c:>16}" for c in cells))
    for name, why in result.unavailable.items():
        lines.append(f"{name:<11} unavailable: {why} (its pixels are counted in the later parts)")
    return lines
