"""Assets through USD's resolver (Ar): every image a shot names — plate (each frame of a
sequence), caustic-free plate, masks, depth and normal maps, shadow masks, regions — is opened
with ``Ar.GetResolver().OpenAsset`` and read into memory, and OpenImageIO decodes the bytes
(:class:`qcusd.imageio.ImageBytes`). So an asset inside a .usdz package
(``shot.usdz[plate.png]``) reads like a file beside the layer.

The untrusted-input rules stay: the file backing an asset (the asset itself, or the package
holding it) must be a regular file off /proc, /sys and /dev (a FIFO would block the read for
ever), its size is bounded before it is read (:func:`qcusd.limits.check_asset_size`), and the
header's size limits are checked before any pixel is decoded. An asset authored in a packaged
layer must resolve inside that package (:func:`package_escape`)."""

from __future__ import annotations

import os

from ..exceptions import ImageError
from ..imageio import ImageBytes, ImageInfo, check_image_file, image_info
from ..limits import check_asset_size

#: bytes read for a header alone (:func:`asset_header`): EXR, PNG, JPEG, TIFF and HDR files keep
#: theirs in the first few KiB, and a plate sequence's every frame is checked before rendering
HEADER_BYTES = 1 << 18

from pxr import Ar  # noqa: E402  (after qcusd registers schemas)


def backing_file(resolved: str) -> str:
    """The file on disk that holds the asset: the outermost package of a package-relative path
    (``a.usdz[b.usdz[c.png]]`` → ``a.usdz``), else the path itself."""
    if Ar.IsPackageRelativePath(resolved):
        return Ar.SplitPackageRelativePathOuter(resolved)[0]
    return resolved


def asset_exists(resolved: str) -> bool:
    """Whether the asset is there: a regular file, or an entry of a package that is a regular
    file (no FIFO, device or folder; USD's resolver says whether the package holds the entry)."""
    if not resolved:
        return False
    backing = backing_file(resolved)
    if not os.path.isfile(backing):
        return False
    return backing == resolved or bool(Ar.GetResolver().Resolve(resolved))


def read_asset(resolved: str, *, header_only: bool = False) -> ImageBytes:
    """The asset's bytes, read through USD's resolver (``header_only``: its first
    :data:`HEADER_BYTES`); ImageError naming it when its backing file is missing, a folder, a
    FIFO, under /proc, /sys or /dev, larger than any image within the limits, or unreadable."""
    check_image_file(backing_file(resolved))  # before Ar opens it: a FIFO would block fopen
    asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
    if asset is None:
        raise ImageError(f"{resolved}: USD's resolver cannot open it (expected an image file)")
    size = int(asset.GetSize())
    check_asset_size(resolved, size)
    data = asset.Read(HEADER_BYTES, 0) if header_only and size > HEADER_BYTES else asset.GetBuffer()
    if data is None:
        raise ImageError(f"{resolved}: USD's resolver could not read it (expected an image file)")
    inner = Ar.SplitPackageRelativePathInner(resolved)[1] if Ar.IsPackageRelativePath(resolved) else resolved
    return ImageBytes(resolved, bytes(data), os.path.splitext(inner)[1])


def asset_header(resolved: str) -> ImageInfo:
    """An image asset's header (size limits checked) from its first :data:`HEADER_BYTES`; from the
    whole asset when those do not decode (a TIFF may keep its directory at the end), so a bad
    file's error is the complete file's."""
    try:
        return image_info(read_asset(resolved, header_only=True))
    except ImageError:
        return image_info(read_asset(resolved))


def package_of(layer) -> str | None:
    """The package file a layer lives in (a .usdz root layer, or a layer inside one); None for a
    plain layer."""
    ident = layer.identifier
    if Ar.IsPackageRelativePath(ident):
        return Ar.SplitPackageRelativePathOuter(ident)[0]
    fmt = layer.GetFileFormat()
    if fmt is not None and fmt.IsPackage():
        return ident
    return None


def package_escape(layer, resolved: str) -> str | None:
    """The package an asset authored in ``layer`` escapes, or None. A packaged shot is
    self-contained: USD resolves ``@../x.png@`` in a .usdz to a file beside the package (or
    anywhere), which qcusd refuses for a packaged layer's assets."""
    package = package_of(layer)
    if package is None:
        return None
    if Ar.IsPackageRelativePath(resolved) and os.path.realpath(backing_file(resolved)) == os.path.realpath(package):
        return None
    return package
