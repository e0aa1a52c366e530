"""``qcusd sample``: author a QcShadowModel's control colours from the plate (Ch. 9.1, 12, 13).

A shadow model of n lights holds 2^n plate colours ``C_k``, ``k = Σ L_i 2^i`` (L_i = 1: lit by
light i). A *combination* is written as n characters ``L0 L1 … L(n−1)`` (the book's subscript
order C_{L0,L1,L2}): ``"011"`` is L0 dark, L1 and L2 lit, i.e. index k = 2 + 4 = 6.

Each colour is the average of an n×n kernel (``qc:kernel``, Ch. 9.1: "average colors using a
nxn kernel to better avoid local imperfections") of the plate, in the plate's encoded values
(the compositor decodes them when ``qc:colorSpace = "linear"``). A sample is a pixel ``x,y``
(the kernel centred there) or a small rectangle ``x0,y0,x1,y1`` (inclusive; the mean of the
kernel averages of all its pixels, the recorded ``qc:pixels`` entry is its centre). Several
samples of one combination are averaged.

Automatic choice (no samples given, or ``auto=True`` for the missing ones): when every light
of the model has a plate shadow mask (``qc:light:shadowMask``, 1 = lit), the pixels of each
combination are those of the model's region (``qc:region`` > 0.5; the whole plate without one)
where every mask is within ``tolerance`` of the combination's 0/1 state (the soft penumbrae
excluded). For each combination the tool takes a pixel at least ``margin`` pixels from every
edge of that set (an octagonal distance transform by repeated erosion, numpy only; twice the
margin when such pixels exist), and among those the one nearest to the centroid of the plate's
real shadows in the region (the pixels not lit by every light): the book's advice that the 2^n
colours be sampled in one local region, where the drop-off terms T(d_i, r_i) are about the
same (Ch. 12.1, "Shadow is more important than Shading").

Checks, one line each: a combination with no sample (missing) and, for every light i and every
pair of combinations that differ only in L_i, a "lit" sample that is darker than its "shadow"
sample in every channel, or brighter in none (inconsistent: the model would brighten the
plate where a new shadow of light i falls). Missing colours keep the values the model already has,
if it has 2^n of them; otherwise nothing is written.

Output: in place (the shot's root layer), or into a new layer ``layer`` that sublayers the
shot and holds only the new opinions. The file is written under a temporary name and renamed.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from .exceptions import QcusdError
from .imageops import box_mean

__all__ = [
    "SampleError", "Sample", "ModelRequest", "parse_combo", "parse_region", "combo_label",
    "kernel_means", "sample_color", "combination_masks", "edge_distance", "auto_pixels",
    "check_colors", "sample_shot", "run_sample",
]

DEFAULT_TOLERANCE = 0.02


class SampleError(QcusdError):
    """Bad input to ``qcusd sample`` (one line, exit 2, nothing written)."""


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------


def combo_label(k: int, n: int) -> str:
    """The combination string ``L0 L1 … L(n−1)`` of index k."""
    return "".join("1" if (k >> i) & 1 else "0" for i in range(n))


def _describe(k: int, n: int) -> str:
    return ", ".join(f"L{i} {'lit' if (k >> i) & 1 else 'dark'}" for i in range(n))


def parse_combo(label: str, n: int) -> int:
    """Index k of a combination string ``L0…L(n−1)`` of 0/1 characters."""
    s = str(label).strip()
    if len(s) != n or any(c not in "01" for c in s):
        raise SampleError(f"combination {label!r}: expected {n} characters of 0/1 (L0…L{n - 1}, "
                          f"1 = lit), e.g. {'1' * n!r}")
    return sum(1 << i for i, c in enumerate(s) if c == "1")


def parse_region(value, what: str) -> tuple[int, int, int, int]:
    """``x,y`` or ``x0,y0,x1,y1`` (a string or a list of ints) → inclusive (x0, y0, x1, y1)."""
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", "").split(",") if p != ""]
    else:
        parts = list(value) if isinstance(value, (list, tuple)) else [value]
    try:
        nums = [int(p) if not isinstance(p, float) or float(p).is_integer() else None for p in parts]
    except (TypeError, ValueError):
        nums = [None]
    if len(nums) not in (2, 4) or any(v is None for v in nums):
        raise SampleError(f"{what}: {value!r} is not 'x,y' or 'x0,y0,x1,y1' (integer pixels)")
    if len(nums) == 2:
        x, y = nums
        return x, y, x, y
    x0, y0, x1, y1 = nums
    if x1 < x0 or y1 < y0:
        raise SampleError(f"{what}: rectangle {value!r} has x1 < x0 or y1 < y0")
    return x0, y0, x1, y1


@dataclass
class ModelRequest:
    """What to sample for one shadow model: samples per combination index, the ambient sample."""

    model: str | None = None
    combos: dict[int, list[tuple[int, int, int, int]]] = field(default_factory=dict)
    combo_text: dict[str, list] = field(default_factory=dict)  # label → raw values, parsed once n is known
    ambient: list[tuple[int, int, int, int]] = field(default_factory=list)


def _requests_from_json(path: str) -> list[ModelRequest]:
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as exc:
        raise SampleError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise SampleError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from None
    entries = data.get("models") if isinstance(data, dict) and "models" in data else [data]
    if not isinstance(entries, list):
        raise SampleError(f"{path}: 'models' must be a list of {{model, combos, ambient}} objects")
    out = []
    for e in entries:
        if not isinstance(e, dict):
            raise SampleError(f"{path}: each entry must be an object with 'model', 'combos', 'ambient'")
        unknown = set(e) - {"model", "combos", "ambient", "kernel"}
        if unknown:
            raise SampleError(f"{path}: unknown key(s) {sorted(unknown)} (expected model, combos, ambient)")
        req = ModelRequest(model=e.get("model"))
        combos = e.get("combos", {})
        if not isinstance(combos, dict):
            raise SampleError(f"{path}: 'combos' must map 'L0…Ln-1' strings to pixels/rectangles")
        for label, v in combos.items():
            many = v if (isinstance(v, list) and v and isinstance(v[0], (list, tuple, str))) else [v]
            req.combo_text.setdefault(str(label), []).extend(many)
        amb = e.get("ambient")
        if amb is not None:
            many = amb if (isinstance(amb, list) and amb and isinstance(amb[0], (list, tuple, str))) else [amb]
            req.ambient = [parse_region(a, f"{path}: ambient") for a in many]
        out.append(req)
    return out


# --------------------------------------------------------------------------------------------
# Colours
# --------------------------------------------------------------------------------------------


def kernel_means(plate: np.ndarray, k: int) -> np.ndarray:
    """The k×k box mean (H, W, 3) float64 at every pixel whose window fits (NaN elsewhere)."""
    return box_mean(plate, k)


def sample_color(means: np.ndarray, rect: tuple[int, int, int, int], k: int, what: str) -> tuple[np.ndarray, tuple[int, int]]:
    """The mean of the kernel averages over an inclusive rectangle and its centre pixel."""
    x0, y0, x1, y1 = rect
    h, w = means.shape[:2]
    r = k // 2
    if x0 - r < 0 or y0 - r < 0 or x1 + r >= w or y1 + r >= h:
        where = f"pixel ({x0}, {y0})" if (x0, y0) == (x1, y1) else f"rectangle ({x0}, {y0})–({x1}, {y1})"
        raise SampleError(f"{what}: {where} with its {k}×{k} kernel is not inside the {w}×{h} plate")
    block = means[y0:y1 + 1, x0:x1 + 1].reshape(-1, means.shape[-1])
    return block.mean(axis=0), ((x0 + x1) // 2, (y0 + y1) // 2)


def combination_masks(lit: list[np.ndarray], region: np.ndarray | None, tolerance: float = DEFAULT_TOLERANCE) -> list[np.ndarray]:
    """Per combination k (2^n), the boolean pixels of the region where every light's mask is
    within ``tolerance`` of the combination's state (1 = lit)."""
    n = len(lit)
    base = np.ones(lit[0].shape, bool) if region is None else (np.asarray(region) > 0.5)
    out = []
    for k in range(1 << n):
        m = base.copy()
        for i, o in enumerate(lit):
            o = np.asarray(o, dtype=np.float32)
            m &= (o >= 1.0 - tolerance) if (k >> i) & 1 else (o <= tolerance)
        out.append(m)
    return out


