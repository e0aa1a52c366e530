"""Limits on untrusted input, checked before anything is allocated.

A shot file may come from anyone (README "Rendering shots from others"): the sizes it can make
qcusd allocate are bounded here, declared once, and checked from file headers and counts
before any pixel is decoded or any frame list is built.

======================  ===========  ==========================================================
limit                   default      what it bounds (raise it with)
======================  ===========  ==========================================================
``max_image_pixels``    2^28         pixels of any image read (plate, masks, depth and normal
                        (16384²)     maps), from its header (``--max-image-pixels N`` or
                                     ``$QCUSD_MAX_IMAGE_PIXELS``)
``MAX_IMAGE_CHANNELS``  64           channels of an image read
``MAX_FRAMES``          100000       frames of one ``render`` batch (the stage's range or
                                     ``--frames``); a longer stage range is a ``check`` note
``MIN_FRAME_STEP``      0.001        the smallest step between frames (output names carry 3
                                     decimals)
``MAX_INDEXED_LIGHTS``  16           lights L0…Ln−1 (a shadow model holds 2^n colours)
``MAX_PRIMS``           10^7         prims on the composed stage
``max_asset_bytes``     16·pixels    bytes of an image asset read into memory (through USD's
                        + 1 MiB      resolver) before its header is decoded
======================  ===========  ==========================================================
"""

from __future__ import annotations

import os

from .domains import MAX_INDEXED_LIGHTS  # noqa: F401  (declared with qc:light:index's domain)
from .exceptions import ImageError, QcusdError

DEFAULT_MAX_IMAGE_PIXELS = 1 << 28
MAX_IMAGE_CHANNELS = 64
MAX_FRAMES = 100_000
MIN_FRAME_STEP = 1e-3
MAX_TIME_CODE = 1e15  # beyond this a float64 time code no longer holds whole frames
MAX_WORKERS = 1024  # --workers, --dask-local: processes one machine starts
MAX_PRIMS = 10_000_000

#: the environment variable that carries a raised image limit to worker processes
IMAGE_PIXELS_ENV = "QCUSD_MAX_IMAGE_PIXELS"


def max_image_pixels() -> int:
    """The image-size limit in force: ``$QCUSD_MAX_IMAGE_PIXELS`` when set (``--max-image-pixels``
    sets it, so pool and local Dask workers inherit it), else 2^28."""
    raw = os.environ.get(IMAGE_PIXELS_ENV)
    if not raw:
        return DEFAULT_MAX_IMAGE_PIXELS
    try:
        value = int(raw)
    except ValueError:
        raise QcusdError(f"${IMAGE_PIXELS_ENV} = {raw!r}: expected a whole number of pixels ≥ 1") from None
    if value < 1:
        raise QcusdError(f"${IMAGE_PIXELS_ENV} = {raw!r}: expected a whole number of pixels ≥ 1")
    return value


def set_max_image_pixels(value: int) -> None:
    """Raise (or lower) the image-size limit for this process and the workers it starts."""
    if value < 1:
        raise QcusdError(f"--max-image-pixels {value}: expected ≥ 1")
    os.environ[IMAGE_PIXELS_ENV] = str(int(value))


def check_image_size(path: str, width: int, height: int, channels: int) -> None:
    """ImageError when an image's header asks for more than the limits allow (before decoding)."""
    if width < 1 or height < 1:
        raise ImageError(f"{path}: header says {width}x{height} pixels (expected a non-empty image)")
    limit = max_image_pixels()
    if width * height > limit:
        raise ImageError(f"{path}: {width}x{height} = {width * height} pixels, over the limit of {limit} "
                         "(raise it with --max-image-pixels)")
    if channels > MAX_IMAGE_CHANNELS:
        raise ImageError(f"{path}: {channels} channels (expected at most {MAX_IMAGE_CHANNELS})")
    # every channel is decoded as float32: bound the decoded size too (4 channels at the limit)
    if width * height * max(channels, 1) > 4 * limit:
        raise ImageError(f"{path}: {width}x{height} with {channels} channels decodes to "
                         f"{width * height * channels * 4 / 2**30:.1f} GiB, over the limit of {4 * limit * 4 / 2**30:.0f} "
                         "GiB (raise it with --max-image-pixels)")


def max_asset_bytes() -> int:
    """The most bytes an image asset may hold to be read into memory: an uncompressed float32
    file at the decoded-size bound (4 channels at the pixel limit, as check_image_size allows),
    plus 1 MiB for headers and metadata. The bytes are read whole before OpenImageIO sees the
    header, so this bounds that read (``--max-image-pixels`` raises it with the pixel limit)."""
    return 16 * max_image_pixels() + (1 << 20)


def check_asset_size(name: str, nbytes: int) -> None:
    """ImageError when an asset is larger than any image within the limits could be."""
    limit = max_asset_bytes()
    if nbytes > limit:
        raise ImageError(f"{name}: {nbytes} bytes, over the limit of {limit} for an image asset "
                         "(raise it with --max-image-pixels)")
