"""Candidate real shadows in the plate (``qcusd shadows``): where a light's shadow already falls,
for ``qc:light:shadowMask`` (Ch. 13.2: the plate's own shadows must not be darkened again).

The method is the shadow-detection literature's ratio against a local lit reference on the same
receiver (e.g. Guo, Dai and Hoiem, "Single-image shadow detection and removal using paired
regions", CVPR 2011; Finlayson et al.'s illumination-invariant chromaticity for the colour test):

1. **Reference.** For each receiver (a proxy's pixels in the G-buffer) and each block of
   ``radius`` pixels, the lit level is the mean colour of the block's pixels between the 60th and
   95th luminance percentiles — the lit part of the block, without its highlights and
   reflections — in linear light. Blocks with too few pixels take their neighbours' values; a
   block 20 % darker than the brightest of its 3×3 block neighbourhood takes that level (so a
   shadow up to two blocks wide is measured against the lit level beside it: choose ``radius``
   about half the widest shadow), and the block grid is interpolated bilinearly.
2. **Ratio.** Y / Y_ref, with Y the Rec.709 luminance: 1 where lit, the light's shadow ratio
   r_s = Y(C_shadow) / Y(C_lit) (from the receiver's shadow-model colours) in its umbra.
3. **Colour test.** A shadow changes the colour as the model's colours say (a sun shadow lit by
   the sky turns blue): the expected umbra colour is ref ⊙ C_shadow / C_lit. A dark pixel whose
   chromaticity is nearer the lit reference's than the expected shadow's, by more than
   ``chroma_tolerance``, is dark material, not shadow (it stays lit in the mask).
4. **Mask** (1 = lit, qcusd's convention): clip((ratio − r_s) / (1 − r_s), 0, 1), so penumbrae
   are soft; 1 off the receivers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import AuthoringError

REC709_Y = np.array([0.2126, 0.7152, 0.0722])
#: the luminance percentiles that make a block's lit level
LIT_PERCENTILES = (60.0, 95.0)
#: a block needs this many receiver pixels to have a level of its own
MIN_BLOCK_PIXELS = 16
#: a block this much darker than a neighbour is taken to lie in a shadow (a falloff of 20 % from
#: one block to the next is far steeper than a light's)
SHADOWED_BLOCK = 0.8


@dataclass(frozen=True)
class RealShadows:
    """The candidate mask (H, W, 1 = lit), the ratio Y/Y_ref (H, W, NaN off the receivers), the
    reference (H, W, 3, linear), the shadow ratio used, and how many dark pixels the colour test
    kept lit."""

    mask: np.ndarray
    ratio: np.ndarray
    reference: np.ndarray
    shadow_ratio: float
    rejected_by_colour: int

    @property
    def shadow_fraction(self) -> float:
        return float(np.mean(self.mask < 0.5))


def _fill(values: np.ndarray, known: np.ndarray, iterations: int = 64) -> np.ndarray:
    """Blocks without a level take the mean of their known neighbours, growing outward."""
    v, k = values.copy(), known.copy()
    for _ in range(iterations):
        if k.all():
            break
        acc = np.zeros_like(v)
        cnt = np.zeros(k.shape)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                sk = np.roll(np.roll(k, dy, 0), dx, 1)
                sv = np.roll(np.roll(v, dy, 0), dx, 1)
                # no wrap-around: a shifted-in border row/column counts as unknown
                if dy == 1:
                    sk[0] = False
                if dy == -1:
                    sk[-1] = False
                if dx == 1:
                    sk[:, 0] = False
                if dx == -1:
                    sk[:, -1] = False
                acc += np.where(sk[..., None], sv, 0.0)
                cnt += sk
        grow = ~k & (cnt > 0)
        v[grow] = acc[grow] / cnt[grow][:, None]
        k = k | grow
    return v


def _brightest_neighbour(levels: np.ndarray) -> np.ndarray:
    """A block whose level is below SHADOWED_BLOCK of the brightest (by luminance) in its 3×3 block
    neighbourhood takes that brightest level: a block inside a shadow up to two blocks wide gets
    the lit level beside the shadow, while lit blocks keep their own (no bias where the light
    falls off smoothly)."""
    by, bx = levels.shape[:2]
    y = levels @ REC709_Y
    pad_y = np.pad(y, 1, constant_values=-np.inf)
    pad_v = np.pad(levels, ((1, 1), (1, 1), (0, 0)), mode="edge")
    best_y, best = y.copy(), levels.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            cy = pad_y[1 + dy:1 + dy + by, 1 + dx:1 + dx + bx]
            cv = pad_v[1 + dy:1 + dy + by, 1 + dx:1 + dx + bx]
            better = cy > best_y
            best_y = np.where(better, cy, best_y)
            best = np.where(better[..., None], cv, best)
    shadowed = y < SHADOWED_BLOCK * best_y
    return np.where(shadowed[..., None], best, levels)


def _upsample(blocks: np.ndarray, block: int, shape: tuple[int, int]) -> np.ndarray:
    """Bilinear interpolation of block-centre values to every pixel centre."""
    h, w = shape
    by, bx = blocks.shape[:2]
    gy = np.clip((np.arange(h) + 0.5) / block - 0.5, 0, by - 1)
    gx = np.clip((np.arange(w) + 0.5) / block - 0.5, 0, bx - 1)
    y0, x0 = np.floor(gy).astype(int), np.floor(gx).astype(int)
    y1, x1 = np.minimum(y0 + 1, by - 1), np.minimum(x0 + 1, bx - 1)
    fy, fx = (gy - y0)[:, None, None], (gx - x0)[None, :, None]
    top = blocks[y0][:, x0] * (1 - fx) + blocks[y0][:, x1] * fx
    bot = blocks[y1][:, x0] * (1 - fx) + blocks[y1][:, x1] * fx
    return top * (1 - fy) + bot * fy


def lit_reference(rgb: np.ndarray, receiver: np.ndarray, radius: int) -> np.ndarray:
    """The local lit colour (H, W, 3) of each pixel's receiver: ``rgb`` linear (H, W, 3),
    ``receiver`` (H, W) int labels (−1: none), blocks of ``radius`` pixels (see the module)."""
    if radius < 4:
        raise AuthoringError(f"--radius {radius}: expected at least 4 pixels")
    h, w = receiver.shape
    by, bx = -(-h // radius), -(-w // radius)
    ref = np.full((h, w, 3), np.nan)
    y = rgb @ REC709_Y
    for label in np.unique(receiver[receiver >= 0]):
        levels = np.zeros((by, bx, 3))
        known = np.zeros((by, bx), bool)
        for j in range(by):
            for i in range(bx):
                sl = (slice(j * radius, (j + 1) * radius), slice(i * radius, (i + 1) * radius))
                sel = receiver[sl] == label
                if sel.sum() < MIN_BLOCK_PIXELS:
                    continue
                yy = y[sl][sel]
                lo, hi = np.percentile(yy, LIT_PERCENTILES)
                pick = (yy >= lo) & (yy <= hi)
                levels[j, i] = rgb[sl][sel][pick].mean(0)
                known[j, i] = True
        if not known.any():
            continue
        full = _upsample(_brightest_neighbour(_fill(levels, known)), radius, (h, w))
        ref[receiver == label] = full[receiver == label]
    return ref


def _chroma(rgb: np.ndarray) -> np.ndarray:
    s = np.maximum(rgb.sum(-1, keepdims=True), 1e-12)
    return (rgb / s)[..., :2]


def find_real_shadows(rgb: np.ndarray, receiver: np.ndarray, lit_color, shadow_color, *, radius: int = 32,
                      chroma_tolerance: float = 0.02) -> RealShadows:
    """Candidate real shadows of one light (module docstring). ``rgb``: the plate in linear light
    (H, W, 3); ``receiver``: (H, W) receiver labels (−1 none); ``lit_color``/``shadow_color``: the
    receiver's shadow-model colours with the light lit and dark (linear), which give the shadow
    ratio and colour change."""
    rgb = np.asarray(rgb, np.float64)
    lit = np.asarray(lit_color, np.float64)
    dark = np.asarray(shadow_color, np.float64)
    if not (np.all(np.isfinite(lit)) and np.all(np.isfinite(dark)) and lit @ REC709_Y > 0):
        raise AuthoringError("shadow model colours: expected finite colours with a lit luminance > 0")
    r_s = float(dark @ REC709_Y / (lit @ REC709_Y))
    if not 0.0 <= r_s < 0.95:
        raise AuthoringError(f"shadow model: the shadow colour's luminance is {r_s:.2f} of the lit one "
                             "(expected a darker shadow, below 0.95, to find it in the plate)")
    ref = lit_reference(rgb, receiver, radius)
    on = np.all(np.isfinite(ref), -1) & (receiver >= 0)
    y_ref = np.where(on, ref @ REC709_Y, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(on & (y_ref > 0), (rgb @ REC709_Y) / y_ref, np.nan)
    mask = np.ones(receiver.shape)
    soft = np.clip((ratio - r_s) / (1.0 - r_s), 0.0, 1.0)
    expected = ref * (dark / np.maximum(lit, 1e-12))
    d_shadow = np.linalg.norm(_chroma(rgb) - _chroma(expected), axis=-1)
    d_lit = np.linalg.norm(_chroma(rgb) - _chroma(ref), axis=-1)
    material = on & (soft < 0.5) & (d_shadow > d_lit + chroma_tolerance)
    mask[on] = soft[on]
    mask[material] = 1.0
    return RealShadows(mask.astype(np.float32), ratio.astype(np.float32), ref.astype(np.float32), r_s,
                       int(material.sum()))