def edge_distance(mask: np.ndarray, cap: int) -> np.ndarray:
    """Approximate distance (pixels, int) of each True pixel to the nearest False pixel or the
    image border, capped at ``cap``: the number of erosions it survives, alternating a 4- and an
    8-neighbourhood (an octagonal metric within ~8 % of Euclidean)."""
    cur = np.asarray(mask, bool).copy()
    dist = np.zeros(cur.shape, np.int32)
    for step in range(cap):
        if not cur.any():
            break
        dist += cur
        p = np.pad(cur, 1, constant_values=False)
        nxt = cur & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
        if step % 2 == 1:
            nxt &= p[:-2, :-2] & p[:-2, 2:] & p[2:, :-2] & p[2:, 2:]
        cur = nxt
    return dist


def auto_pixels(combos: list[np.ndarray], k: int, margin: int | None = None,
                anchor: tuple[float, float] | None = None) -> list[tuple[int, int] | None]:
    """One sample pixel per combination (or None when it has no pixel far enough from its
    edges): see the module docstring."""
    margin = max(k // 2 + 1, k if margin is None else int(margin))
    cap = 2 * margin
    shape = combos[0].shape
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    if anchor is None:
        # the mean of the combinations' centroids: every combination weighs the same, however
        # large its region (the fully lit floor or the outside of a spot cone would dominate)
        cents = [(float(np.mean(np.nonzero(m)[1])), float(np.mean(np.nonzero(m)[0]))) for m in combos if m.any()]
        if cents:
            anchor = (float(np.mean([c[0] for c in cents])), float(np.mean([c[1] for c in cents])))
        else:
            anchor = ((shape[1] - 1) / 2.0, (shape[0] - 1) / 2.0)
    ax, ay = anchor
    d2 = (xx - ax) ** 2 + (yy - ay) ** 2
    out: list[tuple[int, int] | None] = []
    for m in combos:
        dist = edge_distance(m, cap)
        for need in (cap, margin):
            ok = dist >= need
            if ok.any():
                score = np.where(ok, d2 - 1e-3 * dist, np.inf)
                y, x = np.unravel_index(int(np.argmin(score)), shape)
                out.append((int(x), int(y)))
                break
        else:
            out.append(None)
    return out


def check_colors(colors: dict[int, np.ndarray], n: int) -> list[str]:
    """One line per missing combination and per inconsistent pair (a lit sample darker than its
    shadow sample in every channel)."""
    lines = []
    for k in range(1 << n):
        if k not in colors:
            lines.append(f"missing: combination {combo_label(k, n)} ({_describe(k, n)}) has no sample")
    for i in range(n):
        for k in range(1 << n):
            if (k >> i) & 1:
                continue
            lit = k | (1 << i)
            if k not in colors or lit not in colors:
                continue
            c_lit, c_dark = np.asarray(colors[lit]), np.asarray(colors[k])
            if np.all(c_lit <= c_dark) and np.any(c_lit < c_dark):
                how = "in every channel" if np.all(c_lit < c_dark) else "in no channel brighter"
                lines.append(
                    f"inconsistent: combination {combo_label(lit, n)} (L{i} lit) "
                    f"{_fmt(c_lit)} is darker than {combo_label(k, n)} (L{i} dark) "
                    f"{_fmt(c_dark)} {how}")
    return lines


def _fmt(c) -> str:
    return "(" + ", ".join(f"{255.0 * float(v):.1f}" for v in c) + ")/255"


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------


@dataclass
class Sample:
    """The result for one shadow model."""

    model: str
    n: int
    colors: dict[int, np.ndarray]
    pixels: dict[int, tuple[int, int]]
    auto: set[int]
    ambient: np.ndarray | None
    ambient_pixel: tuple[int, int] | None
    report: list[str]
    written: bool = False


def _raise_relevant_problems(shot, requests) -> None:
    """Stop on the shot's problems that concern what is sampled: the plate, the named shadow
    models (except their colours and pixels, which this tool writes) and their lights. Problems
    elsewhere (a material, a proxy) do not keep a user from authoring colours."""
    from . import schema as qc

    names = {r.model for r in requests if r.model}
    if not names:
        names = {s.path for s in shot.shadow_models}
    light_paths = set()
    for s in shot.shadow_models:
        if s.path in names:
            light_paths |= {l.path for l in shot.lights if l.index in s.light_indices and l.kind.casts_shadows}
    plate = {shot.plate.prim} if shot.plate is not None else set()
    skip = {qc.Tokens.qcColors, qc.Tokens.qcPixels}
    for problem in shot.problems:
        if problem.where in names and problem.prop not in skip:
            raise SampleError(str(problem))
        if problem.where in light_paths | plate:
            raise SampleError(str(problem))


def _check_new_layer(layer: str, shot) -> None:
    """``--layer`` must name a new USD file in an existing folder: writing over an existing layer
    would lose what it holds, and over one the shot already uses would make a sublayer cycle."""
    ext = os.path.splitext(layer)[1].lower()
    if ext not in (".usda", ".usdc", ".usd"):
        raise SampleError(f"--layer {layer}: expected a .usda, .usdc or .usd file name")
    folder = os.path.dirname(os.path.abspath(layer))
    if not os.path.isdir(folder):
        raise SampleError(f"--layer {layer}: folder {folder} does not exist (expected an existing folder)")
    if os.path.exists(layer):
        used = {os.path.realpath(l.realPath) for l in shot.stage.GetUsedLayers() if l.realPath}
        why = "the shot already uses it (a sublayer cycle)" if os.path.realpath(layer) in used else \
            "it would be overwritten"
        raise SampleError(f"--layer {layer}: exists and {why} (expected a new file; sample in place or "
                          "name a new layer)")


def sample_shot(shot_path: str, requests: list[ModelRequest], *, kernel: int | None = None,
                auto: bool = False, tolerance: float = DEFAULT_TOLERANCE, margin: int | None = None,
                near: tuple[float, float] | None = None, layer: str | None = None,
                dry_run: bool = False) -> list[Sample]:
    """Sample every requested model, write the result (unless ``dry_run``) and return it.

    Raises:
        SampleError / ShotError: bad input; nothing is written then.
    """
    from pxr import Gf, Sdf, Usd, Vt

    from . import schema as qc
    from .shot import read_shot

    shot = read_shot(shot_path)
    if shot.plate is None:
        raise SampleError(f"{shot_path}: no QcPlate (expected one to sample colours from)")
    if kernel is not None and (kernel < 1 or kernel % 2 == 0):
        raise SampleError(f"--kernel {kernel}: expected an odd size >= 1")
    if near is not None and not (0 <= near[0] < shot.plate.width and 0 <= near[1] < shot.plate.height):
        raise SampleError(f"--near {near[0]:g},{near[1]:g}: outside the {shot.plate.width}x{shot.plate.height} "
                          "plate (expected a plate pixel)")
    if not (0.0 <= tolerance < 0.5):
        raise SampleError(f"--tolerance {tolerance}: expected a value in [0, 0.5)")
    if margin is not None and margin < 0:
        raise SampleError(f"--margin {margin}: expected ≥ 0 pixels")
    if layer is not None:
        _check_new_layer(layer, shot)
    _raise_relevant_problems(shot, requests)
    time = shot.frames[0] if shot.frames else 0.0
    plate = shot.plate.pixels(time)
    stage = shot.stage
    models = {s.path: (i, s) for i, s in enumerate(shot.shadow_models)}
    if not models:
        raise SampleError(f"{shot_path}: no QcShadowModel (expected one to write the colours into)")
    if layer is not None and os.path.abspath(layer) == os.path.abspath(shot_path):
        raise SampleError(f"--layer {layer}: is the shot itself (omit --layer to write in place)")

    lights_by_index = {l.index: l for l in shot.lights if l.indexed}
    results: list[Sample] = []
    seen_models = set()
    for req in requests:
        path = req.model
        if path is None:
            if len(models) != 1:
                raise SampleError(f"{shot_path}: {len(models)} QcShadowModels {sorted(models)}; name one "
                                  "with --model (or 'model' in the JSON)")
            path = next(iter(models))
        if path not in models:
            raise SampleError(f"--model {path}: not a QcShadowModel of {shot_path} (expected one of "
                              f"{sorted(models)})")
        if path in seen_models:
            raise SampleError(f"model {path} is named twice")
        seen_models.add(path)
        _, spec = models[path]
        n = len(spec.light_indices)
        if n == 0:
            raise SampleError(f"<{path}>.qc:lights: no lights (expected L0…Ln−1)")
        prim = stage.GetPrimAtPath(path)
        sch = qc.ShadowModel(prim)
        k_attr = sch.GetKernelAttr()
        k = int(kernel if kernel is not None else (k_attr.Get() if k_attr and k_attr.Get() is not None else 5))
        if k < 1 or k % 2 == 0:
            raise SampleError(f"<{path}>.qc:kernel = {k}: expected an odd size >= 1")
        means = kernel_means(plate, k)

        combos = dict(req.combos)
        for label, values in req.combo_text.items():
            idx = parse_combo(label, n)
            combos.setdefault(idx, []).extend(parse_region(v, f"combination {label}") for v in values)
        colors: dict[int, np.ndarray] = {}
        pixels: dict[int, tuple[int, int]] = {}
        for idx in sorted(combos):
            cs = []
            for rect in combos[idx]:
                c, centre = sample_color(means, rect, k, f"combination {combo_label(idx, n)}")
                cs.append(c)
                pixels.setdefault(idx, centre)
            colors[idx] = np.mean(cs, axis=0)

        auto_set: set[int] = set()
        want_auto = auto or (not combos)
        if want_auto:
            masks = [lights_by_index[i].shadow_mask if i in lights_by_index else None for i in spec.light_indices]
            if any(m is None for m in masks):
                missing = [f"L{j}" for j, m in enumerate(masks) if m is None]
                raise SampleError(f"<{path}>: automatic sampling needs every light's qc:light:shadowMask; "
                                  f"{', '.join(missing)} ha{'s' if len(missing) == 1 else 've'} none "
                                  "(give pixels with --combo instead)")
            sets = combination_masks(masks, spec.region, tolerance)
            picks = auto_pixels(sets, k, margin, near)
            for idx, xy in enumerate(picks):
                if idx in colors or xy is None:
                    continue
                c, centre = sample_color(means, (xy[0], xy[1], xy[0], xy[1]), k, f"combination {combo_label(idx, n)}")
                colors[idx], pixels[idx] = c, centre
                auto_set.add(idx)

        ambient = ambient_px = None
        if req.ambient:
            cs = []
            for rect in req.ambient:
                c, centre = sample_color(means, rect, k, "ambient")
                cs.append(c)
                ambient_px = ambient_px or centre
            ambient = np.mean(cs, axis=0)

        report = [f"<{path}>: {line}" for line in check_colors(colors, n)]
        results.append(Sample(path, n, colors, pixels, auto_set, ambient, ambient_px, report))

    # ---- write (all models in one file), only when every model is complete
    old_colors = {}
    for r in results:
        attr = qc.ShadowModel(stage.GetPrimAtPath(r.model)).GetColorsAttr()
        old = np.asarray(attr.Get() if attr and attr.Get() is not None else [], dtype=np.float64).reshape(-1, 3)
        oldp_attr = qc.ShadowModel(stage.GetPrimAtPath(r.model)).GetPixelsAttr()
        oldp = np.asarray(oldp_attr.Get() if oldp_attr and oldp_attr.Get() is not None else [], dtype=np.int64).reshape(-1, 2)
        old_colors[r.model] = (old, oldp)
    complete = all(len(r.colors) == 1 << r.n or len(old_colors[r.model][0]) == 1 << r.n for r in results)
    for r in results:
        missing = [idx for idx in range(1 << r.n) if idx not in r.colors]
        if missing and len(old_colors[r.model][0]) == 1 << r.n:
            r.report.append(f"<{r.model}>: kept the existing colour of {', '.join(combo_label(i, r.n) for i in missing)}")
    if dry_run or not complete:
        if not complete:
            for r in results:
                r.report.append(f"<{r.model}>: not written (some combinations have no colour)")
        return results

    if layer is None:
        target = stage.GetRootLayer()
        stage.SetEditTarget(Usd.EditTarget(target))
    else:
        target = stage.GetSessionLayer()
        target.Clear()
        stage.SetEditTarget(Usd.EditTarget(target))
    for r in results:
        sch = qc.ShadowModel(stage.GetPrimAtPath(r.model))
        old, oldp = old_colors[r.model]
        cols, pix = [], []
        for idx in range(1 << r.n):
            c = r.colors.get(idx, old[idx] if idx < len(old) else None)
            p = r.pixels.get(idx, tuple(oldp[idx]) if idx < len(oldp) else (-1, -1))
            cols.append(Gf.Vec3f(*[float(v) for v in c]))
            pix.append(Gf.Vec2i(int(p[0]), int(p[1])))
        sch.CreateColorsAttr().Set(Vt.Vec3fArray(cols))
        sch.CreatePixelsAttr().Set(Vt.Vec2iArray(pix))
        if kernel is not None:
            sch.CreateKernelAttr().Set(int(kernel))
        if r.ambient is not None:
            sch.CreateAmbientColorAttr().Set(Gf.Vec3f(*[float(v) for v in r.ambient]))
            sch.CreateAmbientPixelAttr().Set(Gf.Vec2i(*r.ambient_pixel))
        r.written = True

    from .imageio import atomic_path

    if layer is None:
        out_path = target.realPath or shot_path
        with atomic_path(out_path) as tmp:
            if not target.Export(tmp):
                raise SampleError(f"{out_path}: cannot write")
        target.Reload(True)  # the layer registry now holds what is on disk
    else:
        out = Sdf.Layer.CreateAnonymous(".usda")
        out.TransferContent(target)
        rel = os.path.relpath(os.path.abspath(shot_path), os.path.dirname(os.path.abspath(layer)))
        out.subLayerPaths.append(rel.replace(os.sep, "/"))
        out.documentation = f"qcusd sample: control colours for {os.path.basename(shot_path)}"
        # stage metadata is read from the root layer only: carry the shot's over
        root = stage.GetRootLayer()
        if root.HasStartTimeCode():
            out.startTimeCode = root.startTimeCode
        if root.HasEndTimeCode():
            out.endTimeCode = root.endTimeCode
        if root.HasTimeCodesPerSecond():
            out.timeCodesPerSecond = root.timeCodesPerSecond
        if root.HasFramesPerSecond():
            out.framesPerSecond = root.framesPerSecond
        if root.defaultPrim:
            out.defaultPrim = root.defaultPrim
        rp = root.pseudoRoot
        for key in ("upAxis", "metersPerUnit"):
            if rp.HasInfo(key):
                out.pseudoRoot.SetInfo(key, rp.GetInfo(key))
        with atomic_path(layer) as tmp:
            if not out.Export(tmp):
                raise SampleError(f"{layer}: cannot write")
        target.Clear()
    return results


def run_sample(shot_path: str, *, model: str | None = None, combos: list[str] | None = None,
               ambient: list[str] | None = None, json_path: str | None = None, kernel: int | None = None,
               auto: bool = False, tolerance: float = DEFAULT_TOLERANCE, margin: int | None = None,
               near: str | None = None, layer: str | None = None, dry_run: bool = False,
               out=None) -> int:
    """The ``qcusd sample`` command: 0 when every combination is sampled and consistent, 1 when
    something was reported (written anyway when complete), 2 (via SampleError) on bad input."""
    out = out or sys.stdout
    requests: list[ModelRequest] = []
    if json_path is not None:
        requests.extend(_requests_from_json(json_path))
        if model is not None:
            for r in requests:
                if r.model is None:
                    r.model = model
    if combos or ambient or not requests:
        req = ModelRequest(model=model)
        for text in combos or []:
            label, sep, value = str(text).partition(":")
            if not sep:
                raise SampleError(f"--combo {text!r}: expected 'L0…Ln-1:x,y' or 'L0…Ln-1:x0,y0,x1,y1'")
            req.combo_text.setdefault(label.strip(), []).append(value)
        req.ambient = [parse_region(a, "--ambient") for a in ambient or []]
        if json_path is not None and any(r.model == req.model for r in requests):
            base = next(r for r in requests if r.model == req.model)
            for label, v in req.combo_text.items():
                base.combo_text.setdefault(label, []).extend(v)
            base.ambient.extend(req.ambient)
        else:
            requests.append(req)
    near_xy = None
    if near is not None:
        x0, y0, _, _ = parse_region(near, "--near")
        near_xy = (float(x0), float(y0))
    results = sample_shot(shot_path, requests, kernel=kernel, auto=auto, tolerance=tolerance, margin=margin,
                          near=near_xy, layer=layer, dry_run=dry_run)
    bad = False
    for r in results:
        print(f"{r.model}  ({r.n} light{'s' if r.n != 1 else ''}, {1 << r.n} combinations)", file=out)
        for idx in range(1 << r.n):
            if idx in r.colors:
                how = "auto" if idx in r.auto else "given"
                print(f"  {combo_label(idx, r.n)}  k={idx:<3d} pixel {r.pixels[idx]}  {_fmt(r.colors[idx])}  ({how})",
                      file=out)
        if r.ambient is not None:
            print(f"  ambient      pixel {r.ambient_pixel}  {_fmt(r.ambient)}", file=out)
        for line in r.report:
            print(line, file=out)
            bad = True
        if r.written:
            print(f"  written to {layer or shot_path}", file=out)
    return 1 if bad else 0
