"""Reading plates/maps (OpenImageIO), writing multi-layer EXR (OpenEXR) and previews.

Every writer goes through :func:`atomic_path`: the file is written under a temporary name in
the destination folder and renamed into place only when complete, so a crash never leaves a
partial output behind.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
import threading
from dataclasses import dataclass

import numpy as np

from .exceptions import ImageError
from .limits import check_image_size


@dataclass(frozen=True)
class ImageInfo:
    """What an image file holds, read from its header only."""

    path: str
    width: int
    height: int
    channels: tuple[str, ...]
    format: str  # OIIO's pixel type name, e.g. "uint8", "half", "float"


@dataclass(frozen=True)
class ImageBytes:
    """An image's encoded bytes held in memory (an asset read through USD's resolver, e.g. from
    inside a .usdz package) and the name messages give it (the asset's resolved path).
    ``suffix`` (".png", ".exr") picks OpenImageIO's reader as a file's extension would; "" lets
    it guess from the bytes."""

    name: str
    data: bytes
    suffix: str = ""


#: what the readers decode: a file on disk (a command line's image) or an asset's bytes
ImageSource = str | ImageBytes


def _source_name(source: ImageSource) -> str:
    return source.name if isinstance(source, ImageBytes) else source


def check_image_file(path: str) -> None:
    """ImageError unless ``path`` is a regular file off /proc, /sys and /dev (a FIFO or a kernel
    file there can block a reader for ever)."""
    if not os.path.isfile(path):
        raise ImageError(f"{path}: no such file" if not os.path.isdir(path) else f"{path}: is a folder (expected an image file)")
    real = os.path.realpath(path)
    if any(real == r or real.startswith(r + os.sep) for r in ("/proc", "/sys", "/dev")):
        raise ImageError(f"{path}: is under {real.split(os.sep)[1] and '/' + real.split(os.sep)[1]} (expected an image "
                         "file on a real filesystem; kernel files there can block a reader for ever)")


@contextlib.contextmanager
def _memory_file(data: bytes, suffix: str):
    """A file name ending in ``suffix`` that OpenImageIO can open and that holds ``data``.

    OpenImageIO's Python bindings have no IOProxy (its C++ in-memory reader), so the bytes go
    into an anonymous in-memory file (memfd_create: on no disk, gone when closed), reached
    through a symlink named ``image<suffix>`` in a private temporary folder (mode 0700, under
    the system's temporary folder, never an output folder): OpenImageIO picks its reader by
    the extension, as for the file itself (a PNG reader's own refusal of a lying header, not a
    bare "no format reader"). Where there is no memfd_create, the bytes are written into that
    private folder instead. The folder is removed when the image is closed."""
    with tempfile.TemporaryDirectory(prefix="qcusd-image-") as folder:
        name = os.path.join(folder, "image" + suffix)
        if not hasattr(os, "memfd_create"):
            with open(name, "wb") as f:
                f.write(data)
            yield name
            return
        fd = os.memfd_create("qcusd-image", getattr(os, "MFD_CLOEXEC", 0))
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.symlink(f"/proc/{os.getpid()}/fd/{fd}", name)
            yield name
        finally:
            os.close(fd)


@contextlib.contextmanager
def _opened(source: ImageSource):
    """An open ImageInput on ``source`` and its header as ImageInfo, the size limits checked
    from the header (before any pixel is decoded); ImageError naming the file."""
    import OpenImageIO as oiio

    name = _source_name(source)
    if isinstance(source, ImageBytes):
        where = _memory_file(source.data, source.suffix)
    else:
        check_image_file(source)
        where = contextlib.nullcontext(source)
    with where as path:
        inp = _open(path)
        if inp is None:
            reason = _first_line(oiio.geterror(), "unknown format").replace(path, name)
            raise ImageError(f"{name}: not a readable image ({reason})")
        try:
            spec = inp.spec()
            info = ImageInfo(name, spec.width, spec.height, tuple(spec.channelnames), str(spec.format))
            # an untrusted header may claim gigapixels on a few bytes: refuse before decoding anything
            check_image_size(name, info.width, info.height, len(info.channels))
            yield inp, info, path
        finally:
            inp.close()


def image_info(source: ImageSource) -> ImageInfo:
    """Header of an image (no pixels read); raises ImageError naming the file."""
    with _opened(source) as (_, info, _):
        return info


def _open(path: str):
    """An ImageInput that leaves straight (unassociated) colour as stored: OpenImageIO would
    otherwise premultiply RGB by alpha on read and darken any plate or mask with alpha."""
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    with _stderr_silenced():  # a damaged header makes libpng print too; ours is the one line
        return oiio.ImageInput.open(path, config)


def _first_line(text: str, default: str) -> str:
    return next((ln.strip() for ln in str(text or "").splitlines() if ln.strip()), default)


_SILENCE_LOCK = threading.Lock()
_silence = {"depth": 0, "saved": None}


@contextlib.contextmanager
def _stderr_silenced():
    """Point file descriptor 2 at /dev/null while C libraries (libpng, libjpeg) may print their
    own messages. Nested and concurrent uses share one redirection: the first in redirects,
    the last out restores."""
    with _SILENCE_LOCK:
        if _silence["depth"] == 0:
            try:
                sys.stderr.flush()
                saved = os.dup(2)
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 2)
                _silence["saved"] = saved
            except (OSError, ValueError):
                _silence["saved"] = None
        _silence["depth"] += 1
    try:
        yield
    finally:
        with _SILENCE_LOCK:
            _silence["depth"] -= 1
            if _silence["depth"] == 0 and _silence["saved"] is not None:
                os.dup2(_silence["saved"], 2)
                os.close(_silence["saved"])
                _silence["saved"] = None


def _decode(source: ImageSource) -> tuple[ImageInfo, np.ndarray]:
    """Header and pixels, (H, W, C) float32, from one open of the image."""
    import OpenImageIO as oiio

    with _opened(source) as (inp, info, path):
        with _stderr_silenced():  # libpng/libjpeg print their own errors; ours is the one line
            pixels = inp.read_image(0, 0, 0, len(info.channels), oiio.FLOAT)
        reason = "" if pixels is not None else (inp.geterror() or oiio.geterror())
    if pixels is None:
        first = _first_line(reason, "truncated or corrupt data").replace(path, info.path)
        raise ImageError(f"{info.path}: could not read its pixels ({first}; expected a complete image file)")
    return info, np.asarray(pixels, dtype=np.float32).reshape(info.height, info.width, -1)


def read_image(source: ImageSource, *, channels: int | None = None) -> np.ndarray:
    """Pixels as (H, W, C) float32. Integer images come normalised to [0, 1] (their encoded
    values, e.g. 8-bit / 255); float images as stored; colour is not premultiplied by alpha.
    ``channels`` keeps the first N (a one-channel image is repeated when more are asked for).
    ``source``: a file, or an asset's bytes (:class:`ImageBytes`)."""
    info, img = _decode(source)
    if channels is not None:
        if img.shape[2] < channels:
            if img.shape[2] != 1:
                raise ImageError(f"{info.path}: has {info.channels} channels, expected at least {channels}")
            img = np.repeat(img[..., :1], channels, axis=2)
        img = img[..., :channels]
    return img


DEPTH_CHANNELS = ("Z", "depth.Z", "depth", "depth.R", "depth.Y")


def find_channel(names: tuple[str, ...], preferred: tuple[str, ...]) -> int:
    """Index of the first of ``preferred`` present in ``names``, matching exact names first and
    then layered ones (``"Z"`` also finds ``"depth.Z"``); 0 when none matches."""
    for want in preferred:
        if want in names:
            return names.index(want)
    for want in preferred:
        for i, name in enumerate(names):
            if "." not in want and name.rsplit(".", 1)[-1] == want:
                return i
    return 0


def read_channel(source: ImageSource, preferred: tuple[str, ...] = ("Z", "Y", "R")) -> np.ndarray:
    """One channel as (H, W) float32: the first of ``preferred`` present (exact, then as the
    last part of a layered name such as ``depth.Z``), else channel 0."""
    info, img = _decode(source)
    return img[..., find_channel(info.channels, preferred)]


def read_matte(source: ImageSource) -> np.ndarray:
    """A mask/matte as (H, W) float32: its alpha when the alpha actually varies, otherwise its
    luminance-like first channel (an RGBA PNG with the matte in RGB and opaque alpha is common)."""
    info, img = _decode(source)
    if "A" in info.channels:
        alpha = img[..., info.channels.index("A")]
        if np.nanmax(alpha) != np.nanmin(alpha) or img.shape[2] == 1:
            return alpha
    return img[..., find_channel(info.channels, ("Y", "R"))]


def _file_mode(path: str) -> int:
    """The existing file's permission bits, else 0o666 less the process umask."""
    try:
        st = os.lstat(path)
        if stat.S_ISREG(st.st_mode):  # a planted symlink's target lends it no setuid bits
            return st.st_mode & 0o777
        raise FileNotFoundError(path)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: str):
    """Yield a temporary file name beside ``path``; rename it to ``path`` on success only.

    The file's data reach the disk (fsync) before the rename, so a full disk or a quota the
    file system reports only then leaves no truncated file under ``path``. A writer library
    that fails without saying why (OpenEXR, OpenImageIO) while the folder is full or read-only
    gets an ``OSError`` with that errno (ENOSPC, EROFS) naming ``path``; the temporary file is
    removed in every case."""
    import errno

    folder = os.path.dirname(os.path.abspath(path)) or "."
    os.makedirs(folder, exist_ok=True)
    stem, ext = os.path.splitext(os.path.basename(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".tmp{ext}", dir=folder)
    os.close(fd)

    def folder_fault(exc: BaseException) -> int | None:
        """The errno behind a writer library's failure, from its message or the folder's state."""
        text = str(exc)
        for code in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EFBIG):
            if os.strerror(code).lower() in text.lower():
                return code
        try:
            st = os.statvfs(folder)
        except OSError:
            return None
        if st.f_flag & getattr(os, "ST_RDONLY", 1):
            return errno.EROFS
        free = st.f_bfree if os.geteuid() == 0 else st.f_bavail
        if free * st.f_frsize < (64 << 10):  # the failed write used up what was left (tmp still there)
            return errno.ENOSPC
        return None

    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        # mkstemp makes the file 0600; give it the mode an ordinary open() would (or keep the
        # replaced file's), so other users and render accounts can read shots and frames
        os.chmod(tmp, _file_mode(path))
        os.replace(tmp, path)
    except BaseException as exc:
        code = folder_fault(exc) if isinstance(exc, Exception) and not isinstance(exc, OSError) else None
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if code is not None:
            raise OSError(code, os.strerror(code), path) from exc
        raise


EXR_COMPRESSIONS = ("none", "zip", "zips", "piz", "dwaa", "dwab", "rle", "pxr24", "b44")
LOSSY_COMPRESSIONS = ("dwaa", "dwab", "pxr24", "b44")


def write_exr(path: str, channels: dict[str, np.ndarray], *, half: bool = True,
              compression: str = "dwaa", metadata: dict | None = None,
              full_float: tuple[str, ...] = (), lossy_layers: tuple[str, ...] | None = None) -> None:
    """Write a multi-layer scanline EXR with ``layer.channel`` names (Nuke style), atomically.

    ``channels`` maps names to (H, W) arrays. ``half`` stores float16 except the channels in
    ``full_float`` (e.g. depth, positions), which stay float32. With a lossy ``compression``
    and ``lossy_layers`` given, only those layers (e.g. comp, obj) get it, in a part named
    "beauty"; every other channel goes losslessly (ZIP) into a part named "data" — DWA would
    otherwise quantise any channel named ``Y`` (P.Y, N.Y) as if it were luminance.
    """
    import OpenEXR

    if compression not in EXR_COMPRESSIONS:
        raise ValueError(f"compression={compression!r}: expected one of {', '.join(EXR_COMPRESSIONS)}")
    data = {}
    shape = None
    for name, arr in channels.items():
        a = np.asarray(arr)
        if a.ndim != 2:
            raise ValueError(f"EXR channel {name}: expected an (H, W) array, got shape {a.shape}")
        if shape is not None and a.shape != shape:
            raise ValueError(f"EXR channel {name}: shape {a.shape} differs from {shape}")
        shape = a.shape
        dtype = np.float16 if half and name not in full_float else np.float32
        data[name] = np.ascontiguousarray(a, dtype=dtype)

    def header(comp: str) -> dict:
        h = {"compression": (OpenEXR.NO_COMPRESSION if comp == "none" else getattr(OpenEXR, f"{comp.upper()}_COMPRESSION")), "type": OpenEXR.scanlineimage}
        h.update(metadata or {})
        return h

    split = compression in LOSSY_COMPRESSIONS and lossy_layers is not None
    with atomic_path(path) as tmp:
        if not split:
            with OpenEXR.File(header(compression), data) as f:
                f.write(tmp)
            return
        # full-float channels (depth, positions) are data: never lossy, even in a lossy layer
        beauty = {k: v for k, v in data.items() if k.split(".")[0] in lossy_layers and k not in full_float}
        rest = {k: v for k, v in data.items() if k not in beauty}
        parts = [OpenEXR.Part(header(compression), beauty, name="beauty")] if beauty else []
        if rest:
            parts.append(OpenEXR.Part(header("zip"), rest, name="data"))
        with OpenEXR.File(parts) as f:
            f.write(tmp)


def read_exr(path: str) -> tuple[dict[str, np.ndarray], dict]:
    """All channels of an EXR (every part) as float32 (H, W) arrays, and the first part's header."""
    import OpenEXR

    if not os.path.isfile(path):
        raise ImageError(f"{path}: no such file")
    try:
        with OpenEXR.File(path, separate_channels=True) as f:
            header = dict(f.header())
            chans = {}
            for part in f.parts:
                chans.update({k: np.asarray(v.pixels, dtype=np.float32) for k, v in part.channels.items()})
    except Exception as exc:  # OpenEXR raises plain exceptions for damaged files
        raise ImageError(f"{path}: not a readable EXR ({exc})") from None
    return chans, header


def encode_8bit(rgb: np.ndarray) -> np.ndarray:
    """Final 8-bit encoding of encoded-[0, 1] values: the one place qcusd clamps (NaN → 0)."""
    a = np.nan_to_num(np.asarray(rgb, dtype=np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    return np.clip(np.rint(a * 255.0), 0, 255).astype(np.uint8)


def write_png(path: str, rgb: np.ndarray) -> None:
    """Write an 8-bit PNG (encoded values in [0, 1]) atomically with OpenImageIO."""
    import OpenImageIO as oiio

    img = encode_8bit(rgb)
    if img.ndim == 2:
        img = img[..., None]
    h, w, c = img.shape
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise ImageError(f"{path}: cannot create a PNG writer ({oiio.geterror().strip()})")
        try:
            if not out.open(tmp, oiio.ImageSpec(w, h, c, oiio.UINT8)):
                raise ImageError(f"{path}: cannot open for writing ({out.geterror().strip()})")
            # OpenImageIO's PNG writer reports a short write (a full disk) in geterror() only,
            # write_image still returning True: check both, or a truncated PNG would be kept
            ok = out.write_image(np.ascontiguousarray(img))
            problem = out.geterror().strip()
            if not ok or problem:
                raise ImageError(f"{path}: write failed ({_first_line(problem, 'unknown error')})")
        finally:
            closed = out.close()
        problem = out.geterror().strip()
        if not closed or problem:
            raise ImageError(f"{path}: write failed ({_first_line(problem, 'cannot close the file')})")
