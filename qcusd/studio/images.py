"""Images the page shows: PNG bytes of the plate, of overlays and of previews (pure numpy + zlib).

Overlays are RGBA: a mask becomes a tint whose alpha is the mask's coverage, so the page can
stack any of them over the plate and toggle each.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..imageio import encode_8bit

# one colour per overlay kind (RGB 0-255); alpha comes from the mask
TINTS = {
    "proxy": (40, 140, 255),
    "shadow": (255, 60, 200),
    "changed": (255, 200, 0),
    "region": (60, 220, 90),
}
OVERLAY_OPACITY = 0.45


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(pixels: np.ndarray) -> bytes:
    """A PNG file of an (H, W), (H, W, 3) or (H, W, 4) uint8 array (the format's own layout:
    filter byte 0 per row, one zlib stream; level 1 since it goes over loopback)."""
    a = np.ascontiguousarray(pixels, dtype=np.uint8)
    if a.ndim == 2:
        a = a[..., None]
    h, w, c = a.shape
    colour_type = {1: 0, 3: 2, 4: 6}[c]
    rows = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * c)], axis=1)
    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 1))
            + _chunk(b"IEND", b""))


def rgb8(image: np.ndarray) -> np.ndarray:
    """An image in the plate's encoding (float, H×W×C) as 8-bit RGB, as the preview encodes it."""
    img = np.asarray(image, np.float32)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    return encode_8bit(img[..., :3])


def tint(mask: np.ndarray, kind: str) -> np.ndarray:
    """An RGBA overlay of a coverage mask in [0, 1]: the kind's colour, alpha = coverage."""
    m = np.clip(np.nan_to_num(np.asarray(mask, np.float32)), 0.0, 1.0)
    if m.ndim == 3:
        m = m[..., 0]
    out = np.empty(m.shape + (4,), np.uint8)
    out[..., :3] = TINTS[kind]
    out[..., 3] = np.round(m * OVERLAY_OPACITY * 255).astype(np.uint8)
    return out


def ratio_image(ratio: np.ndarray) -> np.ndarray:
    """A brightness-ratio image (1 = unchanged) as gray RGB: 0 → black, 1 → mid-gray, ≥ 2 → white."""
    r = np.nan_to_num(np.asarray(ratio, np.float32), nan=1.0)
    if r.ndim == 3:
        r = r[..., :3].mean(axis=2)
    return np.repeat((np.clip(r / 2.0, 0.0, 1.0) * 255 + 0.5).astype(np.uint8)[..., None], 3, axis=2)
