"""Caustics (Akleman, Ch. 17): a CG object changes the caustics already in the plate.

The plate ``I_plate`` shows the caustics of a real transparent object; ``I_causticFree``
(``qc:causticFreeFile``) is the same plate with them painted out, as if the transparent object
were a diffuse one casting an ordinary shadow. With ``I_S`` the *new* visibility of the light
that makes the caustics (``qc:causticLight``, the ``shadow.L{i}`` AOV; 1 = lit, 0 = in the CG
object's shadow)::

    I_F = I_plate · I_S + (1 − I_S) · I_causticFree

(the book's text names the two images the other way round than its Fig. 17.3; the figure is
right). Where the CG object does not shadow the light I_S = 1 and the plate comes out
bit-for-bit; in its full shadow the caustics disappear and the caustic-free plate remains.

For a *transparent* CG object the book replaces I_S by the object's own caustic image, scaled
so that its maximum is 1 (:func:`caustic_visibility`).

The blend is applied to the plate (in its encoded values, like the rest of the book's
algebra) before the frame is composited (:func:`remove_caustics`, called by :mod:`qcusd.pipeline`). The light's
``qc:light:shadowMask`` then describes the *caustic-free* plate's lit state (0 inside the
transparent object's shadow), so that the new shadow is not applied twice where the blend
already put the caustic-free shadow colour.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qcusd.values import AOVs, GBuffer, ReceiverPasses

from .errors import CompositeInputError
from .shadows import pixel_visibility

__all__ = ["apply_caustics", "caustic_visibility", "remove_caustics"]


def apply_caustics(plate: ArrayLike, caustic_free: ArrayLike, visibility: ArrayLike) -> NDArray[np.float32]:
    """I_F = I_plate·I_S + (1 − I_S)·I_causticFree, per pixel and channel.

    ``plate`` and ``caustic_free`` are (H, W, C) images, ``visibility`` (H, W) or (H, W, C).
    Where I_S == 1 the result is the plate exactly (bit for bit), where I_S == 0 the
    caustic-free plate exactly. Nothing is clamped.
    """
    p = np.asarray(plate, dtype=np.float32)
    c = np.asarray(caustic_free, dtype=np.float32)
    s = np.asarray(visibility, dtype=np.float32)
    if p.shape != c.shape:
        raise CompositeInputError(f"caustic-free plate is {c.shape[1]}x{c.shape[0]} "
                                  f"(expected the plate's {p.shape[1]}x{p.shape[0]})")
    if s.ndim == p.ndim - 1:
        s = s[..., None]
    if s.shape[:2] != p.shape[:2]:
        raise CompositeInputError(f"caustic visibility is {s.shape[1]}x{s.shape[0]} "
                                  f"(expected the plate's {p.shape[1]}x{p.shape[0]})")
    out = p * s + (np.float32(1.0) - s) * c
    # exact where nothing changes (float rounding of p·1 + 0·c is exact, but make it explicit)
    out = np.where(s == 1.0, p, out)
    out = np.where(s == 0.0, c, out)
    return out.astype(np.float32, copy=False)


def remove_caustics(plate: ArrayLike, caustic_free: ArrayLike, gbuffer: GBuffer, receivers: AOVs | ReceiverPasses,
                    light_index: int) -> NDArray[np.float32]:
    """The plate with the caustics the CG object's shadow removes (:func:`apply_caustics`), I_S the
    new visibility of light ``light_index`` at each pixel as a whole (:func:`qcusd.composite.shadows.
    pixel_visibility`; 1 everywhere when the frame has no such light)."""
    shape = np.shape(plate)[:2]
    i = int(light_index)
    vis = (pixel_visibility(gbuffer, receivers, i) if 0 <= i < np.shape(receivers.shadow)[0]
           else np.ones(shape, np.float32))
    return apply_caustics(plate, caustic_free, vis)


def caustic_visibility(caustic_image: ArrayLike) -> NDArray[np.float32]:
    """I_S for a transparent CG object: its (HDR) caustic image scaled so its maximum is 1.

    A colour image gives a per-channel visibility scaled by its overall maximum (so hue is
    kept); an all-zero image gives zeros. NaN counts as 0.
    """
    img = np.nan_to_num(np.asarray(caustic_image, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    img = np.maximum(img, 0.0)
    peak = float(img.max()) if img.size else 0.0
    if peak <= 0.0:
        return np.zeros_like(img)
    return (img / np.float32(peak)).astype(np.float32)
