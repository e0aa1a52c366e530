"""The local lit reference of an image (``qcusd shadows``, ``qcusd report``): what each pixel of a
receiver would look like fully lit, from the lit part of its neighbourhood on the same receiver.

Per receiver (an integer label image) and per block of ``radius`` pixels, the lit level is the
mean colour of the block's pixels between the 60th and 95th luminance percentiles: the lit part
of the block, without its highlights and reflections. Blocks with too few pixels take their
neighbours' values; a block 20 % darker than the brightest of its 3×3 block neighbourhood is
taken to lie in a shadow and takes that level (so a shadow up to two blocks wide is measured
against the lit level beside it); the block grid is interpolated bilinearly to every pixel.
"""

from __future__ import annotations

import numpy as np

from .exceptions import QcusdError

REC709_Y = np.array([0.2126, 0.7152, 0.0722])
#: the luminance percentiles that make a block's lit level
LIT_PERCENTILES = (60.0, 95.0)
#: a block needs this many receiver pixels to have a level of its own
MIN_BLOCK_PIXELS = 16
#: a block this much darker than a neighbour is taken to lie in a shadow (a falloff of 20 % from
#: one block to the next is far steeper than a light's)
SHADOWED_BLOCK = 0.8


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


def lit_reference(rgb: np.ndarray, receiver: np.ndarray, radius: int, cover: np.ndarray | None = None,
                  percentiles: tuple[float, float] = LIT_PERCENTILES) -> np.ndarray:
    """The local lit colour (H, W, 3) of each pixel's receiver: ``rgb`` linear (H, W, 3),
    ``receiver`` (H, W) int labels (−1: none), blocks of ``radius`` pixels (see the module); NaN
    elsewhere. ``cover`` (bool (H, W), one label only): the pixels that get the reference, when
    they are more than the label's own (the shadowed pixels of a receiver whose lit pixels are the
    label). ``percentiles``: the luminance band averaged per block (default the lit part of a
    receiver that holds shadows too; a trimmed mean such as (5, 95) when the labels are lit
    pixels only)."""
    if radius < 4:
        raise QcusdError(f"--radius {radius}: expected a lit-reference block of at least 4 pixels")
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
                lo, hi = np.percentile(yy, percentiles)
                pick = (yy >= lo) & (yy <= hi)
                levels[j, i] = rgb[sl][sel][pick].mean(0)
                known[j, i] = True
        if not known.any():
            continue
        full = _upsample(_brightest_neighbour(_fill(levels, known)), radius, (h, w))
        at = receiver == label if cover is None else np.asarray(cover, bool)
        ref[at] = full[at]
    return ref


