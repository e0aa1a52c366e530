"""Candidate real shadows in the plate (``qcusd shadows``): where a light's shadow already falls,
for ``qc:light:shadowMask`` (Ch. 13.2: the plate's own shadows must not be darkened again).

The method is the shadow-detection literature's ratio against a local lit reference on the same
receiver (e.g. Guo, Dai and Hoiem, "Single-image shadow detection and removal using paired
regions", CVPR 2011; Finlayson et al.'s illumination-invariant chromaticity for the colour test):

1. **Reference.** For each receiver (a proxy's pixels in the G-buffer), the local lit colour in
   linear light (:mod:`qcusd.lit_reference`: robust percentiles per block of ``radius`` pixels,
   shadowed blocks taking their lit neighbour's level; choose ``radius`` about half the widest
   shadow).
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
from ..lit_reference import REC709_Y, lit_reference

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
